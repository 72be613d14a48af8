// Half-edge collapse simplification with quadric error and multiplicative importance.
//
// Based on: Garland & Heckbert 1997 (plane quadrics, optimal placement, a priority queue of
// collapses), Hoppe 1999 / meshoptimizer's meshopt_simplify (collapses onto an existing
// vertex's attributes, vertex kinds for seams and borders, a flip check per changed
// triangle), the link condition of Dey et al. 1999 against non-manifold results.
// Planes have weight 1 each, not their area (as Blender's Decimate): measured at ratio 0.1
// against Blender's plain Decimate, area weights gave MakeHuman 2.0x its face error, unit
// weights 1.0x.
// Data flow: weld (Mesh) -> triangles on nodes, per-node triangle lists -> edge counts ->
// quadrics (surface + border planes) -> locked / border nodes (edge counts per node) -> a
// heap of nodes by their cheapest collapse -> pop, check it is allowed (else block that
// target and re-evaluate), collapse, re-evaluate the survivor and its ring -> the live
// triangles, over the caller's vertices.
#include "facekeep/simplify.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <new>
#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "check.h"
#include "facekeep/mesh.h"

namespace facekeep {
namespace {

constexpr double kMinTurnCos2 = 0.25882 * 0.25882;  // cos(75 degrees), squared
constexpr double kMinSliver2 = 1e-6;                   // (2 x area / longest edge^2)^2 at least

using D3 = std::array<double, 3>;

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
        if (bytes < kHuge) {
            if (void* p = std::malloc(bytes ? bytes : 1)) return static_cast<T*>(p);
            throw std::bad_alloc();
        }
        const std::size_t rounded = (bytes + kHuge - 1) / kHuge * kHuge;
        void* p = std::aligned_alloc(kHuge, rounded);
        if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
        madvise(p, rounded, MADV_HUGEPAGE);  // advice only: without THP nothing changes
#endif
        return static_cast<T*>(p);
    }
    void deallocate(T* p, std::size_t) { std::free(p); }
    template <class U>
    bool operator==(const BigAllocator<U>&) const { return true; }
    template <class U>
    bool operator!=(const BigAllocator<U>&) const { return false; }
};
template <class T>
using BigVector = std::vector<T, BigAllocator<T>>;

