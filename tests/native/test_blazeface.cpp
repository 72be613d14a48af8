#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "facekeep/blazeface.h"
#include "test_images.h"

using namespace facekeep;
using facekeep::test::fixture_rgb;
using facekeep::test::view_of;

namespace {
const std::string kFront = std::string(FACEKEEP_MODELS) + "/face_detection_front_128x128_barracuda.onnx";
const std::string kBack = std::string(FACEKEEP_MODELS) + "/face_detection_back_256x256_barracuda.onnx";

FaceLandmarks box(float x, float y, float w, float h, float score) {
    FaceLandmarks d{};
    d.x = x;
    d.y = y;
    d.w = w;
    d.h = h;
    d.score = score;
    for (int k = 0; k < 6; ++k) d.points[k] = {x + k, y + k};
    return d;
}
}  // namespace

// Both models find the MakeHuman face; the landmarks land on the hand-checked features.
TEST(BlazeFace, FindsTheFixtureFaceAndItsLandmarks) {
    const cv::Mat rgb = fixture_rgb();
    ASSERT_FALSE(rgb.empty());
    for (const std::string& model : {kFront, kBack}) {
        BlazeFaceDetector det(model);
        const auto found = det.detect(view_of(rgb));
        ASSERT_EQ(found.size(), 1u) << model;
        const FaceLandmarks& f = found[0];
        EXPECT_GT(f.score, 0.75f);
        EXPECT_NEAR(f.x + f.w / 2, 257, 20);
        EXPECT_NEAR(f.y + f.h / 2, 290, 25);
        EXPECT_GT(f.w, 70);
        EXPECT_LT(f.w, 160);
        const auto& p = f.points;
        const int re = static_cast<int>(Landmark::RightEye), le = static_cast<int>(Landmark::LeftEye);
        const int nose = static_cast<int>(Landmark::NoseTip), mouth = static_cast<int>(Landmark::Mouth);
        EXPECT_NEAR(p[re][0], 230, 15);
        EXPECT_NEAR(p[le][0], 285, 15);
        EXPECT_NEAR(p[re][1], 255, 15);
        EXPECT_NEAR(p[le][1], 255, 15);
        EXPECT_NEAR(p[nose][0], 257, 12);
        EXPECT_NEAR(p[nose][1], 290, 15);
        EXPECT_NEAR(p[mouth][1], 325, 15);
        EXPECT_LT(p[re][1], p[nose][1]);
        EXPECT_LT(p[nose][1], p[mouth][1]);
    }
}

// A letterboxed (non-square) input maps back to the same pixels.
TEST(BlazeFace, LetterboxingMapsBack) {
    const cv::Mat rgb = fixture_rgb();
    cv::Mat wide(512, 768, CV_8UC3, cv::Scalar(13, 13, 13));
    rgb.copyTo(wide(cv::Rect(100, 0, 512, 512)));
    BlazeFaceDetector det(kFront);
    const auto a = det.detect(view_of(rgb)), b = det.detect(view_of(wide));
    ASSERT_EQ(a.size(), 1u);
    ASSERT_EQ(b.size(), 1u);
    EXPECT_NEAR(b[0].x + b[0].w / 2, a[0].x + a[0].w / 2 + 100, 12);
    EXPECT_NEAR(b[0].points[2][1], a[0].points[2][1], 12);
}

TEST(BlazeFace, NoFaceInAFlatImage) {
    cv::Mat flat(200, 200, CV_8UC3, cv::Scalar(13, 13, 13));
    EXPECT_TRUE(BlazeFaceDetector(kFront).detect(view_of(flat)).empty());
}

