// Face detection: OpenCV cascades on gray images, optionally rotated.
//
// Based on: Viola & Jones 2001 (Haar cascades), Liao et al. 2007 (LBP
// cascades), both as implemented by OpenCV's CascadeClassifier; Henriksson
// 2015 §3.3 (cascades on rendered views). Data flow: view -> gray 8-bit ->
// optional down-sampling -> optional equalisation -> for each angle: rotate on
// an enlarged canvas -> every cascade -> boxes mapped back to input pixels.
#include "facekeep/detector.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <mutex>

#include "check.h"

namespace facekeep {

struct FaceDetector::Impl {
    std::vector<cv::CascadeClassifier> cascades;
    std::mutex mutex;
};

FaceDetector::FaceDetector(const std::vector<std::string>& cascade_files, const DetectorOptions& options)
    : impl_(std::make_unique<Impl>()), files_(cascade_files), options_(options) {
    using detail::fail;
    if (cascade_files.empty()) fail("cascade_files is empty: give at least one OpenCV cascade XML file");
    if (!(options.scale_factor > 1.0) || !std::isfinite(options.scale_factor))
        fail("scale_factor must be > 1, got ", options.scale_factor);
    if (options.min_neighbors < 0) fail("min_neighbors must be >= 0, got ", options.min_neighbors);
    if (options.min_size < 0) fail("min_size must be >= 0, got ", options.min_size);
    if (options.max_size < 0) fail("max_size must be >= 0, got ", options.max_size);
    if (options.max_size > 0 && options.max_size < options.min_size)
        fail("max_size (", options.max_size, ") is smaller than min_size (", options.min_size, ")");
    if (options.max_side < 0) fail("max_side must be >= 0, got ", options.max_side);
    for (const auto& file : cascade_files) {
        if (!std::ifstream(file).good()) fail("cascade file '", file, "' does not exist or cannot be read");
        cv::CascadeClassifier c;
        bool loaded = false;
        try {
            loaded = c.load(file);
        } catch (const cv::Exception& e) {
            fail("cascade file '", file, "' is not an OpenCV cascade: ", e.what());
        }
        if (!loaded || c.empty()) fail("cascade file '", file, "' is not an OpenCV cascade (it did not load)");
        impl_->cascades.push_back(std::move(c));
    }
}

FaceDetector::~FaceDetector() = default;

namespace {

cv::Mat to_gray8(const ImageView& im) {
    using detail::fail;
    if (!im.data) fail("image has no data");
    if (im.width < 1 || im.height < 1) fail("image must be at least 1x1 pixels, got ", im.width, "x", im.height);
    if (im.channels != 1 && im.channels != 3 && im.channels != 4)
        fail("image must have 1, 3 or 4 channels, got ", im.channels);
    const int depth = im.type == PixelType::UInt8 ? CV_8U : CV_32F;
    const std::size_t elem = im.type == PixelType::UInt8 ? 1 : 4;
    const std::size_t stride = im.row_stride ? im.row_stride : static_cast<std::size_t>(im.width) * im.channels;
    cv::Mat src(im.height, im.width, CV_MAKETYPE(depth, im.channels), const_cast<void*>(im.data), stride * elem);
    cv::Mat gray;
    if (im.channels == 1) gray = src;
    else cv::cvtColor(src, gray, im.channels == 3 ? cv::COLOR_RGB2GRAY : cv::COLOR_RGBA2GRAY);
    cv::Mat out;
    if (depth == CV_32F) {
        // NaN pixels would poison the integral image: treat them as black
        cv::Mat clean = gray.clone();
        cv::patchNaNs(clean, 0.0);
        clean.convertTo(out, CV_8U, 255.0);
    } else {
        out = gray.clone();
    }
    return out;
}

// The bounding box (with a margin) of the pixels that differ from the
// background, when the four corners agree on one flat background value; the
// whole image otherwise. An empty rectangle when nothing differs.
cv::Rect foreground(const cv::Mat& gray) {
    const int w = gray.cols, h = gray.rows;
    const int c[4] = {gray.at<std::uint8_t>(0, 0), gray.at<std::uint8_t>(0, w - 1), gray.at<std::uint8_t>(h - 1, 0),
                      gray.at<std::uint8_t>(h - 1, w - 1)};
    const int bg = c[0];
    for (int v : c)
        if (std::abs(v - bg) > 2) return {0, 0, w, h};
    int x0 = w, y0 = h, x1 = -1, y1 = -1;
    for (int y = 0; y < h; ++y) {
        const std::uint8_t* row = gray.ptr<std::uint8_t>(y);
        for (int x = 0; x < w; ++x)
            if (std::abs(row[x] - bg) > 2) {
                x0 = std::min(x0, x);
                x1 = std::max(x1, x);
                y0 = std::min(y0, y);
                y1 = std::max(y1, y);
            }
    }
    if (x1 < 0) return {};
    const int margin = 4 + std::max(x1 - x0, y1 - y0) / 20;
    x0 = std::max(0, x0 - margin);
    y0 = std::max(0, y0 - margin);
    x1 = std::min(w - 1, x1 + margin);
    y1 = std::min(h - 1, y1 + margin);
    return {x0, y0, x1 - x0 + 1, y1 - y0 + 1};
}

}  // namespace

std::vector<Box> FaceDetector::detect(const ImageView& image, const std::vector<float>& rotations) const {
    for (float a : rotations)
        if (!std::isfinite(a)) detail::fail("rotations holds a non-finite angle (", a, ")");
    cv::Mat gray = to_gray8(image);

    // down-sample for speed; sizes given by the caller are in input pixels
    double scale = 1.0;
    const int longest = std::max(image.width, image.height);
    if (options_.max_side > 0 && longest > options_.max_side) {
        scale = static_cast<double>(options_.max_side) / longest;
        cv::resize(gray, gray, cv::Size(), scale, scale, cv::INTER_AREA);
    }
    // a flat background holds no face: search the character's part only
    cv::Point2d offset(0, 0);
    if (options_.crop) {
        cv::Rect fg = foreground(gray);
        if (fg.empty()) return {};
        gray = gray(fg).clone();
        offset = cv::Point2d(fg.x, fg.y);
    }
    if (options_.equalize) cv::equalizeHist(gray, gray);
    const int min_side = static_cast<int>(std::lround(options_.min_size * scale));
    const int max_side = static_cast<int>(std::lround(options_.max_size * scale));

    std::vector<float> angles{0.0f};
    for (float a : rotations)
        if (std::fmod(std::fabs(a), 360.0f) != 0.0f) angles.push_back(a);

    std::vector<Box> boxes;
    std::lock_guard<std::mutex> lock(impl_->mutex);
    for (float angle : angles) {
        cv::Mat search = gray;
        cv::Mat back;  // 2x3 affine from search pixels to (scaled) input pixels
        if (angle != 0.0f) {
            cv::Point2f centre(static_cast<float>(gray.cols) * 0.5f, static_cast<float>(gray.rows) * 0.5f);
            cv::Mat rot = cv::getRotationMatrix2D(centre, angle, 1.0);
            cv::Rect2f bbox = cv::RotatedRect(centre, gray.size(), angle).boundingRect2f();
            rot.at<double>(0, 2) += bbox.width / 2.0 - centre.x;
            rot.at<double>(1, 2) += bbox.height / 2.0 - centre.y;
            cv::warpAffine(gray, search, rot, cv::Size(static_cast<int>(std::ceil(bbox.width)),
                                                       static_cast<int>(std::ceil(bbox.height))),
                           cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
            cv::invertAffineTransform(rot, back);
        }
        for (std::size_t c = 0; c < impl_->cascades.size(); ++c) {
            std::vector<cv::Rect> rects;
            std::vector<float> conf;
            auto& cascade = impl_->cascades[c];
            const cv::Size min_sz(min_side, min_side), max_sz(max_side, max_side);
            if (options_.confidence == Confidence::LevelWeight) {
                std::vector<int> levels;
                std::vector<double> weights;
                cascade.detectMultiScale(search, rects, levels, weights, options_.scale_factor,
                                         options_.min_neighbors, 0, min_sz, max_sz, true);
                for (double w : weights) conf.push_back(static_cast<float>(w));
            } else {
                std::vector<int> counts;
                cascade.detectMultiScale(search, rects, counts, options_.scale_factor, options_.min_neighbors, 0,
                                         min_sz, max_sz);
                for (int n : counts)
                    conf.push_back(options_.confidence == Confidence::None ? 1.0f : static_cast<float>(n));
            }
            for (std::size_t i = 0; i < rects.size(); ++i) {
                double cx = rects[i].x + rects[i].width * 0.5, cy = rects[i].y + rects[i].height * 0.5;
                if (!back.empty()) {
                    double bx = back.at<double>(0, 0) * cx + back.at<double>(0, 1) * cy + back.at<double>(0, 2);
                    double by = back.at<double>(1, 0) * cx + back.at<double>(1, 1) * cy + back.at<double>(1, 2);
                    cx = bx;
                    cy = by;
                }
                cx += offset.x;
                cy += offset.y;
                // back to input pixels, then clip to the image
                double w = rects[i].width / scale, h = rects[i].height / scale;
                double x0 = cx / scale - w * 0.5, y0 = cy / scale - h * 0.5;
                double x1 = std::min<double>(x0 + w, image.width), y1 = std::min<double>(y0 + h, image.height);
                x0 = std::max(0.0, x0);
                y0 = std::max(0.0, y0);
                if (x1 <= x0 || y1 <= y0) continue;
                float cf = i < conf.size() ? conf[i] : 1.0f;
                boxes.push_back({static_cast<float>(x0), static_cast<float>(y0), static_cast<float>(x1 - x0),
                                 static_cast<float>(y1 - y0), cf, static_cast<int>(c), angle});
            }
        }
    }
    return boxes;
}

}  // namespace facekeep