D3 sub(const D3& a, const D3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
D3 cross(const D3& a, const D3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const D3& a, const D3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// The point of triangle abc nearest p (Ericson, Real-Time Collision Detection, 5.1.5): its
// barycentric weights in w, the squared distance returned.
double closest_on_triangle(const D3& p, const D3& a, const D3& b, const D3& c, double w[3]) {
    auto at = [&](double u, double v, double x) {
        w[0] = u, w[1] = v, w[2] = x;
        const D3 q = {u * a[0] + v * b[0] + x * c[0], u * a[1] + v * b[1] + x * c[1], u * a[2] + v * b[2] + x * c[2]};
        const D3 d = sub(p, q);
        return dot(d, d);
    };
    const D3 ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return at(1, 0, 0);
    const D3 bp = sub(p, b);
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return at(0, 1, 0);
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const double v = d1 / (d1 - d3);
        return at(1 - v, v, 0);
    }
    const D3 cp = sub(p, c);
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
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

Quadric sum(const Quadric& a, const Quadric& b) {
    Quadric q = a;
    q += b;
    return q;
}

// A 4-ary min-heap of nodes keyed by their best collapse's cost, with each node's place
// kept, so a node's key is updated in place: one entry per node, never a stale one.
class NodeHeap {
public:
    explicit NodeHeap(std::size_t n) : place_(n, kNone) {}
    bool empty() const { return items_.empty(); }
    bool contains(std::uint32_t node) const { return place_[node] != kNone; }
    std::uint32_t top() const { return items_[0].node; }
    float key(std::uint32_t node) const { return items_[place_[node]].key; }  // node must be in the heap
    void set(std::uint32_t node, float key) {
        if (place_[node] == kNone) {
            place_[node] = static_cast<std::uint32_t>(items_.size());
            items_.push_back({key, node});
            up(place_[node]);
            return;
        }
        const std::uint32_t i = place_[node];
        const float old = items_[i].key;
        if (old == key) return;
        items_[i].key = key;
        if (before(items_[i], Item{old, node})) up(i);
        else down(i);
    }
    void remove(std::uint32_t node) {
        const std::uint32_t i = place_[node];
        if (i == kNone) return;
        place_[node] = kNone;
        const Item last = items_.back();
        items_.pop_back();
        if (i == items_.size()) return;
        items_[i] = last;
        place_[last.node] = i;
        up(i);
        down(place_[last.node]);
    }

private:
    struct Item {
        float key;
        std::uint32_t node;
    };
    // equal keys: the lower node first, so a run's result does not depend on the heap's history
    static bool before(const Item& a, const Item& b) { return a.key < b.key || (a.key == b.key && a.node < b.node); }
    void put(std::uint32_t i, const Item& it) {
        items_[i] = it;
        place_[it.node] = i;
    }
    void up(std::uint32_t i) {
        const Item it = items_[i];
        while (i > 0) {
            const std::uint32_t parent = (i - 1) / 4;
            if (!before(it, items_[parent])) break;
            put(i, items_[parent]);
            i = parent;
        }
        put(i, it);
    }
    void down(std::uint32_t i) {
        const Item it = items_[i];
        const std::size_t n = items_.size();
        for (;;) {
            const std::size_t first = 4 * static_cast<std::size_t>(i) + 1;
            if (first >= n) break;
            std::size_t best = first;
            for (std::size_t c = first + 1; c < std::min(first + 4, n); ++c)
                if (before(items_[c], items_[best])) best = c;
            if (!before(items_[best], it)) break;
            put(i, items_[best]);
            i = static_cast<std::uint32_t>(best);
        }
        put(i, it);
    }
    BigVector<Item> items_;
    BigVector<std::uint32_t> place_;
};

class Simplifier {
public:
    Simplifier(const float* positions, std::size_t vertex_count, const std::uint32_t* triangles,
               std::size_t triangle_count, const float* importance, const SimplifyOptions& options)
        : opt_(options),
          caller_tris_(triangles),
          mesh_(positions, vertex_count, triangles, triangle_count, options.weld_tolerance, /*connectivity=*/false),
          heap_(mesh_.node_count()) {
        build(positions, triangles, triangle_count, importance);
    }

    SimplifyResult run() {
        SimplifyResult out;
        out.input_triangles = live_triangles_;
        const double max_error = static_cast<double>(opt_.target_error);
        while (live_triangles_ > opt_.target_triangles && !heap_.empty()) {
            const std::uint32_t u = heap_.top();
            const std::uint32_t v = node_[u].target;
            // as when it was priced: u, v and their quadrics are unchanged
            const Quadric q = sum(node_[u].q, node_[v].q);
            const D3 p = survivor_at(q, u, v);
            const double error = q.w > 0 ? std::sqrt(q.eval(p) / q.w) : 0.0;
            if (error > max_error) break;
            if (!allowed(u, v, p)) {
                block(u, v);  // until u's neighbourhood changes
                evaluate(u);
                continue;
            }
            collapse(u, v, p);
            ++out.collapses;
            out.error = std::max(out.error, static_cast<float>(error));
        }
        if (!opt_.keep_positions && out.collapses > 0 && opt_.refit_iterations > 0) {
            prepare_fit();
            for (int round = 0; round < opt_.refit_iterations; ++round) refit();
        }
        if (!opt_.keep_positions) resample(out);
        const auto& node_of = mesh_.vertex_node();
        out.positions = mesh_.positions();  // removed vertices as given, survivors where they went
        const auto& first = mesh_.node_first_vertex();
        const auto& given = mesh_.positions();
        for (std::size_t i = 0; i < mesh_.vertex_count(); ++i) {
            const std::uint32_t n = node_of[i];
            if (!node_[n].alive) continue;
            // a node that did not move gives its position exactly as given (relative to the
            // centre and back, a coordinate of 1e-20 next to one of 1 would not survive)
            bool moved = false;
            for (int k = 0; k < 3; ++k)
                moved |= node_[n].pos[k] != static_cast<double>(given[3 * first[n] + k]) - centre_[k];
            for (int k = 0; k < 3; ++k)
                out.positions[3 * i + k] =
                    moved ? static_cast<float>(node_[n].pos[k] + centre_[k]) : given[3 * first[n] + k];
        }
        const std::size_t t_count = tri_.size() / 6;
        for (std::size_t t = 0; t < t_count; ++t)
            if (tri_alive_[t]) {
                for (int k = 0; k < 3; ++k) out.triangles.push_back(tri_[6 * t + 3 + k]);
                out.source.push_back(static_cast<std::uint32_t>(t));
            }
        return out;
    }

private:
    void build(const float* positions, const std::uint32_t* triangles, std::size_t t_count, const float* importance) {
        const auto& node_of = mesh_.vertex_node();
        const auto& first = mesh_.node_first_vertex();
        const std::size_t n = mesh_.node_count();
        node_.assign(n, Node{});
        // every position relative to the bounding box's centre: quadrics of a mesh far from the
        // origin would otherwise subtract squares of its distance (a sphere 1e6 units away lost
        // half its radius to the cancellation)
        D3 lo{HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
        for (std::size_t i = 0; i < n; ++i)
            for (int k = 0; k < 3; ++k) {
                lo[k] = std::min(lo[k], static_cast<double>(positions[3 * first[i] + k]));
                hi[k] = std::max(hi[k], static_cast<double>(positions[3 * first[i] + k]));
            }
        for (int k = 0; k < 3; ++k) centre_[k] = n ? (lo[k] + hi[k]) / 2 : 0.0;
        for (std::size_t i = 0; i < n; ++i)
            for (int k = 0; k < 3; ++k) node_[i].pos[k] = positions[3 * first[i] + k] - centre_[k];
        if (importance)
            for (std::size_t v = 0; v < mesh_.vertex_count(); ++v)
                node_[node_of[v]].weight = std::max(node_[node_of[v]].weight, importance[v]);

        tri_.resize(6 * t_count);
        for (std::size_t t = 0; t < t_count; ++t)
            for (int k = 0; k < 3; ++k) tri_[6 * t + 3 + k] = triangles[3 * t + k];
        tri_alive_.assign(t_count, 0);
        std::vector<std::uint32_t> degree(n, 0);
        for (std::size_t t = 0; t < t_count; ++t) {
            std::uint32_t a = node_of[triangles[3 * t]], b = node_of[triangles[3 * t + 1]],
                          c = node_of[triangles[3 * t + 2]];
            tri_[6 * t] = a, tri_[6 * t + 1] = b, tri_[6 * t + 2] = c;
            if (a == b || b == c || a == c) continue;  // degenerate on welded positions: dropped
            tri_alive_[t] = 1;
            ++live_triangles_;
            ++degree[a], ++degree[b], ++degree[c];
        }
        if (live_triangles_ == 0 && t_count > 0 && opt_.weld_tolerance > 0 && welds_all(positions, triangles, t_count))
            detail::fail("weld_tolerance ", opt_.weld_tolerance, " welds all ", t_count,
                         " triangles onto fewer than three positions each (nothing would be left); use a smaller one");
        if (!opt_.keep_positions) keep_input(degree, t_count);
        node_tris_.resize(n);
        for (std::size_t i = 0; i < n; ++i) node_tris_[i].reserve(degree[i]);
        for (std::size_t t = 0; t < t_count; ++t)
            if (tri_alive_[t])
                for (int k = 0; k < 3; ++k) node_tris_[tri_[6 * t + k]].push_back(static_cast<std::uint32_t>(t));

        for (std::size_t t = 0; t < t_count; ++t) {
            if (!tri_alive_[t]) continue;
            const D3 &p0 = node_[tri_[6 * t]].pos, &p1 = node_[tri_[6 * t + 1]].pos, &p2 = node_[tri_[6 * t + 2]].pos;
            D3 nrm = cross(sub(p1, p0), sub(p2, p0));
            const double len = std::sqrt(dot(nrm, nrm));
            if (len <= 0) continue;  // zero area: no plane, no weight
            for (auto& x : nrm) x /= len;
            const Quadric q = Quadric::plane(nrm, -dot(nrm, p0), 1.0);
            for (int k = 0; k < 3; ++k) node_[tri_[6 * t + k]].q += q;
        }

        // edge kinds, per node from its own triangles: an edge in one triangle is an open
        // border, in more than two non-manifold
        count_.assign(n, 0);
        for (std::uint32_t x = 0; x < n; ++x) {
            ++stamp_counter_;
            ring_.clear();
            for (std::uint32_t t : node_tris_[x])
                for (int k = 0; k < 3; ++k) {
                    const std::uint32_t y = tri_[6 * t + k];
                    if (y == x) continue;
                    if (node_[y].stamp != stamp_counter_) {
                        node_[y].stamp = stamp_counter_;
                        count_[y] = 0;
                        ring_.push_back(y);
                    }
                    ++count_[y];
                }
            int borders = 0;
            for (std::uint32_t y : ring_) {
                if (count_[y] > 2) node_[x].locked = 1;  // non-manifold edge: its vertices never move
                if (count_[y] != 1) continue;
                ++borders;
                if (x < y)
                    for (std::uint32_t t : node_tris_[x])
                        if (contains(t, y)) add_border_plane(t, x, y);
            }
            if (borders > 0) node_[x].border = 1;
            if (borders != 0 && borders != 2) node_[x].locked = 1;  // two borders meet here (a bow tie)
        }
        // free: off open borders and not locked, the vertices that may move off their place.
        // A seam vertex may: its wedges share the node's position, so the seam stays closed
        // wherever it goes (measured: holding seam vertices in place cost the victim 1.35x and
        // Sydney 1.24x Blender's body error at ratio 0.1, free 1.14x and 0.95x).
        for (std::uint32_t x = 0; x < n; ++x)
            if (node_[x].border || node_[x].locked) node_[x].free = 0;
        blocked_head_.assign(n, kNone);
        // every node's cheapest collapse, in parallel (nothing is blocked or dead yet: what
        // evaluate() finds, without its visit marks), then into the heap in node order
        place_target_.resize(n);
        place_cost_.resize(n);
        const auto ln = static_cast<std::int64_t>(n);
#pragma omp parallel
        {
            std::vector<std::uint32_t> seen;
#pragma omp for schedule(dynamic, 4096)
            for (std::int64_t i = 0; i < ln; ++i) {
                const auto u = static_cast<std::uint32_t>(i);
                place_target_[u] = u;
                if (node_[u].locked) continue;
                seen.clear();
                place_target_[u] = cheapest(u, node_tris_[u], place_cost_[u], [&](std::uint32_t y) {
                    if (y == u || std::find(seen.begin(), seen.end(), y) != seen.end()) return true;
                    seen.push_back(y);
                    return false;
                });
            }
        }
        for (std::uint32_t u = 0; u < n; ++u)
            if (place_target_[u] != u) {
                node_[u].target = place_target_[u];
                heap_.set(u, static_cast<float>(place_cost_[u]));
            }
        BigVector<std::uint32_t>().swap(place_target_);
        BigVector<double>().swap(place_cost_);
    }

    // The plane through border edge a-b, perpendicular to its triangle: holds the border.
    void add_border_plane(std::uint32_t tri, std::uint32_t a, std::uint32_t b) {
        const D3 &p0 = node_[tri_[6 * tri]].pos, &p1 = node_[tri_[6 * tri + 1]].pos, &p2 = node_[tri_[6 * tri + 2]].pos;
        const D3 normal = cross(sub(p1, p0), sub(p2, p0));
        const D3 edge = sub(node_[b].pos, node_[a].pos);
        D3 m = cross(edge, normal);
        const double len = std::sqrt(dot(m, m));
        if (len <= 0) return;
        for (auto& x : m) x /= len;
        const Quadric q = Quadric::plane(m, -dot(m, node_[a].pos), static_cast<double>(opt_.border_weight));
        node_[a].q += q;
        node_[b].q += q;
    }

    // Where the survivor of u -> v goes: where Q_u + Q_v is least when both are free (not on
    // an open border, not locked) and positions may move; else v stays (a half-edge collapse,
    // the only kind a border or locked vertex takes part in).
    D3 survivor_at(const Quadric& q, std::uint32_t u, std::uint32_t v) const {
        return opt_.keep_positions || !node_[u].free || !node_[v].free ? node_[v].pos : place(q, u, v);
    }

    // survivor_at() where both are free and positions may move
    D3 place(const Quadric& q, std::uint32_t u, std::uint32_t v) const {
        // solve A p = -b by Cramer's rule; a near-singular A (a flat or straight patch) has no
        // single best point: then the best of the ends and the midpoint
        const double a00 = q.a00, a01 = q.a01, a02 = q.a02, a11 = q.a11, a12 = q.a12, a22 = q.a22;
        const double c00 = a11 * a22 - a12 * a12, c01 = a02 * a12 - a01 * a22, c02 = a01 * a12 - a02 * a11;
        const double det = a00 * c00 + a01 * c01 + a02 * c02;
        const double scale = a00 + a11 + a22;
        if (std::fabs(det) > 1e-9 * scale * scale * scale) {
            const double c11 = a00 * a22 - a02 * a02, c12 = a01 * a02 - a00 * a12, c22 = a00 * a11 - a01 * a01;
            const double bx = -q.b0, by = -q.b1, bz = -q.b2;
            D3 p = {(c00 * bx + c01 * by + c02 * bz) / det, (c01 * bx + c11 * by + c12 * bz) / det,
                    (c02 * bx + c12 * by + c22 * bz) / det};
            // a solution far outside the edge's neighbourhood is a numerical accident
            const D3 mid = {(node_[u].pos[0] + node_[v].pos[0]) / 2, (node_[u].pos[1] + node_[v].pos[1]) / 2, (node_[u].pos[2] + node_[v].pos[2]) / 2};
            const D3 half = sub(node_[v].pos, mid);
            const D3 off = sub(p, mid);
            if (dot(off, off) <= 4.0 * dot(half, half)) return p;
        }
        const D3 mid = {(node_[u].pos[0] + node_[v].pos[0]) / 2, (node_[u].pos[1] + node_[v].pos[1]) / 2, (node_[u].pos[2] + node_[v].pos[2]) / 2};
        D3 best = node_[v].pos;
        double e = q.eval(best);
        for (const D3& c : {node_[u].pos, mid}) {
            const double ec = q.eval(c);
            if (ec < e) e = ec, best = c;
        }
        return best;
    }

    // The cost of u -> v (its quadric error times the importance's factor) and in p where the
    // survivor goes, from one sum of the two quadrics
    double priced(std::uint32_t u, std::uint32_t v, D3& p) const {
        const Quadric q = sum(node_[u].q, node_[v].q);
        p = survivor_at(q, u, v);
        return q.eval(p) * (1.0 + static_cast<double>(opt_.importance_factor) * std::max(node_[u].weight, node_[v].weight));
    }

    // The neighbour of u over `tris` that u collapses onto most cheaply (u itself if none) and
    // its cost in `best`; skip(y): y was seen already, or is blocked (the caller's marks)
    template <class Skip>
    std::uint32_t cheapest(std::uint32_t u, const std::vector<std::uint32_t>& tris, double& best, Skip&& skip) const {
        best = std::numeric_limits<double>::infinity();
        std::uint32_t best_v = u;
        // the neighbours' nodes (two cache lines each) asked for from memory all at once: the
        // loop below then waits about once instead of once per neighbour. The collapse loop is
        // bound by those waits (1M triangles -> 10 %, interleaved runs: 1.88-2.06 s -> 1.73-1.87 s;
        // the same prefetch in a member function of its own measured no gain); results unchanged
        for (std::uint32_t t : tris)
            for (int k = 0; k < 3; ++k) {
                const char* at = reinterpret_cast<const char*>(&node_[tri_[6 * t + k]]);
                __builtin_prefetch(at);
                __builtin_prefetch(at + 64);
            }
        for (std::uint32_t t : tris)
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t y = tri_[6 * t + k];
                if (skip(y)) continue;
                if (!node_[u].free && node_[y].free) continue;  // that collapse is y -> u, y's to offer
                D3 p;
                const double c = priced(u, y, p);
                if (c < best || (c == best && y < best_v)) best = c, best_v = y;
            }
        return best_v;
    }

    // u's cheapest collapse that is not blocked, into the heap (or u out of it)
    void evaluate(std::uint32_t u) {
        if (!node_[u].alive || node_[u].locked) {
            heap_.remove(u);
            return;
        }
        ++stamp_counter_;
        node_[u].stamp = stamp_counter_;
        for (std::uint32_t b = blocked_head_[u]; b != kNone; b = blocked_pool_[b].next)
            node_[blocked_pool_[b].target].stamp = stamp_counter_;
        double best;
        const std::uint32_t best_v = cheapest(u, live_tris(u), best, [&](std::uint32_t y) {
            if (node_[y].stamp == stamp_counter_) return true;
            node_[y].stamp = stamp_counter_;
            return false;
        });
        if (best_v == u) {
            heap_.remove(u);
            return;
        }
        node_[u].target = best_v;
        heap_.set(u, static_cast<float>(best));
    }

    // u's live triangles, dead ones dropped from its list
    std::vector<std::uint32_t>& live_tris(std::uint32_t u) {
        auto& list = node_tris_[u];
        list.erase(std::remove_if(list.begin(), list.end(), [&](std::uint32_t t) { return !tri_alive_[t]; }),
                   list.end());
        return list;
    }

    bool contains(std::uint32_t t, std::uint32_t node) const {
        return tri_[6 * t] == node || tri_[6 * t + 1] == node || tri_[6 * t + 2] == node;
    }

    int corner(std::uint32_t t, std::uint32_t node) const {
        for (int k = 0; k < 3; ++k)
            if (tri_[6 * t + k] == node) return k;
        return -1;
    }

    // Whether u -> v keeps the surface's kind: seams and borders, manifoldness, orientation.
    // Leaves the wedge map of the collapse in wedge_map_.
    bool allowed(std::uint32_t u, std::uint32_t v, const D3& p) {
        const auto& tris_u = live_tris(u);
        // the triangles on edge u-v disappear; the wedges of u they hold map onto v's
        wedge_map_.clear();
        std::size_t on_edge = 0;
        for (std::uint32_t t : tris_u) {
            if (!contains(t, v)) continue;
            ++on_edge;
            const std::uint32_t wu = tri_[6 * t + 3 + corner(t, u)], wv = tri_[6 * t + 3 + corner(t, v)];
            for (const auto& m : wedge_map_)
                if (m.first == wu && m.second != wv) return false;  // u's corner would need two targets
            wedge_map_.push_back({wu, wv});
        }
        if (on_edge == 0 || on_edge > 2) return false;
        if (node_[u].border ? on_edge != 1 : on_edge != 2) return false;  // a border vertex slides along its border only

        // link condition: the common neighbours of u and v are exactly the edge triangles' third corners
        ++stamp_counter_;
        const std::uint32_t in_ring_u = stamp_counter_;
        for (std::uint32_t t : tris_u)
            for (int k = 0; k < 3; ++k) node_[tri_[6 * t + k]].stamp = in_ring_u;
        ++stamp_counter_;  // count each common neighbour once
        std::size_t common = 0;
        for (std::uint32_t t : live_tris(v))
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t x = tri_[6 * t + k];
                if (x == u || x == v || node_[x].stamp != in_ring_u) continue;
                ++common;
                node_[x].stamp = stamp_counter_;
            }
        if (common != on_edge) return false;

        // every remaining corner of u has a target wedge
        for (std::uint32_t t : tris_u) {
            if (contains(t, v)) continue;
            const std::uint32_t wu = tri_[6 * t + 3 + corner(t, u)];
            bool mapped = false;
            for (const auto& m : wedge_map_) mapped = mapped || m.first == wu;
            if (!mapped) return false;
        }
        // no triangle that stays flips: u's moved to p, and v's when v moves too
        if (flips(u, v, p)) return false;
        if ((p[0] != node_[v].pos[0] || p[1] != node_[v].pos[1] || p[2] != node_[v].pos[2]) && flips(v, u, p)) return false;
        return true;
    }

    // whether a triangle of x that does not hold y turns over when x moves to p
    bool flips(std::uint32_t x, std::uint32_t y, const D3& p) {
        const D3& px = node_[x].pos;
        for (std::uint32_t t : live_tris(x)) {
            if (contains(t, y)) continue;
            const int k = corner(t, x);
            const D3& a = node_[tri_[6 * t + (k + 1) % 3]].pos;
            const D3& b = node_[tri_[6 * t + (k + 2) % 3]].pos;
            const D3 before = cross(sub(a, px), sub(b, px));
            if (dot(before, before) <= 0) continue;  // zero area before: no orientation to keep
            const D3 after = cross(sub(a, p), sub(b, p));
            // more than a right angle is a flip; the last 15 degrees before it are refused too,
            // so that collapse after collapse cannot turn a triangle over step by step
            const double d = dot(before, after);
            if (d <= 0 || d * d < kMinTurnCos2 * dot(before, before) * dot(after, after)) return true;
            // nor may it become a needle whose normal is noise (area below 1e-3 of its longest
            // edge squared, a 0.06 degree sliver)
            const D3 ab = sub(b, a), ap = sub(p, a), bp = sub(p, b);
            const double longest = std::max({dot(ab, ab), dot(ap, ap), dot(bp, bp)});
            if (dot(after, after) < kMinSliver2 * longest * longest) return true;
        }
        return false;
    }

    // u -> v with the survivor at p, after allowed(u, v, p)
    void collapse(std::uint32_t u, std::uint32_t v, const D3& p) {
        auto& tris_u = node_tris_[u];
        for (std::uint32_t t : tris_u) {
            if (contains(t, v)) {
                tri_alive_[t] = 0;
                --live_triangles_;
                continue;
            }
            const int k = corner(t, u);
            tri_[6 * t + k] = v;
            for (const auto& m : wedge_map_)
                if (m.first == tri_[6 * t + 3 + k]) {
                    tri_[6 * t + 3 + k] = m.second;
                    break;
                }
            node_tris_[v].push_back(t);
        }
        std::vector<std::uint32_t>().swap(tris_u);
        blocked_head_[u] = kNone;
        node_[v].q += node_[u].q;
        node_[v].pos = p;
        node_[u].alive = 0;
        if (!parent_.empty()) parent_[u] = v;
        heap_.remove(u);

        // the costs that changed: v's (its quadric grew) and its neighbours' collapses onto v;
        // their neighbourhoods changed, so what was blocked is tried again
        ring_.clear();
        ++stamp_counter_;
        node_[v].stamp = stamp_counter_;
        for (std::uint32_t t : live_tris(v))
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t x = tri_[6 * t + k];
                if (node_[x].stamp == stamp_counter_) continue;
                node_[x].stamp = stamp_counter_;
                ring_.push_back(x);
            }
        blocked_head_[v] = kNone;
        evaluate(v);
        for (std::uint32_t x : ring_) {
            if (!node_[x].alive || node_[x].locked) continue;
            if (node_[x].target == u || node_[x].target == v || !heap_.contains(x)) {
                // its best collapse went away or got dearer, or it had none: look again
                blocked_head_[x] = kNone;
                evaluate(x);
                continue;
            }
            // else only x -> v changed (x's other costs depend on quadrics and positions that did not)
            if (!node_[x].free && node_[v].free) continue;
            D3 at;
            const double c = priced(x, v, at);
            if (static_cast<float>(c) < heap_.key(x)) {
                node_[x].target = v;
                heap_.set(x, static_cast<float>(c));
            }
        }
    }


    // ---- the fit after the collapses ----

    // The input's surface as it was (what the fit measures against): node positions, the
    // triangles on nodes, per node the triangles that hold it; every node its own survivor.
    void keep_input(const std::vector<std::uint32_t>& degree, std::size_t t_count) {
        const std::size_t n = node_.size();
        input_pos_.resize(3 * n);
        for (std::size_t i = 0; i < n; ++i)
            for (int k = 0; k < 3; ++k) input_pos_[3 * i + k] = static_cast<float>(node_[i].pos[k]);
        input_first_.assign(n + 1, 0);
        for (std::size_t i = 0; i < n; ++i) input_first_[i + 1] = input_first_[i] + degree[i];
        input_tri_.resize(3 * t_count);
        input_list_.resize(input_first_[n]);
        std::vector<std::uint32_t> fill(input_first_.begin(), input_first_.end() - 1);
        for (std::size_t t = 0; t < t_count; ++t) {
            for (int k = 0; k < 3; ++k) input_tri_[3 * t + k] = tri_[6 * t + k];
            if (tri_alive_[t])
                for (int k = 0; k < 3; ++k) input_list_[fill[tri_[6 * t + k]]++] = static_cast<std::uint32_t>(t);
        }
        parent_.resize(n);
        for (std::size_t i = 0; i < n; ++i) parent_[i] = static_cast<std::uint32_t>(i);
    }

    std::uint32_t survivor(std::uint32_t x) {
        std::uint32_t r = x;
        while (!node_[r].alive) r = parent_[r];
        while (x != r) {  // full path compression: later look-ups are O(1)
            const std::uint32_t next = parent_[x];
            parent_[x] = r;
            x = next;
        }
        return r;
    }

    D3 input_at(std::uint32_t node) const {
        return {input_pos_[3 * node], input_pos_[3 * node + 1], input_pos_[3 * node + 2]};
    }

    // The two surfaces a nearest-point walk runs on: the LOD (its own compact copy, made for
    // the fit: vertices numbered 0.. in node order, triangles by their index among the live
    // ones, each vertex's fan; a tenth of the input's size, so the walks stay in cache) and
    // the input (as it was before the collapses).
    struct LodSurface {
        const Simplifier& s;
        std::uint32_t node(std::uint32_t t, int k) const { return s.fit_lod_tri_[3 * t + k]; }
        D3 at(std::uint32_t x) const { return s.fit_lod_pos_[x]; }
        template <class F>
        void around(std::uint32_t x, F&& f) const {
            for (std::uint32_t i = s.fit_fan_first_[x]; i < s.fit_fan_first_[x + 1]; ++i) f(s.fit_fan_[i]);
        }
    };
    struct InputSurface {
        const Simplifier& s;
        std::uint32_t node(std::uint32_t t, int k) const { return s.input_tri_[3 * t + k]; }
        D3 at(std::uint32_t x) const { return s.input_at(x); }
        template <class F>
        void around(std::uint32_t x, F&& f) const {
            for (std::uint32_t i = s.input_first_[x]; i < s.input_first_[x + 1]; ++i) f(s.input_list_[i]);
        }
    };

    // The triangle of `surface` nearest p (kNone if the seeds gave none) and the barycentric
    // weights w of the point on it: the triangles `seed` offers (seed(consider, expand):
    // consider one triangle, or expand a node, all its triangles), then those around the best
    // one's corners while that brings it nearer (a walk over the surface, `steps` at most). A
    // node is expanded once: the best triangle's new corners are mostly one or two.
    template <class Surface, class Seed>
    static std::uint32_t nearest(const Surface& surface, const D3& p, int steps, Seed&& seed, double w[3]) {
        double best = std::numeric_limits<double>::infinity();
        std::uint32_t best_t = kNone;
        auto consider = [&](std::uint32_t t) {
            double b[3];
            const double d = closest_on_triangle(p, surface.at(surface.node(t, 0)), surface.at(surface.node(t, 1)),
                                                 surface.at(surface.node(t, 2)), b);
            if (d < best) best = d, best_t = t, w[0] = b[0], w[1] = b[1], w[2] = b[2];
        };
        std::array<std::uint32_t, 3 * (2 * kWalk + 2)> done;
        std::size_t n_done = 0;
        auto expand = [&](std::uint32_t x) {
            for (std::size_t i = 0; i < n_done; ++i)
                if (done[i] == x) return;
            if (n_done < done.size()) done[n_done++] = x;
            surface.around(x, consider);
        };
        seed(consider, expand);
        for (int step = 0; step < steps && best_t != kNone; ++step) {
            const std::uint32_t was = best_t;
            for (int k = 0; k < 3; ++k) expand(surface.node(was, k));
            if (best_t == was) break;
        }
        return best_t;
    }

    // The point of the input's surface nearest p, walking from the input triangles of the
    // given nodes (kNone: none).
    D3 nearest_on_input(const D3& p, std::uint32_t a, std::uint32_t b = kNone, std::uint32_t c = kNone) const {
        const InputSurface in{*this};
        double w[3];
        const std::uint32_t t = nearest(in, p, 2 * kWalk, [&](auto&&, auto&& expand) {
            for (std::uint32_t x : {a, b, c})
                if (x != kNone) expand(x);
        }, w);
        if (t == kNone) return p;
        D3 q{};
        for (int k = 0; k < 3; ++k) {
            const D3 corner = in.at(in.node(t, k));
            for (int j = 0; j < 3; ++j) q[j] += w[k] * corner[j];
        }
        return q;
    }

    // SimplifyResult::resample_triangle/_weights for every vertex whose node moved: the
    // nearest input triangle walking from the node (the fit's walk), or, when that one is of
    // another chart (across a seam), the nearest of the node's own input triangles in the
    // vertex's chart.
    void resample(SimplifyResult& out) {
        const std::size_t v_count = mesh_.vertex_count(), n = node_.size(), t_count = tri_alive_.size();
        out.resample_triangle.assign(v_count, kNone);
        out.resample_weights.assign(3 * v_count, 0.0f);
        const auto& node_of = mesh_.vertex_node();
        // charts: the caller's vertices joined by its triangles (union-find with path halving)
        std::vector<std::uint32_t> chart(v_count);
        for (std::size_t i = 0; i < v_count; ++i) chart[i] = static_cast<std::uint32_t>(i);
        auto root = [&](std::uint32_t x) {
            while (chart[x] != x) x = chart[x] = chart[chart[x]];
            return x;
        };
        for (std::size_t t = 0; t < t_count; ++t) {
            if (!input_alive(t)) continue;
            const std::uint32_t a = root(caller_tris_[3 * t]);
            for (int k = 1; k < 3; ++k) {
                const std::uint32_t b = root(caller_tris_[3 * t + k]);
                if (a != b) chart[b] = a;
            }
        }
        for (std::size_t i = 0; i < v_count; ++i) chart[i] = root(static_cast<std::uint32_t>(i));
        // per moved node: its nearest input triangle
        std::vector<std::uint32_t> near(n, kNone);
        std::vector<std::array<float, 3>> weight(n);
        const InputSurface in{*this};
        const auto ln = static_cast<std::int64_t>(n);
#pragma omp parallel for schedule(dynamic, 4096)
        for (std::int64_t i = 0; i < ln; ++i) {
            const auto x = static_cast<std::uint32_t>(i);
            // moved as the caller sees it: in float (a move below float's precision is none)
            const std::array<float, 3> p = to_float(node_[x].pos);
            if (!node_[x].alive || (p[0] == input_pos_[3 * x] && p[1] == input_pos_[3 * x + 1] &&
                                    p[2] == input_pos_[3 * x + 2]))
                continue;
            double w[3];
            near[x] = nearest(in, node_[x].pos, 2 * kWalk, [&](auto&&, auto&& expand) { expand(x); }, w);
            weight[x] = {float(w[0]), float(w[1]), float(w[2])};
        }
        for (std::size_t i = 0; i < v_count; ++i) {
            const std::uint32_t x = node_of[i];
            std::uint32_t t = near[x];
            if (t == kNone) continue;
            std::array<float, 3> w = weight[x];
            if (chart[caller_tris_[3 * t]] != chart[i]) {  // across a seam: the node's own triangles of i's chart
                double b[3];
                t = nearest(in, node_[x].pos, 0, [&](auto&& consider, auto&&) {
                    in.around(x, [&](std::uint32_t c) {
                        if (chart[caller_tris_[3 * c]] == chart[i]) consider(c);
                    });
                }, b);
                if (t == kNone) continue;
                w = {float(b[0]), float(b[1]), float(b[2])};
            }
            out.resample_triangle[i] = t;
            for (int k = 0; k < 3; ++k) out.resample_weights[3 * i + k] = w[k];
        }
    }
    bool input_alive(std::size_t t) const {
        const std::uint32_t* c = &input_tri_[3 * t];
        return c[0] != c[1] && c[1] != c[2] && c[0] != c[2];
    }

    // What stays the same from round to round (the fit moves vertices, never triangles): the
    // live triangles, each node's list of them, every input node's survivor, and the unknowns
    // (the free survivors that are in a triangle) with their index per triangle corner.
    void prepare_fit() {
        const std::size_t n = node_.size(), t_count = tri_alive_.size();
        auto& live = fit_live_;
        live.clear();
        for (std::size_t t = 0; t < t_count; ++t)
            if (tri_alive_[t]) live.push_back(static_cast<std::uint32_t>(t));
        fit_lod_nodes_.clear();
        fit_lod_index_.assign(n, kNone);
        fit_unknown_.assign(n, kNone);
        fit_nodes_.clear();
        for (std::uint32_t x = 0; x < n; ++x) {
            if (!node_[x].alive || live_tris(x).empty()) continue;
            fit_lod_index_[x] = static_cast<std::uint32_t>(fit_lod_nodes_.size());
            fit_lod_nodes_.push_back(x);
            if (!node_[x].free) continue;
            fit_unknown_[x] = static_cast<std::uint32_t>(fit_nodes_.size());
            fit_nodes_.push_back(x);
        }
        const std::size_t lod_n = fit_lod_nodes_.size();
        fit_corner_.resize(3 * live.size());
        fit_lod_tri_.resize(3 * live.size());
        fit_fan_first_.assign(lod_n + 1, 0);
        for (std::size_t i = 0; i < live.size(); ++i)
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t x = tri_[6 * live[i] + k];
                fit_corner_[3 * i + k] = fit_unknown_[x];
                fit_lod_tri_[3 * i + k] = fit_lod_index_[x];
                ++fit_fan_first_[fit_lod_index_[x] + 1];
            }
        for (std::size_t v = 0; v < lod_n; ++v) fit_fan_first_[v + 1] += fit_fan_first_[v];
        fit_fan_.resize(3 * live.size());
        fit_fill_.assign(fit_fan_first_.begin(), fit_fan_first_.end() - 1);
        for (std::size_t i = 0; i < live.size(); ++i)
            for (int k = 0; k < 3; ++k) fit_fan_[fit_fill_[fit_lod_tri_[3 * i + k]]++] = static_cast<std::uint32_t>(i);
        fit_lod_pos_.resize(lod_n);
        fit_start_.resize(n);
        for (std::uint32_t x = 0; x < n; ++x)  // in no input triangle, or its survivor in no LOD triangle: none
            fit_start_[x] = input_first_[x] == input_first_[x + 1] ? kNone : fit_lod_index_[survivor(x)];
        last_tri_.assign(n, kNone);
    }

    // One round: nearest points both ways, then the free survivors' moves by least squares
    //   sum_s w_s |sum_k b_sk x_k - target_s|^2 + mu sum_v m_v |x_v - x0_v|^2
    // (m_v the fit weight on v) by conjugate gradients, then any move that turns a triangle
    // over (or nearly: the collapses' own test) undone. The samples' terms are summed per LOD
    // triangle first (a 3x3 block each), so the solver's iterations run over the LOD's
    // triangles and unknowns, not over the samples and the input's nodes.
    void refit() {
        const std::size_t n = node_.size();
        const auto& live = fit_live_;
        const std::size_t m = fit_nodes_.size();
        if (live.empty() || m == 0) return;
        // slots: the input's nodes onto the LOD, then the LOD's vertices and triangle centres
        // onto the input (a slot without a point keeps tri = kNone)
        const std::size_t lod_n = fit_lod_nodes_.size();
        const std::size_t slots = n + lod_n + live.size();
        auto& samples = fit_samples_;
        samples.resize(slots);
        for (std::size_t v = 0; v < lod_n; ++v) fit_lod_pos_[v] = node_[fit_lod_nodes_[v]].pos;
        const LodSurface lod{*this};
        const auto ln = static_cast<std::int64_t>(n), lv = static_cast<std::int64_t>(lod_n),
                   lt = static_cast<std::int64_t>(live.size());
#pragma omp parallel for schedule(dynamic, 4096)
        for (std::int64_t i = 0; i < ln; ++i) {
            const auto x = static_cast<std::uint32_t>(i);
            Sample& smp = samples[x];
            smp.tri = kNone;
            const std::uint32_t s = fit_start_[x];
            if (s == kNone) continue;
            double w[3];
            const D3 p = input_at(x);
            // from the last round's triangle (the surface moved little), else from the survivor
            const std::uint32_t hint = last_tri_[x];
            const std::uint32_t t = nearest(lod, p, kWalk, [&](auto&& consider, auto&& expand) {
                if (hint != kNone) consider(hint);
                else expand(s);
            }, w);
            if (t == kNone) continue;
            last_tri_[x] = t;
            smp = {t, {float(w[0]), float(w[1]), float(w[2])}, to_float(p)};
        }
#pragma omp parallel for schedule(dynamic, 4096)
        for (std::int64_t i = 0; i < lv; ++i) {
            const auto v = static_cast<std::uint32_t>(i);
            const std::uint32_t t = fit_fan_[fit_fan_first_[v]];
            Sample& smp = samples[n + static_cast<std::size_t>(i)];
            smp = {t, {0, 0, 0}, to_float(nearest_on_input(fit_lod_pos_[v], fit_lod_nodes_[v]))};
            for (int k = 0; k < 3; ++k)
                if (fit_lod_tri_[3 * t + k] == v) smp.b[k] = 1.0f;
        }
#pragma omp parallel for schedule(dynamic, 4096)
        for (std::int64_t i = 0; i < lt; ++i) {
            const std::uint32_t t = live[static_cast<std::size_t>(i)];
            D3 c{};
            for (int k = 0; k < 3; ++k)
                for (int j = 0; j < 3; ++j) c[j] += fit_lod_pos_[fit_lod_tri_[3 * i + k]][j] / 3.0;
            samples[n + lod_n + static_cast<std::size_t>(i)] = {
                static_cast<std::uint32_t>(i), {1 / 3.0f, 1 / 3.0f, 1 / 3.0f},
                to_float(nearest_on_input(c, tri_[6 * t], tri_[6 * t + 1], tri_[6 * t + 2]))};
        }
        std::size_t forward = 0, reverse = 0;
        for (std::size_t i = 0; i < slots; ++i)
            if (samples[i].tri != kNone) ++(i < n ? forward : reverse);
        if (forward == 0) return;
        const double w_reverse =
            reverse ? static_cast<double>(opt_.refit_reverse_weight) * static_cast<double>(forward) / static_cast<double>(reverse) : 0.0;

        // the normal equations: per live triangle the samples' sum of w b b^T (symmetric, six
        // numbers), per unknown the right-hand side sum of w b_k (target - point) and its fit
        // weight sum of w b_k
        auto& block = fit_block_;
        block.assign(6 * live.size(), 0.0);
        auto& mass = fit_mass_;
        mass.assign(m, 0.0);
        auto &r = fit_r_, &d = fit_d_, &p = fit_p_, &ap = fit_ap_;
        r.assign(3 * m, 0.0), d.assign(3 * m, 0.0), ap.resize(3 * m);
        for (std::size_t i = 0; i < slots; ++i) {
            const Sample& s = samples[i];
            if (s.tri == kNone) continue;
            const double w = i < n ? 1.0 : w_reverse;
            const std::uint32_t* u = &fit_corner_[3 * s.tri];
            if (u[0] == kNone && u[1] == kNone && u[2] == kNone) continue;
            const std::uint32_t* c = &fit_lod_tri_[3 * s.tri];
            const double b[3] = {s.b[0], s.b[1], s.b[2]};
            double* q = &block[6 * s.tri];
            q[0] += w * b[0] * b[0], q[1] += w * b[0] * b[1], q[2] += w * b[0] * b[2];
            q[3] += w * b[1] * b[1], q[4] += w * b[1] * b[2], q[5] += w * b[2] * b[2];
            D3 e = {s.target[0], s.target[1], s.target[2]};
            for (int k = 0; k < 3; ++k)
                for (int j = 0; j < 3; ++j) e[j] -= b[k] * fit_lod_pos_[c[k]][j];
            for (int k = 0; k < 3; ++k) {
                if (u[k] == kNone) continue;
                mass[u[k]] += w * b[k];
                for (int j = 0; j < 3; ++j) r[3 * u[k] + j] += w * b[k] * e[j];
            }
        }
        auto& moves = fit_moves_;
        moves.resize(m);
        for (std::size_t i = 0; i < m; ++i) {
            moves[i] = mass[i] > 0;
            if (!moves[i]) r[3 * i] = r[3 * i + 1] = r[3 * i + 2] = 0.0;
        }
        const double mu = static_cast<double>(opt_.refit_regularization);
        // A d for all three coordinates at once (they share A); an unknown that does not move
        // has d = 0 throughout (its residual starts at 0 and its row is zeroed)
        auto apply = [&](const BigVector<double>& x, BigVector<double>& out) {
            std::fill(out.begin(), out.end(), 0.0);
            for (std::size_t t = 0; t < live.size(); ++t) {
                const std::uint32_t* u = &fit_corner_[3 * t];
                if (u[0] == kNone && u[1] == kNone && u[2] == kNone) continue;
                const double* q = &block[6 * t];
                const double a[3][3] = {{q[0], q[1], q[2]}, {q[1], q[3], q[4]}, {q[2], q[4], q[5]}};
                D3 xs[3];
                for (int k = 0; k < 3; ++k)
                    for (int j = 0; j < 3; ++j) xs[k][j] = u[k] == kNone ? 0.0 : x[3 * u[k] + j];
                for (int k = 0; k < 3; ++k) {
                    if (u[k] == kNone) continue;
                    for (int j = 0; j < 3; ++j)
                        out[3 * u[k] + j] += a[k][0] * xs[0][j] + a[k][1] * xs[1][j] + a[k][2] * xs[2][j];
                }
            }
            for (std::size_t i = 0; i < m; ++i)
                for (int j = 0; j < 3; ++j) out[3 * i + j] = moves[i] ? out[3 * i + j] + mu * mass[i] * x[3 * i + j] : 0.0;
        };
        p = r;
        D3 rs{};
        for (std::size_t i = 0; i < m; ++i)
            for (int j = 0; j < 3; ++j) rs[j] += r[3 * i + j] * r[3 * i + j];
        const double rs0 = rs[0] + rs[1] + rs[2];
        for (int it = 0; it < kConjugateGradients; ++it) {
            apply(p, ap);
            D3 pap{}, alpha{}, rn{};
            for (std::size_t i = 0; i < m; ++i)
                for (int j = 0; j < 3; ++j) pap[j] += p[3 * i + j] * ap[3 * i + j];
            for (int j = 0; j < 3; ++j) alpha[j] = pap[j] > 0 ? rs[j] / pap[j] : 0.0;
            for (std::size_t i = 0; i < m; ++i)
                for (int j = 0; j < 3; ++j) {
                    d[3 * i + j] += alpha[j] * p[3 * i + j];
                    r[3 * i + j] -= alpha[j] * ap[3 * i + j];
                    rn[j] += r[3 * i + j] * r[3 * i + j];
                }
            if (rn[0] + rn[1] + rn[2] <= kResidual * rs0) break;
            for (std::size_t i = 0; i < m; ++i)
                for (int j = 0; j < 3; ++j) p[3 * i + j] = r[3 * i + j] + (rs[j] > 0 ? rn[j] / rs[j] : 0.0) * p[3 * i + j];
            rs = rn;
        }

        // move, then undo the moves around any triangle that turned (or nearly) over or became a needle
        auto& normal = fit_normal_;
        normal.resize(live.size());
        for (std::size_t i = 0; i < live.size(); ++i) normal[i] = tri_normal(live[i]);
        for (std::size_t i = 0; i < m; ++i)
            if (moves[i])
                for (int j = 0; j < 3; ++j) node_[fit_nodes_[i]].pos[j] += d[3 * i + j];
        for (bool changed = true; changed;) {
            changed = false;
            for (std::size_t i = 0; i < live.size(); ++i) {
                const std::uint32_t* u = &fit_corner_[3 * i];
                auto moved = [&](int k) { return u[k] != kNone && moves[u[k]]; };
                if (!(moved(0) || moved(1) || moved(2)) || !turned(normal[i], live[i])) continue;
                for (int k = 0; k < 3; ++k)
                    if (moved(k)) {
                        for (int j = 0; j < 3; ++j) node_[fit_nodes_[u[k]]].pos[j] -= d[3 * u[k] + j];
                        moves[u[k]] = 0, changed = true;
                    }
            }
        }
    }

    D3 tri_normal(std::uint32_t t) const {
        const D3 &a = node_[tri_[6 * t]].pos, &b = node_[tri_[6 * t + 1]].pos, &c = node_[tri_[6 * t + 2]].pos;
        return cross(sub(b, a), sub(c, a));
    }

    // whether triangle t (normal `before` when the fit began) turned by 75 degrees or more, or
    // became a needle (the collapses' tests in flips())
    bool turned(const D3& before, std::uint32_t t) const {
        if (dot(before, before) <= 0) return false;
        const D3 after = tri_normal(t);
        const double d = dot(before, after);
        if (d <= 0 || d * d < kMinTurnCos2 * dot(before, before) * dot(after, after)) return true;
        const D3 &a = node_[tri_[6 * t]].pos, &b = node_[tri_[6 * t + 1]].pos, &c = node_[tri_[6 * t + 2]].pos;
        const D3 ab = sub(b, a), ac = sub(c, a), bc = sub(c, b);
        const double longest = std::max({dot(ab, ab), dot(ac, ac), dot(bc, bc)});
        return dot(after, after) < kMinSliver2 * longest * longest;
    }

    static constexpr int kWalk = 4;                  // steps of a nearest-point walk (input: twice)
    static constexpr int kConjugateGradients = 10;  // iterations per fit round, at most
    // ... or until the squared residual fell by this much (measured on MakeHuman and the victim:
    // 1e-2..1e-6 gave the same errors to 0.3 %; 3-5 iterations)
    static constexpr double kResidual = 1e-3;
    std::vector<float> input_pos_;
    std::vector<std::uint32_t> input_first_, input_list_, input_tri_;
    BigVector<std::uint32_t> parent_;    // the node each removed one collapsed onto
    BigVector<std::uint32_t> last_tri_;  // the LOD triangle nearest each input node, last round
    struct Sample {
        std::uint32_t tri;             // the LOD triangle (its index among the live ones)
        std::array<float, 3> b;        // barycentric weights of the point on it
        std::array<float, 3> target;   // where that point should be
    };
    static std::array<float, 3> to_float(const D3& p) {
        return {static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2])};
    }
    // the fit's buffers, kept from round to round (fresh pages are zeroed by the kernel: a
    // second allocation per round cost ~0.1 s at 1M triangles)
    BigVector<Sample> fit_samples_;
    BigVector<std::uint32_t> fit_live_, fit_start_, fit_lod_nodes_, fit_nodes_, fit_unknown_, fit_corner_;
    BigVector<std::uint32_t> fit_lod_index_, fit_lod_tri_, fit_fan_first_, fit_fan_, fit_fill_;
    BigVector<D3> fit_lod_pos_;
    BigVector<double> fit_block_, fit_mass_, fit_r_, fit_d_, fit_p_, fit_ap_;
    BigVector<std::uint8_t> fit_moves_;
    BigVector<D3> fit_normal_;

    SimplifyOptions opt_;
    const std::uint32_t* caller_tris_;  // the caller's triangles (its vertex indices), as given
    Mesh mesh_;
    NodeHeap heap_;
    // what a collapse reads and writes of a node, in one place (a collapse lands in a cold part
    // of the mesh: one cache miss per node instead of one per array)
    struct Node {
        Quadric q;
        D3 pos{};
        float weight = 0.0f;            // importance
        std::uint32_t target = 0;       // where the collapse in the heap goes
        std::uint32_t stamp = 0;        // visit marks
        std::uint8_t alive = 1, locked = 0, border = 0, free = 1;
    };
    BigVector<Node> node_;
    BigVector<std::uint32_t> tri_;  // per triangle: 3 nodes, then its 3 corners' input vertices
    BigVector<std::uint8_t> tri_alive_;
    std::vector<std::vector<std::uint32_t>> node_tris_;
    // collapses found not allowed, per node, until its neighbourhood changes: a linked list in
    // one pool (blocks are rare; a vector per node cost 24 bytes and a page fault per 170 nodes)
    struct Blocked {
        std::uint32_t target, next;
    };
    BigVector<std::uint32_t> blocked_head_;
    std::vector<Blocked> blocked_pool_;
    void block(std::uint32_t u, std::uint32_t v) {
        blocked_pool_.push_back({v, blocked_head_[u]});
        blocked_head_[u] = static_cast<std::uint32_t>(blocked_pool_.size() - 1);
    }
    BigVector<std::uint32_t> place_target_;
    BigVector<double> place_cost_;
    std::vector<std::uint32_t> count_, ring_;
    std::uint32_t stamp_counter_ = 0;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> wedge_map_;
    std::size_t live_triangles_ = 0;
    D3 centre_{0.0, 0.0, 0.0};  // node positions are relative to it

    // Whether the triangles had three distinct corners before the weld (so the tolerance, not
    // the input, left none)
    static bool welds_all(const float* positions, const std::uint32_t* triangles, std::size_t t_count) {
        auto same = [&](std::uint32_t a, std::uint32_t b) {
            return positions[3 * a] == positions[3 * b] && positions[3 * a + 1] == positions[3 * b + 1] &&
                   positions[3 * a + 2] == positions[3 * b + 2];
        };
        for (std::size_t t = 0; t < t_count; ++t) {
            const std::uint32_t a = triangles[3 * t], b = triangles[3 * t + 1], c = triangles[3 * t + 2];
            if (!same(a, b) && !same(b, c) && !same(a, c)) return true;
        }
        return false;
    }
};

}  // namespace

