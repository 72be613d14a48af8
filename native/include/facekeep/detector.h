// 2D face detection with OpenCV cascade classifiers (thesis §3.3).
//
// A FaceDetector owns one or more loaded cascades (Haar or LBP) and runs all of
// them on every image it is given; their boxes are returned together, each with
// the index of the cascade that found it. Optionally the image is also searched
// at in-plane rotations (a tilted head), and those boxes are mapped back.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace facekeep {

enum class PixelType { UInt8, Float32 };

// A borrowed image: height rows of width pixels of `channels` interleaved
// values (1 gray, 3 RGB, 4 RGBA), top row first, rows `row_stride` values apart
// (0 = tightly packed). Float32 pixels are in [0, 1].
struct ImageView {
    const void* data = nullptr;
    int width = 0;
    int height = 0;
    int channels = 0;
    PixelType type = PixelType::UInt8;
    std::size_t row_stride = 0;
};

enum class Confidence {
    Neighbors,    // number of raw detections merged into the box (OpenCV's numDetections)
    LevelWeight,  // OpenCV's level weight: the last stage's sum, from detectMultiScale3
    None,         // always 1
};

struct DetectorOptions {
    double scale_factor = 1.1;   // 1.01..10: step between detection scales
    int min_neighbors = 3;       // 0..1000: raw detections needed to keep a box
    int min_size = 0;            // 0..65536 pixels of the input image; 0 = the cascade's window
    int max_size = 0;            // 0..65536 pixels of the input image; 0 = no limit
    bool equalize = true;        // histogram equalisation of the gray image
    int max_side = 0;            // 0..65536: down-sample so the longer side is at most this; 0 = never
    bool crop = true;            // search only the part that differs from a flat background
    Confidence confidence = Confidence::Neighbors;
};

struct Box {
    float x, y, w, h;    // pixels of the input image, origin top-left
    float confidence;    // see Confidence
    int cascade;         // index into the cascade list
    float angle;         // in-plane rotation (degrees, counter-clockwise) the box was found at
};

class FaceDetector {
public:
    // cascade_files: paths of OpenCV cascade XML files (at least one). A file
    // that is missing, does not load, or holds anything OpenCV would evaluate out of
    // bounds (rectangles outside the window, node or feature indices out of range,
    // mismatched counts) throws std::invalid_argument naming it and the problem.
    // options: checked, std::invalid_argument on a value out of range.
    FaceDetector(const std::vector<std::string>& cascade_files, const DetectorOptions& options = {});
    ~FaceDetector();
    FaceDetector(const FaceDetector&) = delete;
    FaceDetector& operator=(const FaceDetector&) = delete;

    // image: see ImageView; width, height >= 1. rotations: extra in-plane angles in
    // degrees (0 is always searched first and need not be listed). Boxes are
    // clipped to the image. min_size: this call's smallest box side in input pixels
    // (-1: the options'; 0: the cascade window), e.g. a close-up that frames the face
    // need not search small faces. Thread-safe (calls on one detector are serialised).
    std::vector<Box> detect(const ImageView& image, const std::vector<float>& rotations = {}, int min_size = -1) const;

    const std::vector<std::string>& cascade_files() const { return files_; }
    const DetectorOptions& options() const { return options_; }

private:
    std::vector<Box> detect_unchecked(const ImageView& image, const std::vector<float>& rotations, int min_size) const;
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::vector<std::string> files_;
    DetectorOptions options_;
};

}  // namespace facekeep
