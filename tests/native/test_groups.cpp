#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "facekeep/groups.h"
#include "test_util.h"

using namespace facekeep;

namespace {
test::TriMesh triangle_at(float x, float z0, float z1, float z2) {
    test::TriMesh t;
    t.positions = {x, 0, z0, x + 0.1f, 0, z1, x + 0.05f, 0, z2};
    t.triangles = {0, 1, 2};
    return t;
}
}  // namespace

TEST(Groups, LabelsFollowConnectivity) {
    // strip 0..7 as in the morphology tests: scores on 0 and 3 are not connected
    auto g = test::grid(3, 1, 0, 3, 0, 1, 0);
    Mesh m(g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count());
    std::vector<float> s = {1, 0, 0, 1, 1, 0, 0, 1};
    std::vector<std::int32_t> labels(8);
    EXPECT_EQ(label_groups(m, s.data(), labels.data()), 2);
    EXPECT_EQ(labels, (std::vector<std::int32_t>{1, 0, 0, 2, 1, 0, 0, 2}));
}

// Three separate triangles on a model 2 units tall (z from 0 to 2):
//   B at z mean 1.9 (scores 1.0), C beside B (mean 1.9, 0.15 away, scores 0.5),
//   A at z mean 0.1 (scores 1.5).
// biased: A 1.5 * (1 + 0.1/2) = 1.575, B 1.0 * (1 + 1.9/2) = 1.95 -> B dominates;
// C lies within 0.1 * 2 = 0.2 of B and is kept; A is zeroed.
TEST(Groups, HeightBiasPicksTheHighGroup) {
    test::TriMesh all = triangle_at(0, 0, 0, 0.3f);
    test::append(all, triangle_at(1, 1.7f, 2, 2));
    test::append(all, triangle_at(1.15f, 1.7f, 2, 2));
    Mesh m(all.positions.data(), all.vertex_count(), all.triangles.data(), all.triangle_count());
    std::vector<float> s = {1.5f, 1.5f, 1.5f, 1, 1, 1, 0.5f, 0.5f, 0.5f}, out(9);
    FilterInfo info = filter_groups(m, s.data(), {0, 0, 1}, 0.1f, out.data());
    EXPECT_EQ(info.group_count, 3);
    EXPECT_EQ(info.dominant_group, 2);
    EXPECT_NEAR(info.biased_max_score, 1.95f, 1e-5);
    EXPECT_NEAR(info.groups[0].biased_score, 1.575f, 1e-5);
    EXPECT_NEAR(info.groups[0].height_bias, 1.05f, 1e-5);
    EXPECT_EQ(info.kept_groups, (std::vector<int>{2, 3}));
    EXPECT_FLOAT_EQ(info.model_height, 2.0f);
    EXPECT_EQ(out, (std::vector<float>{0, 0, 0, 1, 1, 1, 0.5f, 0.5f, 0.5f}));

    // with keep_distance 0 only the dominant group stays
    filter_groups(m, s.data(), {0, 0, 1}, 0.0f, out.data());
    EXPECT_EQ(out, (std::vector<float>{0, 0, 0, 1, 1, 1, 0, 0, 0}));
    // upside down (up = -Z) the low triangle becomes the top one
    FilterInfo flipped = filter_groups(m, s.data(), {0, 0, -1}, 0.1f, out.data());
    EXPECT_EQ(flipped.dominant_group, 1);
}

TEST(Groups, NoScoresNoGroups) {
    auto g = test::grid(1, 1, 0, 1, 0, 1, 0);
    Mesh m(g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count());
    std::vector<float> s(4, 0.0f), out(4, 9.0f);
    FilterInfo info = filter_groups(m, s.data(), {0, 0, 1}, 0.1f, out.data());
    EXPECT_EQ(info.group_count, 0);
    EXPECT_EQ(info.dominant_group, 0);
    EXPECT_EQ(info.biased_max_score, 0.0f);
    EXPECT_TRUE(info.kept_groups.empty());
    EXPECT_EQ(out, s);
    EXPECT_THROW(filter_groups(m, s.data(), {0, 0, 0}, 0.1f, out.data()), std::invalid_argument);
    EXPECT_THROW(filter_groups(m, s.data(), {0, 0, 1}, -1.0f, out.data()), std::invalid_argument);
}

// A single 1M-vertex component must not overflow the stack.
TEST(Groups, HugeComponentIsIterative) {
    auto g = test::grid(499999, 1, 0, 1, 0, 1e-3f, 0);
    Mesh m(g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count(), 0.0f);
    std::vector<float> s(m.vertex_count(), 1.0f);
    std::vector<std::int32_t> labels(m.vertex_count());
    EXPECT_EQ(label_groups(m, s.data(), labels.data()), 1);
    EXPECT_EQ(labels.back(), 1);
}