SimplifyResult simplify(const float* positions, std::size_t vertex_count, const std::uint32_t* triangles,
                        std::size_t triangle_count, const float* importance, const SimplifyOptions& options) {
    using detail::fail;
    if (vertex_count == 0) fail("positions is empty: a mesh needs at least one vertex");
    detail::require_triangles(triangles, triangle_count, vertex_count);
    if (importance) {
        detail::require_finite("importance", importance, vertex_count, 1);
        for (std::size_t i = 0; i < vertex_count; ++i)
            if (importance[i] < 0.0f || importance[i] > 1.0f)
                fail("importance[", i, "] = ", importance[i], " is outside 0..1");
    }
    if (!(options.importance_factor >= 0.0f) || !std::isfinite(options.importance_factor) ||
        options.importance_factor > 1e6f)
        fail("importance_factor must be in 0..1e6, got ", options.importance_factor);
    if (!(options.target_error >= 0.0f)) fail("target_error must be >= 0, got ", options.target_error);
    if (!(options.border_weight >= 0.0f) || !std::isfinite(options.border_weight) || options.border_weight > 1e6f)
        fail("border_weight must be in 0..1e6, got ", options.border_weight);
    if (!(options.weld_tolerance >= 0.0f) || !(options.weld_tolerance < 1.0f))
        fail("weld_tolerance must be in [0, 1) (a share of the bounding box's diagonal), got ", options.weld_tolerance);
    if (options.refit_iterations < 0 || options.refit_iterations > 100)
        fail("refit_iterations must be in 0..100, got ", options.refit_iterations);
    if (!(options.refit_reverse_weight >= 0.0f) || !std::isfinite(options.refit_reverse_weight) ||
        options.refit_reverse_weight > 1e6f)
        fail("refit_reverse_weight must be in 0..1e6, got ", options.refit_reverse_weight);
    if (!(options.refit_regularization > 0.0f) || !std::isfinite(options.refit_regularization) ||
        options.refit_regularization > 1e6f)
        fail("refit_regularization must be in (0, 1e6], got ", options.refit_regularization);
    Simplifier s(positions, vertex_count, triangles, triangle_count, importance, options);
    return s.run();
}

}  // namespace facekeep
