#!/usr/bin/env bash
# Run inside the release root by scripts/build/release.sh (not by hand): builds the two
# libraries the core needs from the upstream sources Debian 12 ships (unpacked in /srcs),
# installed into /opt/fk. Debian 11's own are no use: its OpenCV 4.5.1 cannot read the
# BlazeFace models ("Unsupported asymmetric padding in convolution layer"), and its Embree
# 3.12 is 487 MB of code. Built here:
# - Embree 3.13 with SSE2 to AVX2 kernels (not AVX-512), its own tasking (no TBB to bundle),
#   no ISPC, no tutorials. Every geometry type stays in: leaving out the ones the core does not
#   use (all but triangles), or AVX but not AVX2, breaks 3.13.5's link (bvh8_factory.cpp then
#   names builders that are not compiled);
# - OpenCV 4.6 with core, imgproc, objdetect and dnn (and what they pull in), no image
#   codecs, no GUI or video, no OpenCL/IPP/TBB, kernels dispatched for AVX2 only (on the
#   SSE3 baseline: the default list, up to AVX-512, doubles the build); dnn against Debian 11's protobuf 3.12
#   (the .proto files regenerated with its protoc: the Debian tarball drops 3rdparty/).
# A change to this file rebuilds both (release.sh keys the cache on its hash).
set -euo pipefail
PREFIX=/opt/fk
JOBS=$(nproc)
rm -rf "$PREFIX" /tmp/embree-build /tmp/opencv-build

# its install step copies a readme.pdf that Debian's tarball does not ship
sed -i '/readme.pdf/d' /srcs/embree-3.13.5/common/cmake/package.cmake
cmake -S /srcs/embree-3.13.5 -B /tmp/embree-build -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_INSTALL_PREFIX=$PREFIX -DEMBREE_TUTORIALS=OFF -DEMBREE_ISPC_SUPPORT=OFF \
  -DEMBREE_TASKING_SYSTEM=INTERNAL -DEMBREE_MAX_ISA=NONE -DEMBREE_ISA_SSE2=ON -DEMBREE_ISA_SSE42=ON \
  -DEMBREE_ISA_AVX=ON -DEMBREE_ISA_AVX2=ON -DEMBREE_ISA_AVX512=OFF >/tmp/embree-configure.log
cmake --build /tmp/embree-build -j"$JOBS" >/tmp/embree-build.log
# the library, its headers and CMake package
cmake --install /tmp/embree-build --component lib >/dev/null
cmake --install /tmp/embree-build --component devel >/dev/null
echo "release deps: Embree built"

cmake -S /srcs/opencv-4.6.0 -B /tmp/opencv-build -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_INSTALL_PREFIX=$PREFIX -DBUILD_LIST=core,imgproc,objdetect,dnn -DBUILD_SHARED_LIBS=ON \
  -DBUILD_TESTS=OFF -DBUILD_PERF_TESTS=OFF -DBUILD_EXAMPLES=OFF -DBUILD_opencv_apps=OFF \
  -DBUILD_DOCS=OFF -DBUILD_JAVA=OFF -DBUILD_opencv_python3=OFF -DBUILD_opencv_python2=OFF \
  -DWITH_IPP=OFF -DWITH_ITT=OFF -DWITH_OPENCL=OFF -DWITH_OPENEXR=OFF -DWITH_GTK=OFF -DWITH_QT=OFF \
  -DWITH_FFMPEG=OFF -DWITH_GSTREAMER=OFF -DWITH_V4L=OFF -DWITH_1394=OFF -DWITH_TBB=OFF \
  -DWITH_EIGEN=OFF -DWITH_LAPACK=OFF -DWITH_VA=OFF -DWITH_QUIRC=OFF -DWITH_ADE=OFF \
  -DWITH_VULKAN=OFF -DWITH_CUDA=OFF -DWITH_PNG=OFF -DWITH_JPEG=OFF -DWITH_TIFF=OFF -DWITH_WEBP=OFF \
  -DWITH_JASPER=OFF -DWITH_OPENJPEG=OFF -DWITH_IMGCODEC_HDR=OFF -DWITH_PROTOBUF=ON \
  -DBUILD_PROTOBUF=OFF -DPROTOBUF_UPDATE_FILES=ON -DBUILD_ZLIB=OFF -DCV_TRACE=OFF \
  -DOPENCV_GENERATE_PKGCONFIG=OFF -DCPU_DISPATCH=AVX2 >/tmp/opencv-configure.log
cmake --build /tmp/opencv-build -j"$JOBS" >/tmp/opencv-build.log
cmake --install /tmp/opencv-build >/dev/null
echo "release deps: OpenCV built"
rm -rf /tmp/embree-build /tmp/opencv-build
