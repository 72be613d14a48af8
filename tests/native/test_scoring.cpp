#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "facekeep/scoring.h"
#include "test_util.h"

using namespace facekeep;
using facekeep::test::grid;

namespace {
// 5 x 5 vertices on z = 0, x and y in {-1, -0.5, 0, 0.5, 1}; index = row * 5 + col,
// row 0 at y = -1. Seen by an orthographic camera from z = 5 over [-2, 2]^2 on a
// 100 x 100 image: pixel x = 25 * x + 50, y = 50 - 25 * y.
struct Scene {
    test::TriMesh g = grid(4, 4, -1, 1, -1, 1, 0);
    Mesh mesh{g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count()};
    test::Mat4 view = test::look_down_z(5);
    test::Mat4 proj = test::ortho(2, 1, 10);
    std::vector<float> scores = std::vector<float>(25, 0.0f);
    int at(float x, float y) const { return static_cast<int>(std::lround((y + 1) * 2) * 5 + std::lround((x + 1) * 2)); }
};
}  // namespace

//   box 25..75 px: inscribed circle centre (50, 50), r = 25 px = 1 world unit
TEST(ScoreView, RadialGainInsideTheInscribedCircle) {
    Scene s;
    Occluders occ(s.g.positions.data(), s.g.vertex_count(), s.g.triangles.data(), s.g.triangle_count());
    const float rect[4] = {25, 25, 50, 50};
    std::size_t gained = score_view(s.mesh, occ, s.view.data(), s.proj.data(), 100, 100, rect, 1, 4, s.scores.data());
    EXPECT_EQ(gained, 9u);  // the centre, 4 at d = 0.5, 4 at d = 0.707; d = 1 is on the circle: out
    EXPECT_FLOAT_EQ(s.scores[s.at(0, 0)], 1.0f);
    EXPECT_FLOAT_EQ(s.scores[s.at(0.5f, 0)], 0.5f);
    EXPECT_FLOAT_EQ(s.scores[s.at(0, -0.5f)], 0.5f);
    EXPECT_NEAR(s.scores[s.at(0.5f, 0.5f)], 1.0f - std::sqrt(0.5f), 1e-6);
    EXPECT_EQ(s.scores[s.at(1, 0)], 0.0f);
    EXPECT_EQ(s.scores[s.at(-1, -1)], 0.0f);

    // accumulates, and a 5th column scales the gain
    const float weighted[5] = {25, 25, 50, 50, 2.0f};
    score_view(s.mesh, occ, s.view.data(), s.proj.data(), 100, 100, weighted, 1, 5, s.scores.data());
    EXPECT_FLOAT_EQ(s.scores[s.at(0, 0)], 3.0f);
    EXPECT_FLOAT_EQ(s.scores[s.at(-0.5f, 0)], 1.5f);
}

// A blocker at z = 1 over x >= 0.25 hides the right half from the camera.
//   camera (z = 5)
//        |  [=====]   blocker, x in [0.25, 2]
//   o  o  o  o  o     grid at z = 0
TEST(ScoreView, OnlyVisibleVerticesGain) {
    Scene s;
    test::TriMesh all = s.g;
    test::append(all, grid(1, 1, 0.25f, 2, -2, 2, 1));
    Occluders occ(all.positions.data(), all.vertex_count(), all.triangles.data(), all.triangle_count());
    const float rect[4] = {25, 25, 50, 50};
    std::size_t gained = score_view(s.mesh, occ, s.view.data(), s.proj.data(), 100, 100, rect, 1, 4, s.scores.data());
    EXPECT_EQ(gained, 6u);
    EXPECT_FLOAT_EQ(s.scores[s.at(0, 0)], 1.0f);
    EXPECT_FLOAT_EQ(s.scores[s.at(-0.5f, 0)], 0.5f);
    EXPECT_EQ(s.scores[s.at(0.5f, 0)], 0.0f);
    EXPECT_EQ(s.scores[s.at(0.5f, 0.5f)], 0.0f);
}

// A block character seen from the front, along an axis (its front toward +z here): every box's
// back corners lie exactly behind its front corners, and the segment to a corner touches the
// boxes only along sides and edges, which ray tracing calls a hit or a miss by rounding (such
// corners came out seen at one size and hidden at another). At any size, exactly the front
// corners gain.
TEST(ScoreView, ABlockCharacterSeenAlongAnAxisGainsAtItsFrontCornersAtAnySize) {
    // legs, body, arms, head: (x0, z0, y0) - (x1, z1, y1) in block units, y up, front z = z1
    const float boxes[6][6] = {{-4, -2, 0, 0, 2, 12}, {0, -2, 0, 4, 2, 12}, {-4, -2, 12, 4, 2, 24},
                               {-8, -2, 12, -4, 2, 24}, {4, -2, 12, 8, 2, 24}, {-4, -4, 24, 4, 4, 32}};
    const std::uint32_t sides[36] = {0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4,
                                     2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5};
    for (float size : {0.01f, 0.058f, 1.0f, 5.8f, 100.0f}) {
        std::vector<float> pos;
        std::vector<std::uint32_t> tri;
        std::vector<bool> front;
        for (const auto& b : boxes) {
            const std::uint32_t first = static_cast<std::uint32_t>(pos.size() / 3);
            for (int i = 0; i < 8; ++i) {
                const float x = (i & 1) ? b[3] : b[0], z = (i & 2) ? b[4] : b[1], y = (i & 4) ? b[5] : b[2];
                // centred on the body, so that the camera looks down the z axis at it
                pos.insert(pos.end(), {size * x, size * (y - 16), size * z});
                front.push_back((i & 2) != 0);
            }
            for (std::uint32_t k : sides) tri.push_back(first + k);
        }
        const std::size_t n = pos.size() / 3;
        Mesh mesh(pos.data(), n, tri.data(), tri.size() / 3);
        Occluders occ(pos.data(), n, tri.data(), tri.size() / 3);
        const test::Mat4 view = test::look_down_z(40 * size);
        const test::Mat4 proj = test::ortho(20 * size, 1 * size, 80 * size);
        const float rect[4] = {-100, -100, 300, 300};  // a circle over the whole character
        std::vector<float> scores(n, 0.0f);
        score_view(mesh, occ, view.data(), proj.data(), 100, 100, rect, 1, 4, scores.data());
        for (std::size_t v = 0; v < n; ++v) {
            if (front[v]) EXPECT_GT(scores[v], 0.0f) << "front corner " << v << " at size " << size;
            else EXPECT_EQ(scores[v], 0.0f) << "back corner " << v << " at size " << size;
        }
    }
}