// Weighted NMS: overlapping boxes blend by score, the best score stays; apart ones stay apart.
TEST(BlazeFace, WeightedNmsBlendsOverlaps) {
    //  [0,10]x[0,10] score 0.9 and [2,12]x[0,10] score 0.3 overlap (IoU 8/12 = 0.67);
    //  [50,60]x[50,60] score 0.6 is apart.
    auto out = weighted_nms({box(2, 0, 10, 10, 0.3f), box(50, 50, 10, 10, 0.6f), box(0, 0, 10, 10, 0.9f)}, 0.3f);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_FLOAT_EQ(out[0].score, 0.9f);
    EXPECT_NEAR(out[0].x, (0.9 * 0 + 0.3 * 2) / 1.2, 1e-5);  // centres 5 and 7 blended -> 5.5
    EXPECT_NEAR(out[0].w, 10, 1e-5);
    EXPECT_NEAR(out[0].points[0][0], (0.9 * 0 + 0.3 * 2) / 1.2, 1e-5);
    EXPECT_FLOAT_EQ(out[1].score, 0.6f);
    EXPECT_FLOAT_EQ(out[1].x, 50);
    // below the IoU threshold nothing blends
    EXPECT_EQ(weighted_nms({box(0, 0, 10, 10, 0.9f), box(2, 0, 10, 10, 0.3f)}, 0.7f).size(), 2u);
}

// Decoding: one anchor of the first layer with a confident logit; box and landmarks relative
// to the anchor centre, in input pixels.
TEST(BlazeFace, DecodeUsesAnchorCentres) {
    std::vector<float> scores(896, -10.0f), reg(896 * 16, 0.0f);
    const int cell = 3 * 16 + 5, index = cell * 2 + 1;  // row 3, column 5, second anchor
    scores[index] = 4.0f;
    float* r = &reg[index * 16];
    r[0] = 2;   // centre offset x
    r[1] = -1;  // centre offset y
    r[2] = 20;  // width
    r[3] = 30;  // height
    r[4] = 7;   // first landmark, x offset
    r[5] = 3;
    const auto out = decode_blazeface(scores.data(), reg.data(), 128, BlazeFaceOptions{});
    ASSERT_EQ(out.size(), 1u);
    const float ax = (5 + 0.5f) * 8, ay = (3 + 0.5f) * 8;  // stride 8 at 128 px
    EXPECT_NEAR(out[0].x, ax + 2 - 10, 1e-4);
    EXPECT_NEAR(out[0].y, ay - 1 - 15, 1e-4);
    EXPECT_NEAR(out[0].points[0][0], ax + 7, 1e-4);
    EXPECT_NEAR(out[0].points[0][1], ay + 3, 1e-4);
    EXPECT_NEAR(out[0].score, 1 / (1 + std::exp(-4.0)), 1e-6);
    // the second layer: 8 x 8 cells of 16 px, 6 anchors
    std::vector<float> s2(896, -10.0f), r2(896 * 16, 0.0f);
    s2[512 + (2 * 8 + 1) * 6] = 5.0f;
    r2[(512 + (2 * 8 + 1) * 6) * 16 + 2] = 10;
    r2[(512 + (2 * 8 + 1) * 6) * 16 + 3] = 10;
    const auto o2 = decode_blazeface(s2.data(), r2.data(), 128, BlazeFaceOptions{});
    ASSERT_EQ(o2.size(), 1u);
    EXPECT_NEAR(o2[0].x + 5, (1 + 0.5f) * 16, 1e-4);
    EXPECT_NEAR(o2[0].y + 5, (2 + 0.5f) * 16, 1e-4);
}

// Only the known models load: a file with one byte changed is refused before OpenCV parses it.
TEST(BlazeFace, UnknownModelFilesAreRefused) {
    std::ifstream in(kFront, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_FALSE(bytes.empty());
    bytes[bytes.size() / 2] ^= 0x40;
    const std::string path = testing::TempDir() + "edited.onnx";
    std::ofstream(path, std::ios::binary) << bytes;
    try {
        BlazeFaceDetector det(path);
        ADD_FAILURE() << "an edited model loaded";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("not a BlazeFace model FaceKeep knows"), std::string::npos) << e.what();
    }
    std::remove(path.c_str());
    EXPECT_THROW(BlazeFaceDetector("/nonexistent.onnx"), std::invalid_argument);
    BlazeFaceOptions bad;
    bad.score_threshold = 2;
    EXPECT_THROW(BlazeFaceDetector(kFront, bad), std::invalid_argument);
}
