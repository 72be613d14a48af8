#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "facekeep/sampling.h"

using facekeep::Vec3;

namespace {
void expect_vec(const Vec3& a, const Vec3& b) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(a[k], b[k], 1e-6) << "component " << k;
}
const Vec3 kZ{0, 0, 1};
}  // namespace

TEST(Sampling, FrameForZUpFacesMinusY) {
    auto f = facekeep::frame_from_up(kZ);
    expect_vec(f[0], {0, -1, 0});
    expect_vec(f[1], {1, 0, 0});
    expect_vec(f[2], {0, 0, 1});
    auto y = facekeep::frame_from_up({0, 2, 0});
    expect_vec(y[0], {0, 0, 1});
    expect_vec(y[2], {0, 1, 0});
    EXPECT_THROW(facekeep::frame_from_up({0, 0, 0}), std::invalid_argument);
    EXPECT_THROW(facekeep::frame_from_up({NAN, 0, 1}), std::invalid_argument);
}

TEST(Sampling, LatLongSingleLatitudeIsTheEquator) {
    auto d = facekeep::latlong_directions(4, 1, kZ);
    ASSERT_EQ(d.size(), 4u);
    expect_vec(d[0], {0, -1, 0});
    expect_vec(d[1], {1, 0, 0});
    expect_vec(d[2], {0, 1, 0});
    expect_vec(d[3], {-1, 0, 0});
}

TEST(Sampling, LatLongLatitudesSkipThePoles) {
    // M = 3: latitudes 180/4 * j - 90 = -45, 0, 45
    auto d = facekeep::latlong_directions(2, 3, kZ);
    ASSERT_EQ(d.size(), 6u);
    const float s = std::sqrt(0.5f);
    expect_vec(d[0], {0, -s, -s});
    expect_vec(d[1], {0, s, -s});
    expect_vec(d[2], {0, -1, 0});
    expect_vec(d[4], {0, -s, s});
    EXPECT_THROW(facekeep::latlong_directions(0, 1, kZ), std::invalid_argument);
    EXPECT_THROW(facekeep::latlong_directions(4, 0, kZ), std::invalid_argument);
}

TEST(Sampling, GeosphereLevelsAddOnlyNewVertices) {
    auto l0 = facekeep::geosphere_directions(0, kZ);
    ASSERT_EQ(l0.size(), 6u);
    expect_vec(l0[0], {0, -1, 0});
    expect_vec(l0[4], {0, 0, 1});
    expect_vec(l0[5], {0, 0, -1});
    std::vector<Vec3> all = l0;
    const std::size_t counts[] = {12, 48, 192, 768};
    for (int level = 1; level <= 4; ++level) {
        auto l = facekeep::geosphere_directions(level, kZ);
        ASSERT_EQ(l.size(), counts[level - 1]) << "level " << level;
        for (const auto& v : l) {
            EXPECT_NEAR(std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), 1.0, 1e-6);
            for (const auto& w : all) {
                float d = std::fabs(v[0] - w[0]) + std::fabs(v[1] - w[1]) + std::fabs(v[2] - w[2]);
                ASSERT_GT(d, 1e-4f) << "level " << level << " repeats a direction";
            }
        }
        all.insert(all.end(), l.begin(), l.end());
    }
    // level 1 holds the midpoint of front and up
    auto l1 = facekeep::geosphere_directions(1, kZ);
    const float s = std::sqrt(0.5f);
    bool found = false;
    for (const auto& v : l1) found |= std::fabs(v[1] + s) < 1e-6 && std::fabs(v[2] - s) < 1e-6;
    EXPECT_TRUE(found);
    EXPECT_THROW(facekeep::geosphere_directions(-1, kZ), std::invalid_argument);
    EXPECT_THROW(facekeep::geosphere_directions(9, kZ), std::invalid_argument);
}
