#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <stdexcept>

#include "uv_sphere.h"
#include "facekeep/simplify.h"
#include "test_util.h"

using namespace facekeep;

namespace {

SimplifyResult run(const test::TriMesh& m, std::size_t target, const float* importance = nullptr,
                   float factor = 0.0f, bool keep = false, int refit = SimplifyOptions{}.refit_iterations) {
    SimplifyOptions o;
    o.target_triangles = target;
    o.importance_factor = factor;
    o.keep_positions = keep;
    o.refit_iterations = refit;
    return simplify(m.positions.data(), m.vertex_count(), m.triangles.data(), m.triangle_count(), importance, o);
}

std::array<double, 3> at(const SimplifyResult& r, std::uint32_t v) {
    return {r.positions[3 * v], r.positions[3 * v + 1], r.positions[3 * v + 2]};
}

double area(const SimplifyResult& r) {
    double sum = 0;
    for (std::size_t t = 0; t < r.triangles.size(); t += 3) {
        auto a = at(r, r.triangles[t]), b = at(r, r.triangles[t + 1]), c = at(r, r.triangles[t + 2]);
        double ux = b[0] - a[0], uy = b[1] - a[1], vx = c[0] - a[0], vy = c[1] - a[1];
        sum += 0.5 * (ux * vy - uy * vx);
    }
    return sum;
}

// edges by their end positions: how many result triangles hold each
std::map<std::pair<std::array<double, 3>, std::array<double, 3>>, int> edge_counts(const SimplifyResult& r) {
    std::map<std::pair<std::array<double, 3>, std::array<double, 3>>, int> out;
    for (std::size_t t = 0; t < r.triangles.size(); t += 3)
        for (int k = 0; k < 3; ++k) {
            auto a = at(r, r.triangles[t + k]), b = at(r, r.triangles[t + (k + 1) % 3]);
            ++out[a < b ? std::make_pair(a, b) : std::make_pair(b, a)];
        }
    return out;
}

// a closed UV sphere of radius 1 with a little noise along the normal (uv_sphere.h)
test::TriMesh noisy_sphere(int seg, float noise, unsigned seed) {
    test::TriMesh m;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-noise, noise);
    facekeep::bench::uv_sphere(seg, seg / 2, [&] { return 1.0 + u(rng); }, m.positions, m.triangles);
    return m;
}

}  // namespace

// A flat 10 x 10 grid on the unit square: 200 triangles. Inside vertices go first (zero
// error), the border's only along the border; the square's outline survives down to 2
// triangles: area 1, the four corners, and every kept vertex stays where it was.
TEST(Simplify, GridKeepsItsBorder) {
    auto g = test::grid(10, 10, 0, 1, 0, 1, 0);
    auto r = run(g, 2);
    EXPECT_EQ(r.triangles.size(), 6u);
    EXPECT_NEAR(area(r), 1.0, 1e-6);
    std::set<std::uint32_t> kept(r.triangles.begin(), r.triangles.end());
    EXPECT_EQ(kept, (std::set<std::uint32_t>{0, 10, 110, 120}));
    EXPECT_FLOAT_EQ(r.error, 0.0f);
    // half way: still the whole square, no vertex has left the border
    auto half = run(g, 100);
    EXPECT_LE(half.triangles.size() / 3, 100u);
    EXPECT_NEAR(area(half), 1.0, 1e-6);
    for (auto& [e, count] : edge_counts(half))
        if (count == 1)
            for (const auto& p : {e.first, e.second})
                EXPECT_TRUE(p[0] == 0 || p[0] == 1 || p[1] == 0 || p[1] == 1) << p[0] << " " << p[1];
}

// The grid with a bump (so the collapses cost something and the order matters) cut at
// x = 0.5 into two UV islands: the seam's vertices are given twice (left and right copies at
// one position); `right` gets the right island's vertices, `right_copy` each seam vertex's copy.
test::TriMesh seamed_grid(std::set<std::uint32_t>& right, std::map<std::uint32_t, std::uint32_t>& right_copy) {
    auto g = test::grid(10, 10, 0, 1, 0, 1, 0);
    for (std::size_t v = 0; v < g.vertex_count(); ++v) {
        const float x = g.positions[3 * v] - 0.5f, y = g.positions[3 * v + 1] - 0.5f;
        g.positions[3 * v + 2] = 0.3f * std::exp(-8.0f * (x * x + y * y));
    }
    for (int j = 0; j <= 10; ++j) {
        const auto v = static_cast<std::uint32_t>(j * 11 + 5);
        right_copy[v] = static_cast<std::uint32_t>(g.vertex_count());
        g.positions.insert(g.positions.end(), {g.positions[3 * v], g.positions[3 * v + 1], g.positions[3 * v + 2]});
    }
    for (std::size_t t = 0; t < g.triangle_count(); ++t) {
        float cx = 0;
        for (int k = 0; k < 3; ++k) cx += g.positions[3 * g.triangles[3 * t + k]] / 3;
        if (cx < 0.5f) continue;
        for (int k = 0; k < 3; ++k) {
            auto& c = g.triangles[3 * t + k];
            if (right_copy.count(c)) c = right_copy[c];
            right.insert(c);
        }
    }
    for (auto [v, copy] : right_copy) right.insert(copy);
    return g;
}

