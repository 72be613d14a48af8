#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "facekeep/detector.h"
#include "test_images.h"

using namespace facekeep;
using facekeep::test::fixture_rgb;
using facekeep::test::view_of;

namespace {
const std::string kAlt2 = std::string(FACEKEEP_CASCADES) + "/haarcascades/haarcascade_frontalface_alt2.xml";
const std::string kLbp = std::string(FACEKEEP_CASCADES) + "/lbpcascades/lbpcascade_frontalface_improved.xml";

bool on_face(const Box& b, float cx_expected = 257.0f, float cy_expected = 290.0f) {
    const float cx = b.x + b.w / 2, cy = b.y + b.h / 2;
    return std::fabs(cx - cx_expected) < 40 && std::fabs(cy - cy_expected) < 45 && b.w > 60 && b.w < 200;
}
}  // namespace

TEST(FaceDetector, FindsTheRenderedFace) {
    cv::Mat rgb = fixture_rgb();
    ASSERT_FALSE(rgb.empty()) << "fixture missing";
    FaceDetector det({kAlt2, kLbp});
    auto boxes = det.detect(view_of(rgb));
    ASSERT_FALSE(boxes.empty());
    bool alt2 = false, lbp = false;
    for (const Box& b : boxes) {
        EXPECT_TRUE(on_face(b)) << "box off the face: " << b.x << " " << b.y << " " << b.w << " " << b.h;
        EXPECT_GE(b.confidence, 3.0f);  // neighbours >= min_neighbors
        alt2 |= b.cascade == 0;
        lbp |= b.cascade == 1;
    }
    EXPECT_TRUE(alt2);
    EXPECT_TRUE(lbp);
}

// A call's min_size: the face (about 140 px of the 512 px fixture) is found with a smaller
// one, not with a larger one; -1 is the detector's own; out of range throws.
TEST(FaceDetector, MinSizePerCall) {
    cv::Mat rgb = fixture_rgb();
    ASSERT_FALSE(rgb.empty());
    FaceDetector det({kAlt2, kLbp});
    const auto all = det.detect(view_of(rgb));
    const auto own = det.detect(view_of(rgb), {}, -1);
    ASSERT_EQ(all.size(), own.size());
    const auto large = det.detect(view_of(rgb), {}, 100);
    ASSERT_FALSE(large.empty());
    for (const Box& b : large) {
        EXPECT_GE(b.w, 100.0f);
        EXPECT_TRUE(on_face(b));
    }
    EXPECT_TRUE(det.detect(view_of(rgb), {}, 300).empty());
    EXPECT_THROW(det.detect(view_of(rgb), {}, -2), std::invalid_argument);
    EXPECT_THROW(det.detect(view_of(rgb), {}, 1 << 20), std::invalid_argument);
    DetectorOptions o;
    o.max_size = 120;
    FaceDetector capped({kAlt2}, o);
    EXPECT_THROW(capped.detect(view_of(rgb), {}, 200), std::invalid_argument);
}

TEST(FaceDetector, AcceptsGrayFloatAndDownsampling) {
    cv::Mat rgb = fixture_rgb();
    ASSERT_FALSE(rgb.empty());
    cv::Mat gray, grayf;
    cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
    gray.convertTo(grayf, CV_32F, 1.0 / 255.0);
    DetectorOptions o;
    o.max_side = 256;
    FaceDetector det({kAlt2}, o);
    auto boxes = det.detect(view_of(grayf));
    ASSERT_FALSE(boxes.empty());
    for (const Box& b : boxes) EXPECT_TRUE(on_face(b)) << b.x << " " << b.y << " " << b.w << " " << b.h;
}

// The face turned 30 degrees in the image plane is found by searching at -30 degrees,
// and the box comes back around the turned face's centre.
TEST(FaceDetector, RotatedSearchMapsBoxesBack) {
    cv::Mat rgb = fixture_rgb();
    ASSERT_FALSE(rgb.empty());
    cv::Mat rot = cv::getRotationMatrix2D(cv::Point2f(256, 256), 30.0, 1.0), turned;
    cv::warpAffine(rgb, turned, rot, rgb.size());
    const double fx = 257, fy = 290;
    const float ex = static_cast<float>(rot.at<double>(0, 0) * fx + rot.at<double>(0, 1) * fy + rot.at<double>(0, 2));
    const float ey = static_cast<float>(rot.at<double>(1, 0) * fx + rot.at<double>(1, 1) * fy + rot.at<double>(1, 2));
    FaceDetector det({kAlt2, kLbp});
    auto boxes = det.detect(view_of(turned), {-30.0f});
    int found = 0;
    for (const Box& b : boxes)
        if (b.angle == -30.0f) {
            ++found;
            EXPECT_TRUE(on_face(b, ex, ey)) << b.x << " " << b.y << " " << b.w << " " << b.h;
        }
    EXPECT_GT(found, 0);
}

