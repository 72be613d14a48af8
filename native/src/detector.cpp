// Face detection: OpenCV cascades on gray images, optionally rotated.
//
// Based on: Viola & Jones 2001 (Haar cascades), Liao et al. 2007 (LBP
// cascades), both as implemented by OpenCV's CascadeClassifier; Henriksson
// 2015 §3.3 (cascades on rendered views). Data flow: cascade files checked
// (CascadeCheck) and loaded once; per image: gray 8-bit -> optional down-sampling
// -> crop to the non-background part -> optional equalisation (search_image) ->
// for each angle: rotate on an enlarged canvas (rotated) -> every cascade
// (run_cascade) -> boxes mapped back to input pixels (input_box).
#include "facekeep/detector.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include <opencv2/core/persistence.hpp>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <mutex>
#include <string>

#include "check.h"
#include "image.h"

namespace facekeep {

// the largest image side and box size the options accept
constexpr int kMaxPixels = 1 << 16;

// -- what a cascade file must hold before OpenCV may load it ------------------------------
//
// OpenCV's CascadeClassifier trusts its XML: a feature rectangle outside the detection
// window, a node index past the tree, more than three rectangles per Haar feature or a
// leaf count that does not match the node count make detectMultiScale read and write out
// of bounds (a crafted file crashed the process). The checks below mirror what
// cascadedetect.cpp's Data::read and the Haar/LBP Feature::read take from the file, so
// only a structure that OpenCV evaluates within bounds is loaded; anything else is a
// std::invalid_argument naming the file and the first problem.
namespace {

constexpr int kMaxWindow = 512;           // detection window side, pixels (stock cascades: 20..45)
constexpr std::size_t kMaxCount = 1000000;  // stages, trees, nodes, features: far above any real cascade

class CascadeCheck {
public:
    explicit CascadeCheck(const std::string& file) : file_(file) {}

    void run() {
        cv::FileStorage fs;
        try {
            if (!fs.open(file_, cv::FileStorage::READ)) bad("it is not an OpenCV XML/YAML file");
        } catch (const cv::Exception& e) {
            bad("it does not parse (", e.err, ")");
        }
        const cv::FileNode root = fs.getFirstTopLevelNode();
        if (root.empty() || !root.isMap()) bad("it holds no cascade");
        if (text(root["stageType"]) != "BOOST")
            bad("stageType must be BOOST (an old-format cascade must be converted with OpenCV 3)");
        const std::string feature_type = text(root["featureType"]);
        if (feature_type != "HAAR" && feature_type != "LBP") bad("featureType must be HAAR or LBP, got '", feature_type, "'");
        lbp_ = feature_type == "LBP";
        width_ = integer(root["width"], "width", 4, kMaxWindow);
        height_ = integer(root["height"], "height", 4, kMaxWindow);
        const cv::FileNode params = root["featureParams"];
        if (!params.isMap()) bad("featureParams is missing");
        const int categories = integer(params["maxCatCount"], "featureParams.maxCatCount", 0, 256);
        if (categories != (lbp_ ? 256 : 0))
            bad("featureParams.maxCatCount must be ", lbp_ ? 256 : 0, " for ", feature_type, ", got ", categories);
        const cv::FileNode features = root["features"];
        feature_count_ = sequence(features, "features");
        for (std::size_t i = 0; i < feature_count_; ++i) check_feature(features[static_cast<int>(i)], i);
        const cv::FileNode stages = root["stages"];
        const std::size_t stage_count = sequence(stages, "stages");
        for (std::size_t s = 0; s < stage_count; ++s) check_stage(stages[static_cast<int>(s)], s);
    }

private:
    template <typename... Parts>
    [[noreturn]] void bad(const Parts&... parts) const {
        detail::fail("cascade file '", file_, "' is refused: ", parts...);
    }

    static std::string text(const cv::FileNode& n) { return n.isString() ? n.string() : std::string(); }

    static bool number(const cv::FileNode& n) { return n.isInt() || n.isReal(); }

    int integer(const cv::FileNode& n, const std::string& what, long long lo, long long hi) const {
        if (!number(n)) bad(what, " must be a number");
        const double v = n.real();
        if (!(v >= static_cast<double>(lo) && v <= static_cast<double>(hi)) || v != std::floor(v))
            bad(what, " must be a whole number in ", lo, "..", hi, ", got ", v);
        return static_cast<int>(v);
    }

