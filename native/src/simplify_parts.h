// The simplifier's parts that both its stages use (no public API): the collapses
// (simplify.cpp) and the fit after them (refit.cpp) share the nodes, the quadrics, the big
// arrays' allocator and the test of a triangle that turned over.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <vector>
#if defined(__linux__)
#include <sys/mman.h>
#endif

#include <glm/glm.hpp>

namespace facekeep::simplify_detail {

using D3 = glm::dvec3;

constexpr double kMinTurnCos2 = 0.25882 * 0.25882;  // cos(75 degrees), squared
constexpr double kMinSliver2 = 1e-6;                   // (2 x area / longest edge^2)^2 at least

// An allocator for the simplifier's big arrays (nodes, triangles, heap): above 2 MiB they are
// 2 MiB-aligned and marked for transparent huge pages (Linux, where THP is "madvise"), so a
// 1M-triangle run takes a few hundred page faults instead of ~40,000 (BM_Simplify's time:
// docs/measurements.md).
template <class T>
struct BigAllocator {
    using value_type = T;
    static constexpr std::size_t kHuge = std::size_t{2} << 20;
    BigAllocator() = default;
    template <class U>
    BigAllocator(const BigAllocator<U>&) {}
    T* allocate(std::size_t n) {
        const std::size_t bytes = n * sizeof(T);
#if defined(_WIN32)
        // no std::aligned_alloc there (aligned blocks must go back through _aligned_free),
        // and no transparent huge pages to align for
        if (true) {
#else
        if (bytes < kHuge) {
#endif
            if (void* p = std::malloc(bytes ? bytes : 1)) return static_cast<T*>(p);
            throw std::bad_alloc();
        }
#if !defined(_WIN32)
        const std::size_t rounded = (bytes + kHuge - 1) / kHuge * kHuge;
        void* p = std::aligned_alloc(kHuge, rounded);
        if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
        madvise(p, rounded, MADV_HUGEPAGE);  // advice only: without THP nothing changes
#endif
        return static_cast<T*>(p);
#endif
    }
    void deallocate(T* p, std::size_t) { std::free(p); }
    template <class U>
    bool operator==(const BigAllocator<U>&) const { return true; }
    template <class U>
    bool operator!=(const BigAllocator<U>&) const { return false; }
};
template <class T>
using BigVector = std::vector<T, BigAllocator<T>>;

// The point of triangle abc nearest p (Ericson, Real-Time Collision Detection, 5.1.5): its
// barycentric weights in w, the squared distance returned.
inline double closest_on_triangle(const D3& p, const D3& a, const D3& b, const D3& c, double w[3]) {
    auto at = [&](double u, double v, double x) {
        w[0] = u, w[1] = v, w[2] = x;
        const D3 d = p - (u * a + v * b + x * c);
        return glm::dot(d, d);
    };
    const D3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return at(1, 0, 0);
    const D3 bp = p - b;
    const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return at(0, 1, 0);
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const double v = d1 / (d1 - d3);
        return at(1 - v, v, 0);
    }
    const D3 cp = p - c;
    const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return at(0, 0, 1);
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        const double x = d2 / (d2 - d6);
        return at(1 - x, 0, x);
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {
        const double x = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return at(0, 1 - x, x);
    }
    const double sum = va + vb + vc;
    if (!(sum > 0)) return at(1, 0, 0);  // zero area
    const double v = vb / sum, x = vc / sum;
    return at(1 - v - x, v, x);
}

// The symmetric 4x4 quadric of Garland & Heckbert: error(p) = p'Ap + 2b'p + c, with the
// total weight (area) of its planes, so error / weight is a mean squared distance.
struct Quadric {
    double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0, b0 = 0, b1 = 0, b2 = 0, c = 0, w = 0;

    // the plane n.p + d = 0 (n unit length) with weight `weight`
    static Quadric plane(const D3& n, double d, double weight) {
        Quadric q;
        q.a00 = weight * n[0] * n[0];
        q.a01 = weight * n[0] * n[1];
        q.a02 = weight * n[0] * n[2];
        q.a11 = weight * n[1] * n[1];
        q.a12 = weight * n[1] * n[2];
        q.a22 = weight * n[2] * n[2];
        q.b0 = weight * n[0] * d;
        q.b1 = weight * n[1] * d;
        q.b2 = weight * n[2] * d;
        q.c = weight * d * d;
        q.w = weight;
        return q;
    }
    Quadric& operator+=(const Quadric& o) {
        a00 += o.a00, a01 += o.a01, a02 += o.a02, a11 += o.a11, a12 += o.a12, a22 += o.a22;
        b0 += o.b0, b1 += o.b1, b2 += o.b2, c += o.c, w += o.w;
        return *this;
    }
    double eval(const D3& p) const {
        const double x = p[0], y = p[1], z = p[2];
        const double r = a00 * x * x + a11 * y * y + a22 * z * z + 2 * (a01 * x * y + a02 * x * z + a12 * y * z) +
                         2 * (b0 * x + b1 * y + b2 * z) + c;
        return r > 0 ? r : 0;
    }
};

inline Quadric sum(const Quadric& a, const Quadric& b) {
    Quadric q = a;
    q += b;
    return q;
}

// What a collapse reads and writes of a node, in one place (a collapse lands in a cold part
// of the mesh: one cache miss per node instead of one per array).
struct Node {
    Quadric q;
    D3 pos{0.0};
    float weight = 0.0f;            // importance
    std::uint32_t stamp = 0;        // visit marks
    std::uint32_t blocked = 0xffffffffu;  // the first of its blocked collapses (simplify.cpp), or none
    std::uint8_t alive = 1, locked = 0, border = 0, free = 1;
};

// Whether a triangle whose (unnormalised) normal was `before` and is `after` now, its corners
// now a, b, c, is spoiled: turned by more than a right angle, or within 15 degrees of that (so
// that step after step cannot turn it over), or a needle whose normal is noise (area below
// 1e-3 of its longest edge squared, a 0.06 degree sliver). A triangle of zero area before has
// no orientation to keep.
inline bool spoiled(const D3& before, const D3& after, const D3& a, const D3& b, const D3& c) {
    if (glm::dot(before, before) <= 0) return false;
    const double d = glm::dot(before, after);
    if (d <= 0 || d * d < kMinTurnCos2 * glm::dot(before, before) * glm::dot(after, after)) return true;
    const D3 ab = b - a, ac = c - a, bc = c - b;
    const double longest = std::max({glm::dot(ab, ab), glm::dot(ac, ac), glm::dot(bc, bc)});
    return glm::dot(after, after) < kMinSliver2 * longest * longest;
}

// The simplifier's nodes and triangles, as the fit reads and moves them.
struct LodView {
    BigVector<Node>& node;
    const BigVector<std::uint32_t>& tri;  // per triangle: 3 nodes, then its 3 corners' input vertices
    const BigVector<std::uint8_t>& tri_alive;
};

}  // namespace facekeep::simplify_detail