// The seamed grid stays closed along the seam (no edge by position has one triangle except
// on the square's outline) and no triangle mixes the islands' vertices: the left island's
// triangles keep left wedges, the right's right ones.
TEST(Simplify, SeamStaysClosed) {
    std::set<std::uint32_t> right;
    std::map<std::uint32_t, std::uint32_t> right_copy;
    auto g = seamed_grid(right, right_copy);
    auto r = run(g, 40);
    EXPECT_LE(r.triangles.size() / 3, 40u);
    for (std::size_t t = 0; t < r.triangles.size(); t += 3) {
        int on_right = 0;
        for (int k = 0; k < 3; ++k) on_right += right.count(r.triangles[t + k]) ? 1 : 0;
        EXPECT_TRUE(on_right == 0 || on_right == 3) << "triangle " << t / 3 << " mixes the islands";
    }
    for (auto [v, copy] : right_copy)  // a seam vertex's two copies still share a position
        EXPECT_EQ(at(r, v), at(r, copy));
    for (auto& [e, count] : edge_counts(r)) {
        EXPECT_LE(count, 2);
        if (count == 1)
            for (const auto& p : {e.first, e.second})
                EXPECT_TRUE(p[0] == 0 || p[0] == 1 || p[1] == 0 || p[1] == 1) << "open edge at " << p[0] << " " << p[1];
    }
}

// A vertex that moved says where on the input it is now, so its UVs can be read there: an
// input triangle of its own island (never across the seam), barycentric weights that sum to
// 1, and a point on the input at least as near its new place as its old place is (its old
// triangles are the walk's start). A vertex that did not move, and every vertex with
// keep_positions, says nothing.
TEST(Simplify, MovedVerticesSayWhereTheirCornerDataIsNow) {
    std::set<std::uint32_t> right;
    std::map<std::uint32_t, std::uint32_t> right_copy;
    auto g = seamed_grid(right, right_copy);
    auto r = run(g, 40);
    ASSERT_EQ(r.resample_triangle.size(), g.vertex_count());
    ASSERT_EQ(r.resample_weights.size(), 3 * g.vertex_count());
    std::size_t moved = 0, seam_moved = 0;
    for (std::uint32_t v = 0; v < g.vertex_count(); ++v) {
        const std::array<double, 3> was{g.positions[3 * v], g.positions[3 * v + 1], g.positions[3 * v + 2]};
        const auto now = at(r, v);
        const std::uint32_t t = r.resample_triangle[v];
        if (now == was) {
            EXPECT_EQ(t, kNone) << "vertex " << v << " did not move";
            continue;
        }
        ++moved;
        seam_moved += right_copy.count(v) ? 1 : 0;
        ASSERT_LT(t, g.triangle_count()) << "vertex " << v << " moved";
        double sum = 0, dist_now = 0, dist_was = 0;
        std::array<double, 3> q{};
        for (int k = 0; k < 3; ++k) {
            const float b = r.resample_weights[3 * v + k];
            EXPECT_GE(b, -1e-6f);
            sum += b;
            const std::uint32_t c = g.triangles[3 * t + k];
            EXPECT_EQ(right.count(c), right.count(v)) << "vertex " << v << " reads across the seam";
            for (int j = 0; j < 3; ++j) q[j] += b * g.positions[3 * c + j];
        }
        EXPECT_NEAR(sum, 1.0, 1e-5);
        for (int j = 0; j < 3; ++j) {
            dist_now += (q[j] - now[j]) * (q[j] - now[j]);
            dist_was += (was[j] - now[j]) * (was[j] - now[j]);
        }
        EXPECT_LE(std::sqrt(dist_now), std::sqrt(dist_was) + 1e-6);
    }
    EXPECT_GT(moved, 0u);
    EXPECT_GT(seam_moved, 0u);  // the seam's left copies moved too: their reads stay on the left
    auto kept = run(g, 40, nullptr, 0.0f, true);
    for (std::uint32_t t : kept.resample_triangle) EXPECT_EQ(t, kNone);
}

