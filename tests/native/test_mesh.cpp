#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "facekeep/mesh.h"
#include "test_util.h"

using facekeep::Mesh;
using facekeep::test::grid;
using facekeep::test::TriMesh;
using V = std::vector<std::uint32_t>;

// 0---1---2
// | \ | \ |
// 3---4---5      (grid(2, 1) numbers the bottom row first: 0 1 2 / 3 4 5)
TEST(Mesh, GridOneRing) {
    TriMesh g = grid(2, 1, 0, 2, 0, 1, 0);
    Mesh m(g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count());
    EXPECT_EQ(m.vertex_count(), 6u);
    EXPECT_EQ(m.triangle_count(), 4u);
    EXPECT_EQ(m.node_count(), 6u);
    // triangles (0,1,4) (0,4,3) (1,2,5) (1,5,4)
    EXPECT_EQ(m.neighbors(0), (V{1, 3, 4}));
    EXPECT_EQ(m.neighbors(1), (V{0, 2, 4, 5}));
    EXPECT_EQ(m.neighbors(4), (V{0, 1, 3, 5}));
    EXPECT_EQ(m.neighbors(2), (V{1, 5}));
    EXPECT_EQ(m.component_count(), 1u);
    auto b = m.bounds();
    EXPECT_EQ(b[0], 0.0f);
    EXPECT_EQ(b[3], 2.0f);
    EXPECT_EQ(b[4], 1.0f);
    EXPECT_THROW(m.neighbors(6), std::out_of_range);
}

// A UV seam: the quad 0-1-2-3 split along the diagonal 0-2, the second
// triangle with its own copies 4 (= 0) and 5 (= 2).
//   3-----2/5
//   |   /  |
//   0/4----1
TEST(Mesh, SeamVerticesAreWelded) {
    std::vector<float> p = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 0, 1, 1, 0};
    std::vector<std::uint32_t> t = {4, 1, 5, 0, 2, 3};
    Mesh m(p.data(), 6, t.data(), 2);
    EXPECT_EQ(m.node_count(), 4u);
    EXPECT_EQ(m.vertex_node()[4], m.vertex_node()[0]);
    EXPECT_EQ(m.vertex_node()[5], m.vertex_node()[2]);
    // 1 and 3 share no triangle but both touch the welded diagonal
    EXPECT_EQ(m.neighbors(1), (V{0, 2}));
    EXPECT_EQ(m.neighbors(3), (V{0, 2}));
    EXPECT_EQ(m.neighbors(4), (V{1, 2, 3}));
    EXPECT_EQ(m.component_count(), 1u);
}

// Two pieces (a quad, then a triangle of its own) and an isolated vertex: labels by lowest
// vertex, seam twins share their node's label.
TEST(Mesh, ComponentLabelsNumberPiecesByTheirLowestVertex) {
    std::vector<float> p = {5, 5, 5, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 0, 3, 0, 0, 4, 0, 0, 3, 1, 0};
    // vertex 0 isolated; 1..4 a quad (5 = 1's seam twin); 6..8 a triangle
    std::vector<std::uint32_t> t = {5, 2, 3, 1, 3, 4, 6, 7, 8};
    Mesh m(p.data(), 9, t.data(), 3);
    EXPECT_EQ(m.component_labels(), (V{0, 1, 1, 1, 1, 1, 2, 2, 2}));
    EXPECT_EQ(m.component_count(), 3u);
    Mesh weld(p.data(), 9, t.data(), 3, 1e-6f, false);
    EXPECT_THROW(weld.component_labels(), std::logic_error);
}

// Without connectivity (the simplifier's weld): the same nodes, no one-ring.
TEST(Mesh, WeldOnlyGivesTheSameNodes) {
    std::vector<float> p = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 0, 1, 1, 0};
    std::vector<std::uint32_t> t = {4, 1, 5, 0, 2, 3};
    Mesh full(p.data(), 6, t.data(), 2), weld(p.data(), 6, t.data(), 2, 1e-6f, false);
    EXPECT_EQ(weld.vertex_node(), full.vertex_node());
    EXPECT_EQ(weld.node_first_vertex(), full.node_first_vertex());
    EXPECT_TRUE(weld.node_adjacency().empty());
    EXPECT_EQ(full.valid_triangle_count(), 2u);
}

