// The borrowed ImageView as an OpenCV matrix (no copy), after the checks every detector needs.
#pragma once

#include <opencv2/core.hpp>

#include <cstddef>

#include "check.h"
#include "facekeep/detector.h"

namespace facekeep::detail {

// im: 1, 3 or 4 channels of uint8 or float32, at least 1 x 1; std::invalid_argument otherwise.
inline cv::Mat mat_of(const ImageView& im) {
    if (!im.data) fail("image has no data");
    if (im.width < 1 || im.height < 1) fail("image must be at least 1x1 pixels, got ", im.width, "x", im.height);
    if (im.channels != 1 && im.channels != 3 && im.channels != 4)
        fail("image must have 1, 3 or 4 channels, got ", im.channels);
    const int depth = im.type == PixelType::UInt8 ? CV_8U : CV_32F;
    const std::size_t elem = im.type == PixelType::UInt8 ? 1 : 4;
    const std::size_t stride = im.row_stride ? im.row_stride : static_cast<std::size_t>(im.width) * im.channels;
    return cv::Mat(im.height, im.width, CV_MAKETYPE(depth, im.channels), const_cast<void*>(im.data), stride * elem);
}

}  // namespace facekeep::detail