// Two equal bumps on a grid, one of them important: at a third of the triangles the
// important bump keeps more of its vertices than the other, which without importance keeps
// as many as its twin (within a few; the grid's diagonals are mirrored between them).
TEST(Simplify, ImportanceKeepsVerticesLonger) {
    auto g = test::grid(20, 10, 0, 2, 0, 1, 0);
    std::vector<float> w(g.vertex_count(), 0.0f);
    std::vector<int> bump(g.vertex_count(), 0);
    for (std::size_t v = 0; v < g.vertex_count(); ++v) {
        const float x = g.positions[3 * v], y = g.positions[3 * v + 1];
        const float da = std::hypot(x - 0.5f, y - 0.5f), db = std::hypot(x - 1.5f, y - 0.5f);
        g.positions[3 * v + 2] = 0.2f * (std::exp(-20 * da * da) + std::exp(-20 * db * db));
        bump[v] = da < 0.3f ? 1 : db < 0.3f ? 2 : 0;
        if (bump[v] == 2) w[v] = 1.0f;
    }
    auto kept = [&](const SimplifyResult& r, int which) {
        std::set<std::uint32_t> vs(r.triangles.begin(), r.triangles.end());
        return std::count_if(vs.begin(), vs.end(), [&](std::uint32_t v) { return bump[v] == which; });
    };
    auto plain = run(g, g.triangle_count() / 3);
    EXPECT_LE(std::abs(kept(plain, 1) - kept(plain, 2)), 3) << kept(plain, 1) << " " << kept(plain, 2);
    auto weighted = run(g, g.triangle_count() / 3, w.data(), 10.0f);
    EXPECT_GT(kept(weighted, 2), kept(weighted, 1) + 5) << kept(weighted, 1) << " " << kept(weighted, 2);
    EXPECT_GT(kept(weighted, 2), kept(plain, 2));
}

// A closed, noisy sphere to 10 %: closed and manifold still (every edge in two triangles),
// every triangle facing out (no flips), and the surface within a few noise amplitudes.
TEST(Simplify, NoisySphereStaysClosedAndOriented) {
    auto s = noisy_sphere(48, 0.01f, 7);
    auto r = run(s, s.triangle_count() / 10);
    EXPECT_LE(r.triangles.size() / 3, s.triangle_count() / 10);
    EXPECT_GE(r.triangles.size() / 3, s.triangle_count() / 10 - 2);
    for (auto& [e, count] : edge_counts(r)) EXPECT_EQ(count, 2);
    std::size_t edge_on = 0;
    for (std::size_t t = 0; t < r.triangles.size(); t += 3) {
        auto a = at(r, r.triangles[t]), b = at(r, r.triangles[t + 1]), c = at(r, r.triangles[t + 2]);
        std::array<double, 3> u{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        std::array<double, 3> n{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
        const std::array<double, 3> m{a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]};
        const double cosine = (n[0] * m[0] + n[1] * m[1] + n[2] * m[2]) /
                              std::sqrt((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) * (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]));
        // a flip faces in (cosine near -1); a thin triangle along a great circle may stand on
        // edge (near 0), which is no flip
        EXPECT_GT(cosine, -0.2) << "triangle " << t / 3 << " faces inward";
        edge_on += cosine < 0.5;
    }
    EXPECT_LE(edge_on, r.triangles.size() / 3 / 50);
    for (std::uint32_t v : r.triangles) {
        auto p = at(r, v);
        EXPECT_NEAR(std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]), 1.0, 0.05);
    }
    EXPECT_GT(r.error, 0.0f);
}

// keep_positions: the result is a subset of the input, positions bit-identical; the moved
// survivors of the default differ from the input only at kept vertices that moved.
TEST(Simplify, KeepPositionsIsAVertexSubset) {
    auto s = noisy_sphere(24, 0.02f, 3);
    auto kept = run(s, 100, nullptr, 0.0f, true);
    EXPECT_EQ(kept.positions, s.positions);
    auto moved = run(s, 100);
    std::size_t changed = 0;
    for (std::size_t i = 0; i < s.positions.size(); ++i) changed += moved.positions[i] != s.positions[i];
    EXPECT_GT(changed, 0u);
    // plain mode is the same with importance 0 as without importance
    std::vector<float> zero(s.vertex_count(), 0.0f);
    EXPECT_EQ(run(s, 100, zero.data(), 5.0f).triangles, moved.triangles);
}

