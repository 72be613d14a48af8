#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "facekeep/weights.h"
#include "test_util.h"

using namespace facekeep;
using F = std::vector<float>;

TEST(Weights, DecimationWeightsFollowSimplygon) {
    F s = {0, 1, 2, 4}, out(4);
    decimation_weights(s.data(), 4, 2.0f, out.data());
    EXPECT_EQ(out, (F{1, 1.5f, 2, 3}));
    F zero(4, 0.0f);
    decimation_weights(zero.data(), 4, 2.0f, out.data());
    EXPECT_EQ(out, (F{1, 1, 1, 1}));
    EXPECT_THROW(decimation_weights(s.data(), 4, -1.0f, out.data()), std::invalid_argument);
}

TEST(Weights, ImportanceIsNormalised) {
    F s = {0, 1, 2, 4}, out(4);
    importance_weights(s.data(), 4, out.data());
    EXPECT_EQ(out, (F{0, 0.25f, 0.5f, 1}));
    F zero(4, 0.0f);
    importance_weights(zero.data(), 4, out.data());
    EXPECT_EQ(out, zero);
    s[1] = NAN;
    EXPECT_THROW(importance_weights(s.data(), 4, out.data()), std::invalid_argument);
}

// strip 0..7 (see the morphology tests); one-rings 0:{1,4,5} 3:{2,7} 5:{0,1,4,6}
TEST(Weights, SmoothAveragesTheOneRing) {
    auto g = test::grid(3, 1, 0, 3, 0, 1, 0);
    Mesh m(g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count());
    F in = {1, 0, 0, 0, 0, 0, 0, 0}, out(8);
    smooth(m, in.data(), out.data(), 1, 0.5f);
    // 0: 0.5 * 1 + 0.5 * mean(0, 0, 0) = 0.5; 1: 0.5 * mean(1, 0, 0, 0) = 0.125; 4: 0.5 * mean(1, 0) = 0.25
    EXPECT_EQ(out, (F{0.5f, 0.125f, 0, 0, 0.25f, 0.125f, 0, 0}));
    smooth(m, in.data(), out.data(), 0, 0.5f);
    EXPECT_EQ(out, in);
    F ones(8, 1.0f);
    smooth(m, ones.data(), out.data(), 5, 0.7f);
    for (float v : out) EXPECT_FLOAT_EQ(v, 1.0f);
    EXPECT_THROW(smooth(m, in.data(), out.data(), 1, 1.5f), std::invalid_argument);
    EXPECT_THROW(smooth(m, in.data(), out.data(), -1, 0.5f), std::invalid_argument);
}