// Triangle soup (3 vertices per triangle, as MD2/OBJ conversions give) is one piece.
TEST(Mesh, TriangleSoupIsConnected) {
    TriMesh g = grid(4, 4, 0, 1, 0, 1, 0);
    TriMesh soup;
    for (auto v : g.triangles) {
        for (int k = 0; k < 3; ++k) soup.positions.push_back(g.positions[3 * v + k]);
        soup.triangles.push_back(static_cast<std::uint32_t>(soup.triangles.size()));
    }
    Mesh m(soup.positions.data(), soup.vertex_count(), soup.triangles.data(), soup.triangle_count());
    EXPECT_EQ(m.vertex_count(), 96u);
    EXPECT_EQ(m.node_count(), 25u);
    EXPECT_EQ(m.component_count(), 1u);
}

TEST(Mesh, SeparatePartsStaySeparate) {
    TriMesh a = grid(1, 1, 0, 1, 0, 1, 0);
    facekeep::test::append(a, grid(1, 1, 0, 1, 0, 1, 0.5f));  // an "eye" in front, not touching
    std::vector<float> loose = {5, 5, 5};
    a.positions.insert(a.positions.end(), loose.begin(), loose.end());
    Mesh m(a.positions.data(), a.vertex_count(), a.triangles.data(), a.triangle_count());
    EXPECT_EQ(m.node_count(), 9u);
    EXPECT_EQ(m.component_count(), 3u);
    EXPECT_TRUE(m.neighbors(8).empty());
}

TEST(Mesh, ToleranceControlsWelding) {
    // diagonal 1: vertex 2 sits 1e-4 from vertex 0
    std::vector<float> p = {0, 0, 0, 1, 0, 0, 1e-4f, 0, 0};
    std::vector<std::uint32_t> t;
    EXPECT_EQ(Mesh(p.data(), 3, t.data(), 0, 0.0f).node_count(), 3u);
    EXPECT_EQ(Mesh(p.data(), 3, t.data(), 0, 1e-5f).node_count(), 3u);
    EXPECT_EQ(Mesh(p.data(), 3, t.data(), 0, 1e-3f).node_count(), 2u);
    std::vector<float> same = {0, 0, 0, 1, 0, 0, 0, 0, 0};
    EXPECT_EQ(Mesh(same.data(), 3, t.data(), 0, 0.0f).node_count(), 2u);
}

// The hash grid must find every pair a brute-force search finds, also across cell borders.
TEST(Mesh, WeldMatchesBruteForce) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 1.0f), jitter(-4e-4f, 4e-4f);
    std::vector<float> p;
    for (int i = 0; i < 400; ++i) {
        float x = u(rng), y = u(rng), z = u(rng);
        p.insert(p.end(), {x, y, z});
        if (i % 3 == 0) p.insert(p.end(), {x + jitter(rng), y + jitter(rng), z + jitter(rng)});
    }
    const std::size_t n = p.size() / 3;
    std::vector<std::uint32_t> t;
    Mesh m(p.data(), n, t.data(), 0, 1e-3f);
    const double tol = 1e-3 * m.diagonal();
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < i; ++j) {
            double d2 = 0;
            for (int k = 0; k < 3; ++k) d2 += (p[3 * i + k] - p[3 * j + k]) * (p[3 * i + k] - p[3 * j + k]);
            if (d2 <= tol * tol) EXPECT_EQ(m.vertex_node()[i], m.vertex_node()[j]) << i << " " << j;
        }
    EXPECT_LT(m.node_count(), n);
}

TEST(Mesh, DegenerateTrianglesAreSkipped) {
    TriMesh g = grid(1, 1, 0, 1, 0, 1, 0);
    g.triangles.insert(g.triangles.end(), {0, 0, 1, 2, 2, 2});
    Mesh m(g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count());
    EXPECT_EQ(m.triangle_count(), 4u);
    EXPECT_EQ(m.valid_triangle_count(), 2u);
    EXPECT_EQ(m.neighbors(0), (V{1, 2, 3}));
}

TEST(Mesh, BadInputThrows) {
    std::vector<float> p = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    std::vector<std::uint32_t> t = {0, 1, 2};
    EXPECT_THROW(Mesh(p.data(), 0, t.data(), 0), std::invalid_argument);
    std::vector<std::uint32_t> bad = {0, 1, 3};
    try {
        Mesh(p.data(), 3, bad.data(), 1);
        FAIL() << "out-of-range index accepted";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("triangles[0, 2] = 3"), std::string::npos) << e.what();
    }
    std::vector<float> nan = p;
    nan[4] = std::nanf("");
    try {
        Mesh(nan.data(), 3, t.data(), 1);
        FAIL() << "NaN accepted";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("positions"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("row 1"), std::string::npos) << e.what();
    }
    EXPECT_THROW(Mesh(p.data(), 3, t.data(), 1, -1.0f), std::invalid_argument);
    EXPECT_THROW(Mesh(p.data(), 3, t.data(), 1, INFINITY), std::invalid_argument);
}