TEST(FaceDetector, NoFaceInAnEmptyImage) {
    cv::Mat black(256, 256, CV_8UC1, cv::Scalar(0));
    FaceDetector det({kAlt2, kLbp});
    EXPECT_TRUE(det.detect(view_of(black)).empty());
}

TEST(FaceDetector, BadCascadesAndImagesThrow) {
    try {
        FaceDetector det({"/nonexistent/cascade.xml"});
        FAIL();
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("/nonexistent/cascade.xml"), std::string::npos);
    }
    const std::string junk = testing::TempDir() + "facekeep_junk_cascade.xml";
    std::ofstream(junk) << "<?xml version=\"1.0\"?><opencv_storage><nothing/></opencv_storage>";
    EXPECT_THROW(FaceDetector({junk}), std::invalid_argument);
    std::remove(junk.c_str());
    EXPECT_THROW(FaceDetector({}), std::invalid_argument);
    DetectorOptions bad;
    bad.scale_factor = 1.0;
    EXPECT_THROW(FaceDetector({kAlt2}, bad), std::invalid_argument);

    FaceDetector det({kAlt2});
    ImageView empty;
    EXPECT_THROW(det.detect(empty), std::invalid_argument);
    cv::Mat two(8, 8, CV_8UC2, cv::Scalar(0));
    EXPECT_THROW(det.detect(view_of(two)), std::invalid_argument);
}

namespace {
std::string read_all(const std::string& path) {
    std::ifstream f(path);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// the stock file with the first occurrence of `from` replaced by `to`, written to a temporary file
std::string edited(const std::string& source, const std::string& from, const std::string& to, const char* name) {
    std::string xml = read_all(source);
    const std::size_t at = xml.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    xml.replace(at, from.size(), to);
    const std::string path = testing::TempDir() + name;
    std::ofstream(path) << xml;
    return path;
}

void expect_refused(const std::string& path, const std::string& reason) {
    try {
        FaceDetector det({path});
        ADD_FAILURE() << path << " loaded";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
    }
    std::remove(path.c_str());
}
}  // namespace

// A crafted cascade loads into OpenCV and then crashes detectMultiScale (a rectangle 2^31
// wide, a node that points past its tree, a fourth Haar rectangle): each is refused with the
// reason, before OpenCV sees it.
TEST(FaceDetector, CraftedCascadesAreRefused) {
    // alt2's first feature rectangle: "2 7 16 4 -1." in a 20 x 20 window
    expect_refused(edited(kAlt2, "2 7 16 4 -1.", "2 7 2147483647 4 -1.", "wide.xml"), "outside the 20x20 window");
    expect_refused(edited(kAlt2, "2 7 16 4 -1.", "-3 7 16 4 -1.", "left.xml"), "outside the 20x20 window");
    expect_refused(edited(kAlt2, "2 9 16 2 2.</_></rects>", "2 9 16 2 2.</_><_>1 1 1 1 1.</_><_>1 1 1 1 1.</_></rects>",
                          "four.xml"),
                   "1 to 3 rectangles");
    // alt2's first tree: "0 1 0 4.33e-03 -1 -2 1 1.31e-02": node 0 (left leaf 0, right node 1,
    // feature 0), node 1 (leaves 1 and 2, feature 1)
    expect_refused(edited(kAlt2, "0 1 0 4.3272329494357109e-03", "0 1 999999 4.3272329494357109e-03",
                          "feature.xml"),
                   "feature must be a whole number");
    expect_refused(edited(kAlt2, "-1 -2 1 1.3076160103082657e-02", "-1 -9 1 1.3076160103082657e-02", "leaf.xml"),
                   "right must be a whole number");
    expect_refused(edited(kAlt2, "-1 -2 1 1.3076160103082657e-02", "1 -2 1 1.3076160103082657e-02", "loop.xml"),
                   "points back to node 1");
    expect_refused(edited(kAlt2, "<width>20</width>", "<width>0</width>", "window.xml"), "width");
    expect_refused(edited(kLbp, "<maxCatCount>256</maxCatCount>", "<maxCatCount>16</maxCatCount>", "cats.xml"),
                   "maxCatCount must be 256");
    // the stock files themselves load
    EXPECT_NO_THROW(FaceDetector({kAlt2, kLbp}));
}