TEST(Simplify, TargetErrorStops) {
    auto s = noisy_sphere(24, 0.0f, 1);
    SimplifyOptions o;
    o.target_error = 0.01f;
    auto r = simplify(s.positions.data(), s.vertex_count(), s.triangles.data(), s.triangle_count(), nullptr, o);
    EXPECT_LE(r.error, 0.01f);
    EXPECT_GT(r.triangles.size() / 3, 4u);
    EXPECT_LT(r.triangles.size() / 3, s.triangle_count());
}

TEST(Simplify, DegenerateInputIsDroppedOrRefused) {
    auto g = test::grid(2, 2, 0, 1, 0, 1, 0);
    // a triangle with a repeated corner and an isolated vertex: dropped, ignored
    g.triangles.insert(g.triangles.end(), {0, 0, 1});
    g.positions.insert(g.positions.end(), {5, 5, 5});
    auto r = run(g, 0);
    EXPECT_EQ(r.input_triangles, 8u);
    for (auto v : r.triangles) EXPECT_NE(v, 9u);
    for (std::size_t t = 0; t < r.triangles.size(); t += 3)
        EXPECT_FALSE(r.triangles[t] == r.triangles[t + 1] || r.triangles[t + 1] == r.triangles[t + 2] ||
                     r.triangles[t] == r.triangles[t + 2]);
    SimplifyOptions o;
    auto bad_index = g.triangles;
    bad_index[4] = 99;
    EXPECT_THROW(simplify(g.positions.data(), g.vertex_count(), bad_index.data(), g.triangle_count(), nullptr, o),
                 std::invalid_argument);
    auto nan = g.positions;
    nan[3] = NAN;
    EXPECT_THROW(simplify(nan.data(), g.vertex_count(), g.triangles.data(), g.triangle_count(), nullptr, o),
                 std::invalid_argument);
    std::vector<float> w(g.vertex_count(), 2.0f);
    EXPECT_THROW(simplify(g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count(), w.data(), o),
                 std::invalid_argument);
    o.importance_factor = -1;
    EXPECT_THROW(simplify(g.positions.data(), g.vertex_count(), g.triangles.data(), g.triangle_count(), nullptr, o),
                 std::invalid_argument);
    EXPECT_THROW(simplify(g.positions.data(), 0, g.triangles.data(), 0, nullptr, SimplifyOptions{}),
                 std::invalid_argument);
}

namespace {

// f(point, corner) for points spread over every triangle of r (a barycentric grid of `steps`
// intervals; corner: whether the point is one of the triangle's corners)
template <class F>
void for_each_point(const SimplifyResult& r, int steps, F f) {
    for (std::size_t t = 0; t < r.triangles.size(); t += 3) {
        const auto a = at(r, r.triangles[t]), b = at(r, r.triangles[t + 1]), c = at(r, r.triangles[t + 2]);
        for (int i = 0; i <= steps; ++i)
            for (int j = 0; i + j <= steps; ++j) {
                const double u = double(i) / steps, v = double(j) / steps, w = 1 - u - v;
                std::array<double, 3> q;
                for (int k = 0; k < 3; ++k) q[k] = u * a[k] + v * b[k] + w * c[k];
                f(q, i == steps || j == steps || i + j == 0);
            }
    }
}

// the distance from p to the nearest triangle of r (brute force over finely spread points:
// enough for a test, independent of the code under test)
double distance_to(const SimplifyResult& r, const std::array<double, 3>& p) {
    double best = 1e300;
    for_each_point(r, 12, [&](const std::array<double, 3>& q, bool) {
        double d = 0;
        for (int k = 0; k < 3; ++k) d += (q[k] - p[k]) * (q[k] - p[k]);
        best = std::min(best, d);
    });
    return std::sqrt(best);
}

}  // namespace

