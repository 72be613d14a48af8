#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "facekeep/morphology.h"
#include "test_util.h"

using namespace facekeep;
using F = std::vector<float>;

namespace {
// 4---5---6---7
// | / | / | / |
// 0---1---2---3       grid(3, 1): triangles (0,1,5) (0,5,4) (1,2,6) (1,6,5) (2,3,7) (2,7,6)
// one-rings: 0:{1,4,5} 1:{0,2,5,6} 2:{1,3,6,7} 3:{2,7} 4:{0,5} 5:{0,1,4,6} 6:{1,2,5,7} 7:{2,3,6}
struct Strip {
    test::TriMesh g = test::grid(3, 1, 0, 3, 0, 1, 0);
    Mesh mesh{g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count()};
};
F run(void (*fn)(const Mesh&, const float*, float*, int), const Mesh& m, const F& in, int it) {
    F out(in.size());
    fn(m, in.data(), out.data(), it);
    return out;
}
}  // namespace

TEST(Morphology, DilateUsesTheMeanOfInitiallyNonZeroNeighbours) {
    Strip s;
    F in = {2, 0, 0, 0, 0, 4, 0, 0};
    // 1: mean(2, 4) = 3; 4: mean(2, 4) = 3; 6: mean(4) = 4; 2 only touches vertices that were 0
    EXPECT_EQ(run(dilate, s.mesh, in, 1), (F{2, 3, 0, 0, 3, 4, 4, 0}));
    // second pass: 2: mean(3, 4) = 3.5; 7: mean(4) = 4
    EXPECT_EQ(run(dilate, s.mesh, in, 2), (F{2, 3, 3.5f, 0, 3, 4, 4, 4}));
    EXPECT_EQ(run(dilate, s.mesh, in, 0), in);
}

TEST(Morphology, ErodeZeroesVerticesWithAZeroNeighbour) {
    Strip s;
    F in = {2, 3, 0, 0, 3, 4, 4, 0};
    // 1 touches 2, 6 touches 2 and 7; 0, 4 and 5 see only non-zero neighbours
    EXPECT_EQ(run(erode, s.mesh, in, 1), (F{2, 0, 0, 0, 3, 4, 0, 0}));
    // second pass on {2, 0, 0, 0, 3, 4, 0, 0}: 0 and 5 touch vertex 1; 4's ring {0, 5} was still non-zero
    EXPECT_EQ(run(erode, s.mesh, in, 2), (F{0, 0, 0, 0, 3, 0, 0, 0}));
}

TEST(Morphology, CloseFillsAHole) {
    // 3 x 3 grid, all scored but the centre (vertex 4): closing fills it
    //  6 7 8
    //  3 . 5
    //  0 1 2
    auto g = test::grid(2, 2, 0, 2, 0, 2, 0);
    Mesh m(g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count());
    F in = {1, 1, 1, 1, 0, 1, 1, 1, 1};
    F out = run(close, m, in, 1);
    // after dilation every vertex is 1, so erosion keeps all of them
    EXPECT_EQ(out, (F{1, 1, 1, 1, 1, 1, 1, 1, 1}));
}

TEST(Morphology, SeamTwinsEndEqual) {
    // the strip again, with vertex 8 a copy of vertex 5 used by the last two triangles' neighbour
    Strip s;
    test::TriMesh g = s.g;
    g.positions.insert(g.positions.end(), {1, 1, 0});  // same place as vertex 5
    g.triangles[7] = 8;                                // (1,6,5) -> (1,6,8)
    Mesh m(g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count());
    F in = {2, 0, 0, 0, 0, 4, 0, 0, 0};
    F out = run(dilate, m, in, 1);
    EXPECT_EQ(out[8], out[5]);
    EXPECT_EQ(out, (F{2, 3, 0, 0, 3, 4, 4, 0, 4}));
}

TEST(Morphology, BadInputThrows) {
    Strip s;
    F in(8, 0.0f), out(8);
    EXPECT_THROW(dilate(s.mesh, in.data(), out.data(), -1), std::invalid_argument);
    in[3] = NAN;
    EXPECT_THROW(close(s.mesh, in.data(), out.data(), 1), std::invalid_argument);
}