    double real(const cv::FileNode& n, const std::string& what) const {
        if (!number(n)) bad(what, " must be a number");
        const double v = n.real();
        if (!std::isfinite(v) || std::fabs(v) > 1e30) bad(what, " must be a finite number, got ", v);
        return v;
    }

    std::size_t sequence(const cv::FileNode& n, const std::string& what) const {
        if (!n.isSeq() || n.size() == 0) bad(what, " must be a non-empty list");
        if (n.size() > kMaxCount) bad(what, " has ", n.size(), " entries, more than ", kMaxCount);
        return n.size();
    }

    // numbers of a list such as "2 7 16 4 -1.", exactly `count` of them
    std::vector<double> numbers(const cv::FileNode& n, std::size_t count, const std::string& what) const {
        if (!n.isSeq() || n.size() != count) bad(what, " must hold exactly ", count, " numbers");
        std::vector<double> out;
        for (std::size_t i = 0; i < count; ++i) out.push_back(real(n[static_cast<int>(i)], what));
        return out;
    }

    void check_feature(const cv::FileNode& f, std::size_t i) const {
        const std::string what = "features[" + std::to_string(i) + "]";
        if (!f.isMap()) bad(what, " must be a map");
        if (lbp_) {
            // a 3 x 3 grid of blocks of w x h from (x, y)
            const auto r = numbers(f["rect"], 4, what + ".rect");
            check_rect(r[0], r[1], 3 * r[2], 3 * r[3], r[2], r[3], what + ".rect");
            return;
        }
        const cv::FileNode rects = f["rects"];
        if (!rects.isSeq() || rects.size() < 1 || rects.size() > 3)
            bad(what, ".rects must hold 1 to 3 rectangles");
        const bool tilted = !f["tilted"].empty() && integer(f["tilted"], what + ".tilted", 0, 1) == 1;
        for (std::size_t k = 0; k < rects.size(); ++k) {
            const std::string rw = what + ".rects[" + std::to_string(k) + "]";
            const auto r = numbers(rects[static_cast<int>(k)], 5, rw);
            if (tilted) {
                // a 45-degree rectangle: from (x, y) w to the lower right, h to the lower left
                if (r[0] - r[3] < 0) bad(rw, " (tilted) reaches left of the window");
                check_rect(r[0] - r[3], r[1], r[2] + r[3], r[2] + r[3], r[2], r[3], rw);
            } else {
                check_rect(r[0], r[1], r[2], r[3], r[2], r[3], rw);
            }
        }
    }

    // (x, y) and the extent (ex, ey) the feature reads must lie inside the window; w, h >= 1
    void check_rect(double x, double y, double ex, double ey, double w, double h, const std::string& what) const {
        for (double v : {x, y, w, h})
            if (v != std::floor(v)) bad(what, " must hold whole pixel numbers");
        if (w < 1 || h < 1) bad(what, " must have a width and height >= 1");
        if (x < 0 || y < 0 || x + ex > width_ || y + ey > height_)
            bad(what, " (", x, " ", y, " ", w, " ", h, ") lies outside the ", width_, "x", height_, " window");
    }