// The fit after the collapses: on a sphere taken to 10 %, the collapses leave chords inside
// the input; the fit moves the LOD's vertices so its surface passes nearer the input's
// vertices (mean distance at most 0.8x) while its own vertices stay near the sphere (the
// LOD-to-input side: both distances together are smaller), and it stays closed and facing out.
TEST(Simplify, RefitBringsTheSurfaceNearer) {
    auto s = noisy_sphere(32, 0.0f, 1);
    const std::size_t target = s.triangle_count() / 10;
    auto plain = run(s, target, nullptr, 0.0f, false, 0);
    auto fitted = run(s, target);
    EXPECT_EQ(fitted.triangles, plain.triangles);  // the fit moves vertices only
    double before = 0, after = 0, worst = 0;
    for (std::size_t v = 0; v < s.vertex_count(); ++v) {
        const std::array<double, 3> p{s.positions[3 * v], s.positions[3 * v + 1], s.positions[3 * v + 2]};
        const double d = distance_to(plain, p);
        before += d, worst = std::max(worst, d);
        after += distance_to(fitted, p);
    }
    EXPECT_LT(after, 0.8 * before) << before / double(s.vertex_count()) << " -> " << after / double(s.vertex_count());
    // both ways together nearer: input-to-LOD plus LOD-surface-to-sphere (points spread over
    // every LOD triangle) means; and no vertex thrown off (within twice the collapses' worst
    // distance of the sphere)
    auto off_sphere = [&](const SimplifyResult& r, double* most) {
        double sum = 0;
        std::size_t count = 0;
        for_each_point(r, 6, [&](const std::array<double, 3>& q, bool corner) {
            const double d = std::fabs(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]) - 1.0);
            sum += d, ++count;
            if (corner) *most = std::max(*most, d);
        });
        return sum / double(count);
    };
    double most_plain = 0, most_fitted = 0;
    const double n = double(s.vertex_count());
    EXPECT_LT(after / n + off_sphere(fitted, &most_fitted), before / n + off_sphere(plain, &most_plain));
    EXPECT_LE(most_fitted, 2 * worst);
    for (auto& [e, count] : edge_counts(fitted)) EXPECT_EQ(count, 2);
    for (std::size_t t = 0; t < fitted.triangles.size(); t += 3) {
        auto a = at(fitted, fitted.triangles[t]), b = at(fitted, fitted.triangles[t + 1]),
             c = at(fitted, fitted.triangles[t + 2]);
        std::array<double, 3> u{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        std::array<double, 3> n{u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
        EXPECT_GT(n[0] * (a[0] + b[0] + c[0]) + n[1] * (a[1] + b[1] + c[1]) + n[2] * (a[2] + b[2] + c[2]), 0.0);
    }
}

// Open borders stay where they were through the fit: a bumpy grid's outline vertices keep
// their input positions exactly, while inner ones move.
TEST(Simplify, RefitKeepsOpenBordersInPlace) {
    auto g = test::grid(12, 12, 0, 1, 0, 1, 0);
    for (std::size_t v = 0; v < g.vertex_count(); ++v) {
        const float x = g.positions[3 * v], y = g.positions[3 * v + 1];
        g.positions[3 * v + 2] = 0.1f * std::sin(6.0f * x) * std::cos(5.0f * y);
    }
    auto fitted = run(g, 40);
    auto plain = run(g, 40, nullptr, 0.0f, false, 0);
    std::size_t inner_moved = 0;
    for (std::uint32_t v : std::set<std::uint32_t>(fitted.triangles.begin(), fitted.triangles.end())) {
        const float x = g.positions[3 * v], y = g.positions[3 * v + 1];
        const bool outline = x == 0.0f || x == 1.0f || y == 0.0f || y == 1.0f;
        if (outline)
            for (int k = 0; k < 3; ++k) EXPECT_EQ(fitted.positions[3 * v + k], g.positions[3 * v + k]) << "vertex " << v;
        else
            inner_moved += at(fitted, v) != at(plain, v);
    }
    EXPECT_GT(inner_moved, 0u);
}

TEST(Simplify, RefitOptionsAreChecked) {
    auto s = noisy_sphere(8, 0.0f, 1);
    SimplifyOptions o;
    o.refit_iterations = -1;
    EXPECT_THROW(simplify(s.positions.data(), s.vertex_count(), s.triangles.data(), s.triangle_count(), nullptr, o),
                 std::invalid_argument);
    o = SimplifyOptions{};
    o.refit_regularization = 0.0f;
    EXPECT_THROW(simplify(s.positions.data(), s.vertex_count(), s.triangles.data(), s.triangle_count(), nullptr, o),
                 std::invalid_argument);
    o = SimplifyOptions{};
    o.refit_reverse_weight = std::nanf("");
    EXPECT_THROW(simplify(s.positions.data(), s.vertex_count(), s.triangles.data(), s.triangle_count(), nullptr, o),
                 std::invalid_argument);
}
