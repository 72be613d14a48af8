// The real-face fixture and ImageView wrapping shared by the detector tests.
#pragma once

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <string>

#include "facekeep/detector.h"

namespace facekeep::test {

// makehuman_face_512.bmp: the MakeHuman body (Debian's assimp-testmodels, CC0)
// rendered by tests/fixtures/make_face_fixture.py, head from the front, RGB. Checked by
// eye: eyes at y ~ 255 (the subject's right eye, on the image's left, at x ~ 230; the
// left at ~ 285), nose tip at ~ (257, 290), mouth at ~ (257, 325), chin at ~ 360, face
// x ~ 200..315.
inline cv::Mat fixture_rgb() {
    cv::Mat bgr = cv::imread(std::string(FACEKEEP_FIXTURES) + "/makehuman_face_512.bmp", cv::IMREAD_COLOR);
    cv::Mat rgb;
    if (!bgr.empty()) cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    return rgb;
}

inline ImageView view_of(const cv::Mat& m) {
    ImageView v;
    v.data = m.data;
    v.width = m.cols;
    v.height = m.rows;
    v.channels = m.channels();
    v.type = m.depth() == CV_32F ? PixelType::Float32 : PixelType::UInt8;
    v.row_stride = m.step1();
    return v;
}

}  // namespace facekeep::test