    void check_stage(const cv::FileNode& stage, std::size_t s) const {
        const std::string what = "stages[" + std::to_string(s) + "]";
        if (!stage.isMap()) bad(what, " must be a map");
        real(stage["stageThreshold"], what + ".stageThreshold");
        const cv::FileNode trees = stage["weakClassifiers"];
        const std::size_t tree_count = sequence(trees, what + ".weakClassifiers");
        const std::size_t node_step = lbp_ ? 3 + 8 : 4;  // left, right, feature, then 8 subset words or a threshold
        for (std::size_t t = 0; t < tree_count; ++t) {
            const std::string tw = what + ".weakClassifiers[" + std::to_string(t) + "]";
            const cv::FileNode tree = trees[static_cast<int>(t)];
            if (!tree.isMap()) bad(tw, " must be a map");
            const cv::FileNode nodes = tree["internalNodes"], leaves = tree["leafValues"];
            const std::size_t n_values = sequence(nodes, tw + ".internalNodes");
            if (n_values % node_step) bad(tw, ".internalNodes must hold ", node_step, " numbers per node");
            const long long node_count = static_cast<long long>(n_values / node_step);
            if (sequence(leaves, tw + ".leafValues") != static_cast<std::size_t>(node_count + 1))
                bad(tw, ".leafValues must hold one more value than there are nodes (", node_count + 1, ")");
            for (std::size_t k = 0; k < leaves.size(); ++k) real(leaves[static_cast<int>(k)], tw + ".leafValues");
            for (long long n = 0; n < node_count; ++n) {
                const int base = static_cast<int>(n * node_step);
                const std::string nw = tw + " node " + std::to_string(n);
                // a child is a later node (> 0, so no cycles) or a leaf (<= 0, -index)
                for (int c = 0; c < 2; ++c) {
                    const int child = integer(nodes[base + c], nw + (c ? " right" : " left"), -node_count, node_count - 1);
                    if (child > 0 && child <= n) bad(nw, " points back to node ", child);
                }
                integer(nodes[base + 2], nw + " feature", 0, static_cast<long long>(feature_count_) - 1);
                for (std::size_t k = 3; k < node_step; ++k)
                    lbp_ ? (void)integer(nodes[base + static_cast<int>(k)], nw + " subset", INT32_MIN, INT32_MAX)
                         : (void)real(nodes[base + static_cast<int>(k)], nw + " threshold");
            }
        }
    }

