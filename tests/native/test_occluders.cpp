#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "facekeep/occluders.h"
#include "test_util.h"

using facekeep::Occluders;

// One quad [-1, 1]^2 at z = 0.
TEST(Occluders, SegmentsThroughAQuad) {
    auto q = facekeep::test::grid(1, 1, -1, 1, -1, 1, 0);
    Occluders occ(q.positions.data(), q.vertex_count(), q.triangles.data(), q.triangle_count());
    const float o[3] = {0.2f, 0.3f, 1.0f}, down[3] = {0, 0, -2};
    EXPECT_TRUE(occ.occluded(o, down, 0.0f, 1.0f));    // reaches z = -1
    EXPECT_FALSE(occ.occluded(o, down, 0.0f, 0.49f));  // stops before z = 0
    const float side[3] = {3, 0, -2};
    EXPECT_FALSE(occ.occluded(o, side, 0.0f, 1.0f));   // passes beside the quad (x = 0.2 + 1.5 at z = 0)

    // batches (more than one packet, plus a remainder) agree with single rays
    const int n = 21;
    std::vector<float> org, dir, tn(n, 0.0f), tf(n);
    for (int i = 0; i < n; ++i) {
        org.insert(org.end(), {-1.5f + 0.15f * static_cast<float>(i), 0.0f, 1.0f});
        dir.insert(dir.end(), {0.0f, 0.0f, -2.0f});
        tf[i] = i % 4 == 0 ? 0.3f : 1.0f;
    }
    std::vector<std::uint8_t> out(n);
    occ.occluded_batch(n, org.data(), dir.data(), tn.data(), tf.data(), out.data());
    for (int i = 0; i < n; ++i)
        EXPECT_EQ(out[i] != 0, occ.occluded(&org[3 * i], &dir[3 * i], 0.0f, tf[i])) << "ray " << i;
    EXPECT_EQ(out[7], 1);  // x = -0.45, reaches z = -1
    EXPECT_EQ(out[0], 0);  // x = -1.5, beside
    EXPECT_EQ(out[8], 0);  // stops at z = 0.4
}

TEST(Occluders, BadInputThrows) {
    std::vector<float> p = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    std::vector<std::uint32_t> t = {0, 1, 2}, bad = {0, 1, 7};
    EXPECT_THROW(Occluders(p.data(), 3, t.data(), 0), std::invalid_argument);
    EXPECT_THROW(Occluders(p.data(), 0, t.data(), 1), std::invalid_argument);
    EXPECT_THROW(Occluders(p.data(), 3, bad.data(), 1), std::invalid_argument);
    p[0] = INFINITY;
    EXPECT_THROW(Occluders(p.data(), 3, t.data(), 1), std::invalid_argument);
}