// Perspective camera at z = 5, 90 degree field of view: x_ndc = x / 5.
TEST(ScoreView, PerspectiveProjection) {
    Scene s;
    Occluders occ(s.mesh.positions().data(), s.mesh.vertex_count(), s.mesh.triangles().data(), s.mesh.triangle_count());
    auto proj = test::perspective(1.0f, 0.1f, 100.0f);
    // vertex (0.5, 0) -> ndc 0.1 -> pixel 55; circle centre 50, r = 10: gain 0.5
    const float rect[4] = {40, 40, 20, 20};
    std::size_t gained = score_view(s.mesh, occ, s.view.data(), proj.data(), 100, 100, rect, 1, 4, s.scores.data());
    EXPECT_EQ(gained, 9u);
    EXPECT_FLOAT_EQ(s.scores[s.at(0, 0)], 1.0f);
    EXPECT_NEAR(s.scores[s.at(0.5f, 0)], 0.5f, 1e-5);
    EXPECT_NEAR(s.scores[s.at(0, 0.5f)], 0.5f, 1e-5);
}

// Rows go down in the image: a box in the upper half scores the +y vertices.
TEST(ScoreView, ImageRowsStartAtTheTop) {
    Scene s;
    Occluders occ(s.g.positions.data(), s.g.vertex_count(), s.g.triangles.data(), s.g.triangle_count());
    const float rect[4] = {40, 15, 20, 20};  // centre (50, 25): world y = 1
    score_view(s.mesh, occ, s.view.data(), s.proj.data(), 100, 100, rect, 1, 4, s.scores.data());
    EXPECT_FLOAT_EQ(s.scores[s.at(0, 1)], 1.0f);
    EXPECT_EQ(s.scores[s.at(0, -1)], 0.0f);
}

TEST(ScoreView, BoxesAreClippedNotRejected) {
    Scene s;
    Occluders occ(s.g.positions.data(), s.g.vertex_count(), s.g.triangles.data(), s.g.triangle_count());
    // reaches past the left edge: clipped to 0..50 x 25..75, circle centre (25, 50), r = 25
    const float rects[3 * 4] = {-50, 25, 100, 50, 500, 500, 10, 10, 30, 30, 0, 10};
    std::size_t gained = score_view(s.mesh, occ, s.view.data(), s.proj.data(), 100, 100, rects, 3, 4, s.scores.data());
    EXPECT_FLOAT_EQ(s.scores[s.at(-1, 0)], 1.0f);
    EXPECT_FLOAT_EQ(s.scores[s.at(-0.5f, 0)], 0.5f);
    EXPECT_EQ(s.scores[s.at(0.5f, 0)], 0.0f);
    EXPECT_EQ(gained, 6u);  // (-1, 0), (-0.5, 0), and (-1, +-0.5), (-0.5, +-0.5); the other two boxes are skipped
}

TEST(ScoreView, VerticesBehindTheCameraDoNotGain) {
    Scene s;
    Occluders occ(s.g.positions.data(), s.g.vertex_count(), s.g.triangles.data(), s.g.triangle_count());
    auto behind = test::look_down_z(-5);  // camera at z = -5 looking down -Z: the grid is behind it
    const float rect[4] = {0, 0, 100, 100};
    EXPECT_EQ(score_view(s.mesh, occ, behind.data(), s.proj.data(), 100, 100, rect, 1, 4, s.scores.data()), 0u);
}

TEST(ScoreView, BadInputThrowsAndWritesNothing) {
    Scene s;
    Occluders occ(s.g.positions.data(), s.g.vertex_count(), s.g.triangles.data(), s.g.triangle_count());
    const float rect[4] = {25, 25, 50, 50};
    test::Mat4 singular{};
    EXPECT_THROW(score_view(s.mesh, occ, s.view.data(), singular.data(), 100, 100, rect, 1, 4, s.scores.data()),
                 std::invalid_argument);
    test::Mat4 nan_view = s.view;
    nan_view[5] = NAN;
    EXPECT_THROW(score_view(s.mesh, occ, nan_view.data(), s.proj.data(), 100, 100, rect, 1, 4, s.scores.data()),
                 std::invalid_argument);
    EXPECT_THROW(score_view(s.mesh, occ, s.view.data(), s.proj.data(), 0, 100, rect, 1, 4, s.scores.data()),
                 std::invalid_argument);
    EXPECT_THROW(score_view(s.mesh, occ, s.view.data(), s.proj.data(), 100, 100, rect, 1, 3, s.scores.data()),
                 std::invalid_argument);
    const float nan_rect[4] = {25, NAN, 50, 50};
    EXPECT_THROW(score_view(s.mesh, occ, s.view.data(), s.proj.data(), 100, 100, nan_rect, 1, 4, s.scores.data()),
                 std::invalid_argument);
    for (float v : s.scores) EXPECT_EQ(v, 0.0f);
}