    std::string file_;
    bool lbp_ = false;
    int width_ = 0, height_ = 0;
    std::size_t feature_count_ = 0;
};

}  // namespace

struct FaceDetector::Impl {
    std::vector<cv::CascadeClassifier> cascades;
    std::mutex mutex;
};

FaceDetector::FaceDetector(const std::vector<std::string>& cascade_files, const DetectorOptions& options)
    : impl_(std::make_unique<Impl>()), files_(cascade_files), options_(options) {
    using detail::fail;
    if (cascade_files.empty()) fail("cascade_files is empty: give at least one OpenCV cascade XML file");
    // the number of scales searched grows as 1 / log(scale_factor): 1.01 is ~330 scales at 512 px
    detail::require_in("scale_factor", options.scale_factor, 1.01, 10.0, "1.01..10");
    detail::require_in("min_neighbors", options.min_neighbors, 0, 1000, "0..1000");
    if (options.min_size < 0 || options.min_size > kMaxPixels)
        fail("min_size must be in 0..", kMaxPixels, ", got ", options.min_size);
    if (options.max_size < 0 || options.max_size > kMaxPixels)
        fail("max_size must be in 0..", kMaxPixels, ", got ", options.max_size);
    if (options.max_size > 0 && options.max_size < options.min_size)
        fail("max_size (", options.max_size, ") is smaller than min_size (", options.min_size, ")");
    if (options.max_side < 0 || options.max_side > kMaxPixels)
        fail("max_side must be in 0..", kMaxPixels, ", got ", options.max_side);
    for (const auto& file : cascade_files) {
        if (!std::ifstream(file).good()) fail("cascade file '", file, "' does not exist or cannot be read");
        CascadeCheck(file).run();
        cv::CascadeClassifier c;
        bool loaded = false;
        try {
            loaded = c.load(file);
        } catch (const cv::Exception& e) {
            fail("cascade file '", file, "' is not an OpenCV cascade: ", e.err);
        }
        if (!loaded || c.empty()) fail("cascade file '", file, "' is not an OpenCV cascade (it did not load)");
        impl_->cascades.push_back(std::move(c));
    }
}

FaceDetector::~FaceDetector() = default;

namespace {

cv::Mat to_gray8(const ImageView& im) {
    const cv::Mat src = detail::mat_of(im);
    const int depth = src.depth();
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

// Renders have a flat world colour: gray levels within kBackgroundTolerance of the corners'
// value (of 255) count as background.
// The crop keeps kCropMargin pixels plus 1/kCropMarginDivisor of the found extent around it,
// so a cascade window centred on a face at the silhouette's edge still fits.
constexpr int kBackgroundTolerance = 2;
constexpr int kCropMargin = 4;
constexpr int kCropMarginDivisor = 20;

// The bounding box (with a margin) of the pixels that differ from the
// background, when the four corners agree on one flat background value; the
// whole image otherwise. An empty rectangle when nothing differs.
cv::Rect foreground(const cv::Mat& gray) {
    const int w = gray.cols, h = gray.rows;
    const int c[4] = {gray.at<std::uint8_t>(0, 0), gray.at<std::uint8_t>(0, w - 1), gray.at<std::uint8_t>(h - 1, 0),
                      gray.at<std::uint8_t>(h - 1, w - 1)};
    const int bg = c[0];
    for (int v : c)
        if (std::abs(v - bg) > kBackgroundTolerance) return {0, 0, w, h};
    int x0 = w, y0 = h, x1 = -1, y1 = -1;
    for (int y = 0; y < h; ++y) {
        const std::uint8_t* row = gray.ptr<std::uint8_t>(y);
        for (int x = 0; x < w; ++x)
            if (std::abs(row[x] - bg) > kBackgroundTolerance) {
                x0 = std::min(x0, x);
                x1 = std::max(x1, x);
                y0 = std::min(y0, y);
                y1 = std::max(y1, y);
            }
    }
    if (x1 < 0) return {};
    const int margin = kCropMargin + std::max(x1 - x0, y1 - y0) / kCropMarginDivisor;
    x0 = std::max(0, x0 - margin);
    y0 = std::max(0, y0 - margin);
    x1 = std::min(w - 1, x1 + margin);
    y1 = std::min(h - 1, y1 + margin);
    return {x0, y0, x1 - x0 + 1, y1 - y0 + 1};
}

}  // namespace

std::vector<Box> FaceDetector::detect(const ImageView& image, const std::vector<float>& rotations,
                                      int min_size) const {
    if (min_size < -1 || min_size > kMaxPixels) detail::fail("min_size must be in -1..", kMaxPixels, ", got ", min_size);
    if (min_size >= 0 && options_.max_size > 0 && min_size > options_.max_size)
        detail::fail("min_size (", min_size, ") is larger than the detector's max_size (", options_.max_size, ")");
    try {
        return detect_unchecked(image, rotations, min_size < 0 ? options_.min_size : min_size);
    } catch (const cv::Exception& e) {  // OpenCV's own assertion text is no message for a user
        detail::fail("face detection failed on a ", image.width, "x", image.height, " image: ", e.err, " (in ",
                     e.func, ")");
    }
}

namespace {

// The search image: gray, down-sampled to max_side, cropped to the foreground, equalised;
// scale and offset map its pixels back to the input's.
struct SearchImage {
    cv::Mat gray;
    double scale = 1.0;
    cv::Point2d offset{0, 0};
    bool empty = false;
};

SearchImage search_image(const ImageView& image, const DetectorOptions& options) {
    SearchImage s;
    s.gray = to_gray8(image);
    // down-sample for speed; sizes given by the caller are in input pixels
    const int longest = std::max(image.width, image.height);
    if (options.max_side > 0 && longest > options.max_side) {
        s.scale = static_cast<double>(options.max_side) / longest;
        cv::resize(s.gray, s.gray, cv::Size(), s.scale, s.scale, cv::INTER_AREA);
    }
    // a flat background holds no face: search the character's part only
    if (options.crop) {
        cv::Rect fg = foreground(s.gray);
        if (fg.empty()) {
            s.empty = true;
            return s;
        }
        s.gray = s.gray(fg).clone();
        s.offset = cv::Point2d(fg.x, fg.y);
    }
    if (options.equalize) cv::equalizeHist(s.gray, s.gray);
    return s;
}

// gray rotated by angle on a canvas that holds all of it; `back` maps canvas pixels to gray's
cv::Mat rotated(const cv::Mat& gray, float angle, cv::Mat& back) {
    if (angle == 0.0f) {
        back.release();
        return gray;
    }
    cv::Point2f centre(static_cast<float>(gray.cols) * 0.5f, static_cast<float>(gray.rows) * 0.5f);
    cv::Mat rot = cv::getRotationMatrix2D(centre, angle, 1.0);
    cv::Rect2f bbox = cv::RotatedRect(centre, gray.size(), angle).boundingRect2f();
    rot.at<double>(0, 2) += bbox.width / 2.0 - centre.x;
    rot.at<double>(1, 2) += bbox.height / 2.0 - centre.y;
    cv::Mat out;
    cv::warpAffine(gray, out, rot, cv::Size(static_cast<int>(std::ceil(bbox.width)), static_cast<int>(std::ceil(bbox.height))),
                   cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::invertAffineTransform(rot, back);
    return out;
}

// one cascade's rectangles and confidences on one search image
void run_cascade(cv::CascadeClassifier& cascade, const cv::Mat& search, const DetectorOptions& o, int min_side,
                 int max_side, std::vector<cv::Rect>& rects, std::vector<float>& conf) {
    const cv::Size min_sz(min_side, min_side), max_sz(max_side, max_side);
    if (o.confidence == Confidence::LevelWeight) {
        std::vector<int> levels;
        std::vector<double> weights;
        cascade.detectMultiScale(search, rects, levels, weights, o.scale_factor, o.min_neighbors, 0, min_sz, max_sz,
                                 true);
        for (double w : weights) conf.push_back(static_cast<float>(w));
    } else {
        std::vector<int> counts;
        cascade.detectMultiScale(search, rects, counts, o.scale_factor, o.min_neighbors, 0, min_sz, max_sz);
        for (int n : counts) conf.push_back(o.confidence == Confidence::None ? 1.0f : static_cast<float>(n));
    }
}

// a search-image rectangle as a box in input pixels, clipped to the image; false when nothing is left
bool input_box(const cv::Rect& r, const cv::Mat& back, const SearchImage& s, const ImageView& image, Box& box) {
    double cx = r.x + r.width * 0.5, cy = r.y + r.height * 0.5;
    if (!back.empty()) {
        const double bx = back.at<double>(0, 0) * cx + back.at<double>(0, 1) * cy + back.at<double>(0, 2);
        const double by = back.at<double>(1, 0) * cx + back.at<double>(1, 1) * cy + back.at<double>(1, 2);
        cx = bx;
        cy = by;
    }
    cx += s.offset.x;
    cy += s.offset.y;
    const double w = r.width / s.scale, h = r.height / s.scale;
    double x0 = cx / s.scale - w * 0.5, y0 = cy / s.scale - h * 0.5;
    const double x1 = std::min<double>(x0 + w, image.width), y1 = std::min<double>(y0 + h, image.height);
    x0 = std::max(0.0, x0);
    y0 = std::max(0.0, y0);
    if (x1 <= x0 || y1 <= y0) return false;
    box.x = static_cast<float>(x0);
    box.y = static_cast<float>(y0);
    box.w = static_cast<float>(x1 - x0);
    box.h = static_cast<float>(y1 - y0);
    return true;
}

}  // namespace

std::vector<Box> FaceDetector::detect_unchecked(const ImageView& image, const std::vector<float>& rotations,
                                                int min_size) const {
    for (float a : rotations)
        if (!std::isfinite(a)) detail::fail("rotations holds a non-finite angle (", a, ")");
    const SearchImage s = search_image(image, options_);
    if (s.empty) return {};
    const int min_side = static_cast<int>(std::lround(min_size * s.scale));
    const int max_side = static_cast<int>(std::lround(options_.max_size * s.scale));
    std::vector<float> angles{0.0f};
    for (float a : rotations)
        if (std::fmod(std::fabs(a), 360.0f) != 0.0f) angles.push_back(a);

    std::vector<Box> boxes;
    std::lock_guard<std::mutex> lock(impl_->mutex);
    for (float angle : angles) {
        cv::Mat back;  // 2x3 affine from search pixels to (scaled) input pixels
        const cv::Mat search = rotated(s.gray, angle, back);
        for (std::size_t c = 0; c < impl_->cascades.size(); ++c) {
            std::vector<cv::Rect> rects;
            std::vector<float> conf;
            run_cascade(impl_->cascades[c], search, options_, min_side, max_side, rects, conf);
            for (std::size_t i = 0; i < rects.size(); ++i) {
                Box box{};
                if (!input_box(rects[i], back, s, image, box)) continue;
                box.confidence = i < conf.size() ? conf[i] : 1.0f;
                box.cascade = static_cast<int>(c);
                box.angle = angle;
                boxes.push_back(box);
            }
        }
    }
    return boxes;
}

}  // namespace facekeep
