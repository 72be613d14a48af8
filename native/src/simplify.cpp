// Half-edge collapse simplification with quadric error and multiplicative importance.
//
// Based on: Garland & Heckbert 1997 (plane quadrics, optimal placement, cheapest collapse
// first), Hoppe 1999 / meshoptimizer's meshopt_simplify (collapses onto an existing vertex's
// attributes, vertex kinds for seams and borders, a flip check per changed triangle, the
// collapses in sorted passes), the link condition of Dey et al. 1999 against non-manifold
// results.
// Planes have weight 1 each, not their area (as Blender's Decimate): area weights doubled a
// face's error against Decimate's (docs/measurements.md, "The simplifier").
// Data flow (build): weld (Mesh) -> place_nodes -> triangles_on_nodes (and the input kept for
// the fit) -> face_quadrics -> classify (open borders, their planes, locked and free nodes) ->
// price_all (every node's cheapest collapse). Then run, in passes (collapse_passes): sort the
// collapses, make them cheapest first while their nodes are untouched in this pass and they
// are allowed (else block that target and rank the node again), then rank again the nodes
// around what changed; then the fit and the resampling (refit.cpp) -> the live triangles,
// over the caller's vertices.
// Shared with the fit: simplify_parts.h.
#include "facekeep/simplify.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <queue>

#include "check.h"
#include "facekeep/mesh.h"
#include "refit.h"
#include "simplify_parts.h"

namespace facekeep {
namespace {

using namespace simplify_detail;

double since(std::chrono::steady_clock::time_point& t) {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - t).count();
    t = now;
    return s;
}

// The live triangles of a node's list (the dead ones skipped).
class LiveTris {
public:
    class It {
    public:
        It(const std::uint32_t* p, const std::uint32_t* end, const std::uint8_t* alive) : p_(p), end_(end), alive_(alive) {
            skip();
        }
        std::uint32_t operator*() const { return *p_; }
        It& operator++() {
            ++p_;
            skip();
            return *this;
        }
        bool operator!=(const It& o) const { return p_ != o.p_; }

    private:
        void skip() {
            while (p_ != end_ && !alive_[*p_]) ++p_;
        }
        const std::uint32_t *p_, *end_;
        const std::uint8_t* alive_;
    };
    LiveTris(const std::uint32_t* b, const std::uint32_t* e, const std::uint8_t* alive) : b_(b), e_(e), alive_(alive) {}
    It begin() const { return {b_, e_, alive_}; }
    It end() const { return {e_, e_, alive_}; }

private:
    const std::uint32_t *b_, *e_;
    const std::uint8_t* alive_;
};
class Simplifier {
public:
    Simplifier(const float* positions, std::size_t vertex_count, const std::uint32_t* triangles,
               std::size_t triangle_count, const float* importance, const SimplifyOptions& options)
        : opt_(options),
          caller_tris_(triangles),
          mesh_(positions, vertex_count, triangles, triangle_count, options.weld_tolerance, /*connectivity=*/false) {
        phases_.weld = since(clock_);
        build(positions, triangles, triangle_count, importance);
        phases_.build = since(clock_);
    }

    SimplifyResult run() {
        SimplifyResult out;
        out.phases = phases_;
        out.input_triangles = live_triangles_;
        collapse_passes(out);
        release_collapse_state();  // the fit's arrays come next: the peak is lower without these
        out.phases.collapse = since(clock_);
        if (!opt_.keep_positions && out.collapses > 0 && opt_.refit_iterations > 0) {
            fit_.prepare(lod());
            for (int round = 0; round < opt_.refit_iterations; ++round)
                fit_.round(lod(), static_cast<double>(opt_.refit_reverse_weight),
                           static_cast<double>(opt_.refit_regularization));
        }
        out.phases.refit = since(clock_);
        if (!opt_.keep_positions) fit_.resample(lod(), mesh_, caller_tris_, out);
        out.phases.resample = since(clock_);
        if (opt_.measure_distances) fit_.measure(lod(), mesh_, out);
        out.phases.measure = since(clock_);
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
        out.phases.output = since(clock_);
        return out;
    }

private:
    LodView lod() { return {node_, tri_, tri_alive_}; }

    // The build, after the weld (mesh_): nodes, triangles on them, the quadrics, the vertex
    // kinds, every node's cheapest collapse.
    void build(const float* positions, const std::uint32_t* triangles, std::size_t t_count, const float* importance) {
        place_nodes(positions, importance);
        const std::vector<std::uint32_t> degree = triangles_on_nodes(positions, triangles, t_count);
        if (!opt_.keep_positions || opt_.measure_distances) fit_.keep_input(lod(), degree, t_count);
        adjacency();
        face_quadrics();
        classify();
        price_all();
    }

    // Every node's position and importance (the most important of its vertices).
    void place_nodes(const float* positions, const float* importance) {
        const auto& node_of = mesh_.vertex_node();
        const auto& first = mesh_.node_first_vertex();
        const std::size_t n = mesh_.node_count();
        node_.assign(n, Node{});
        // every position relative to the bounding box's centre: quadrics of a mesh far from the
        // origin would otherwise subtract squares of its distance (a sphere 1e6 units away lost
        // half its radius to the cancellation)
        D3 lo(HUGE_VAL), hi(-HUGE_VAL);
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
    }

    // The triangles on nodes (tri_: nodes, then the caller's vertices), those degenerate on
    // welded positions dropped; returns the live triangles per node.
    std::vector<std::uint32_t> triangles_on_nodes(const float* positions, const std::uint32_t* triangles,
                                                  std::size_t t_count) {
        const auto& node_of = mesh_.vertex_node();
        const std::size_t n = node_.size();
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
        return degree;
    }

    // Every live triangle's plane, weight 1, into its corners' quadrics.
    void face_quadrics() {
        const std::size_t t_count = tri_alive_.size();
        for (std::size_t t = 0; t < t_count; ++t) {
            if (!tri_alive_[t]) continue;
            const D3 &p0 = node_[tri_[6 * t]].pos, &p1 = node_[tri_[6 * t + 1]].pos, &p2 = node_[tri_[6 * t + 2]].pos;
            D3 nrm = glm::cross(p1 - p0, p2 - p0);
            const double len = std::sqrt(glm::dot(nrm, nrm));
            if (len <= 0) continue;  // zero area: no plane, no weight
            nrm /= len;
            const Quadric q = Quadric::plane(nrm, -glm::dot(nrm, p0), 1.0);
            for (int k = 0; k < 3; ++k) node_[tri_[6 * t + k]].q += q;
        }
    }

    // The vertex kinds, per node from its own triangles' edges: an edge in one triangle is an
    // open border (its plane added), in more than two non-manifold (the node locked).
    void classify() {
        const std::size_t n = node_.size();
        count_.assign(n, 0);
        for (std::uint32_t x = 0; x < n; ++x) {
            ++stamp_counter_;
            ring_.clear();
            for (std::uint32_t t : live_tris(x))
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
                    for (std::uint32_t t : live_tris(x))
                        if (contains(t, y)) add_border_plane(t, x, y);
            }
            if (borders > 0) node_[x].border = 1;
            if (borders != 0 && borders != 2) node_[x].locked = 1;  // two borders meet here (a bow tie)
        }
        // free: off open borders and not locked, the vertices that may move off their place.
        // A seam vertex may: its wedges share the node's position, so the seam stays closed
        // wherever it goes (holding seam vertices in place cost body error: docs/measurements.md).
        for (std::uint32_t x = 0; x < n; ++x)
            if (node_[x].border || node_[x].locked) node_[x].free = 0;
    }

    // Every node's cheapest collapse (nothing is blocked yet).
    void price_all() {
        const std::size_t n = node_.size();
        cost_.assign(n, kNoCost);
        target_.resize(n);
        is_dirty_.assign(n, 0);
        rank(n, [](std::size_t i) { return static_cast<std::uint32_t>(i); });
    }

    // The cheapest collapse that is not blocked of nodes node_at(0 .. count - 1), into their
    // target and cost_ (none: target itself, cost kNoCost), in parallel: ranking a node reads
    // the mesh and writes only the node's own entries (and drops dead triangles from its own
    // list), so the result does not depend on the threads.
    template <class At>
    void rank(std::size_t count, At&& node_at) {
        const auto ln = static_cast<std::int64_t>(count);
#pragma omp parallel if (ln > 2048)
        {
            std::vector<std::uint32_t> seen;
#pragma omp for schedule(dynamic, 1024)
            for (std::int64_t i = 0; i < ln; ++i) rank_one(node_at(static_cast<std::size_t>(i)), seen);
        }
    }

    void rank_one(std::uint32_t u, std::vector<std::uint32_t>& seen) {
        target_[u] = u;
        cost_[u] = kNoCost;
        if (!node_[u].alive || node_[u].locked) return;
        seen.clear();
        for (std::uint32_t b = node_[u].blocked; b != kNone; b = blocked_pool_[b].next)
            seen.push_back(blocked_pool_[b].target);
        double best;
        const std::uint32_t v = cheapest(u, live_tris(u), best, [&](std::uint32_t y) {
            if (y == u || std::find(seen.begin(), seen.end(), y) != seen.end()) return true;
            seen.push_back(y);
            return false;
        });
        if (v == u) return;
        target_[u] = v;
        cost_[u] = static_cast<float>(std::min(best, static_cast<double>(std::numeric_limits<float>::max())));
    }

    // The collapses in passes, as meshoptimizer's simplifier makes them: rank every node's
    // cheapest collapse, sort them, make them cheapest first, each node in at most one
    // collapse per pass (a collapse's cost depends only on its two nodes, so the costs ranked
    // at the pass's start hold for every collapse it makes; whether a collapse is allowed is
    // checked on the mesh as it is then), and rank again only the nodes around what changed.
    // A pass ends at meshoptimizer's limit: past 1.5 times the cost of the collapse the pass
    // would need if every second one were made (the rest are locked or refused). Instead of
    // a heap update per collapse: a sort per pass, the ranking on both cores.
    void collapse_passes(SimplifyResult& out) {
        const double max_error = static_cast<double>(opt_.target_error);
        std::vector<std::uint8_t> lock(node_.size());
        std::vector<Candidate> order;
        double dearest = 0;
        while (live_triangles_ > opt_.target_triangles) {
            sort_candidates(order);
            if (order.empty()) return;
            const std::size_t edge_goal = (live_triangles_ - opt_.target_triangles) / 2;
            const double pass_limit =
                edge_goal < order.size() ? 1.5 * order[edge_goal].cost : std::numeric_limits<double>::infinity();
            std::size_t made = 0, refused = 0;
            std::fill(lock.begin(), lock.end(), std::uint8_t{0});
            // a node whose collapse was refused is ranked again at once and waits here, in
            // cost order with the sorted ones (its next collapse may be as cheap)
            std::priority_queue<Candidate, std::vector<Candidate>, std::greater<Candidate>> late;
            // the next unlocked candidates in order, their data asked for from memory as
            // they come in (a collapse lands anywhere in the mesh: the loop waits for memory)
            Window window(order, lock);
            while (live_triangles_ > opt_.target_triangles) {
                window.fill(*this);
                Candidate k;
                if (!late.empty() && (window.empty() || late.top() < window.front())) {
                    k = late.top();
                    late.pop();
                } else if (!window.empty()) {
                    k = window.pop();
                } else {
                    break;
                }
                const std::uint32_t u = k.u, v = k.v;
                if (lock[u] || lock[v]) continue;
                const double c = k.cost;
                if (c > pass_limit && c > dearest && made + refused > 0) break;
                // as when it was ranked: u, v and their quadrics are unchanged
                const Quadric q = sum(node_[u].q, node_[v].q);
                const D3 p = survivor_at(q, u, v);
                const double error = q.w > 0 ? std::sqrt(q.eval(p) / q.w) : 0.0;
                if (error > max_error) return;
                if (!allowed(u, v, p)) {
                    block(u, v);  // until u's neighbourhood changes
                    ++refused;
                    rank_one(u, seen_);
                    if (target_[u] != u) late.push({cost_[u], u, target_[u]});
                    continue;
                }
                collapse(u, v, p);
                lock[u] = lock[v] = 1;
                ++made;
                ++out.collapses;
                out.error = std::max(out.error, static_cast<float>(error));
                dearest = std::max(dearest, c);
            }
            if (made == 0 && refused == 0) return;
            adjacency();
            // in node order (neighbours in the mesh are mostly near in memory)
            std::sort(dirty_.begin(), dirty_.end());
            rank(dirty_.size(), [&](std::size_t i) { return dirty_[i]; });
            for (std::uint32_t x : dirty_) is_dirty_[x] = 0;
            dirty_.clear();
        }
    }

    // A node's collapse as ranked: cheapest first, equal costs in node order.
    struct Candidate {
        float cost;
        std::uint32_t u, v;
        bool operator<(const Candidate& o) const { return cost < o.cost || (cost == o.cost && u < o.u); }
        bool operator>(const Candidate& o) const { return o < *this; }
    };

    // The next unlocked candidates in order, at most kSize, each one's data asked for from
    // memory in stages as it moves up (its nodes and lists, then its triangles, then its
    // neighbours' nodes), so that it is in cache when its turn comes.
    class Window {
    public:
        Window(const std::vector<Candidate>& order, const std::vector<std::uint8_t>& lock) : order_(order), lock_(lock) {}
        bool empty() const { return head_ == tail_; }
        const Candidate& front() const { return ring_[head_ % kSize]; }
        Candidate pop() { return ring_[head_++ % kSize]; }
        void fill(const Simplifier& s) {
            while (tail_ - head_ < kSize && next_ < order_.size()) {
                if (next_ + 32 < order_.size()) {
                    __builtin_prefetch(&lock_[order_[next_ + 32].u]);
                    __builtin_prefetch(&lock_[order_[next_ + 32].v]);
                }
                const Candidate& k = order_[next_++];
                if (lock_[k.u] || lock_[k.v]) continue;
                ring_[tail_ % kSize] = k;
                ++tail_;
                s.prefetch_nodes(k);
                if (tail_ - head_ > 4) s.prefetch_lists(ring_[(tail_ - 5) % kSize]);
                if (tail_ - head_ > 8) s.prefetch_triangles(ring_[(tail_ - 9) % kSize]);
                if (tail_ - head_ > 12) s.prefetch_rings(ring_[(tail_ - 13) % kSize]);
            }
        }

    private:
        static constexpr std::size_t kSize = 16;
        const std::vector<Candidate>& order_;
        const std::vector<std::uint8_t>& lock_;
        std::array<Candidate, kSize> ring_{};
        std::size_t head_ = 0, tail_ = 0, next_ = 0;
    };
    void prefetch_nodes(const Candidate& k) const {
        for (std::uint32_t x : {k.u, k.v}) {
            __builtin_prefetch(&node_[x]);
            __builtin_prefetch(reinterpret_cast<const char*>(&node_[x]) + 64);
            __builtin_prefetch(&adj_first_[x]);
        }
    }
    void prefetch_lists(const Candidate& k) const {
        for (std::uint32_t x : {k.u, k.v}) {
            for (std::uint32_t i = adj_first_[x]; i < adj_first_[x + 1]; i += 16) __builtin_prefetch(&adj_[i]);
        }
    }
    void prefetch_triangles(const Candidate& k) const {
        for (std::uint32_t x : {k.u, k.v})
            for (std::uint32_t i = adj_first_[x]; i < adj_first_[x + 1]; ++i)
                __builtin_prefetch(&tri_[6 * adj_[i]]), __builtin_prefetch(&tri_alive_[adj_[i]]);
    }
    void prefetch_rings(const Candidate& k) const {
        for (std::uint32_t x : {k.u, k.v})
            for (std::uint32_t t : live_tris(x))
                for (int c = 0; c < 3; ++c) __builtin_prefetch(&node_[tri_[6 * t + c]]);
    }

    // The nodes' collapses, cheapest first: a counting sort on the top 16 bits of the costs
    // (8 of exponent, 8 of mantissa: costs within 0.4 % may swap), equal keys in node order.
    void sort_candidates(std::vector<Candidate>& order) {
        std::vector<std::uint32_t> start(kSortBins + 1, 0);
        const std::size_t n = node_.size();
        std::size_t count = 0;
        for (std::size_t u = 0; u < n; ++u)
            if (target_[u] != u) ++start[sort_key(cost_[u]) + 1], ++count;
        for (std::size_t k = 0; k < kSortBins; ++k) start[k + 1] += start[k];
        order.resize(count);
        for (std::size_t u = 0; u < n; ++u)
            if (target_[u] != u) order[start[sort_key(cost_[u])]++] = {cost_[u], static_cast<std::uint32_t>(u), target_[u]};
    }
    static constexpr std::size_t kSortBins = std::size_t{1} << 16;
    static std::uint32_t sort_key(float cost) {
        std::uint32_t bits;
        std::memcpy(&bits, &cost, sizeof bits);
        return bits >> 15;  // cost >= 0: the sign bit is 0
    }

    // What only the collapses use, given back.
    void release_collapse_state() {
        BigVector<std::uint32_t>().swap(adj_first_);
        BigVector<std::uint32_t>().swap(adj_);
        BigVector<std::uint32_t>().swap(fill_);
        BigVector<float>().swap(cost_);
        BigVector<std::uint32_t>().swap(target_);
        BigVector<std::uint8_t>().swap(is_dirty_);
        std::vector<std::uint32_t>().swap(dirty_);
        std::vector<Blocked>().swap(blocked_pool_);
    }

    // x is ranked again after this pass
    void mark(std::uint32_t x) {
        if (is_dirty_[x]) return;
        is_dirty_[x] = 1;
        dirty_.push_back(x);
    }

    // The plane through border edge a-b, perpendicular to its triangle: holds the border.
    void add_border_plane(std::uint32_t tri, std::uint32_t a, std::uint32_t b) {
        const D3 &p0 = node_[tri_[6 * tri]].pos, &p1 = node_[tri_[6 * tri + 1]].pos, &p2 = node_[tri_[6 * tri + 2]].pos;
        const D3 normal = glm::cross(p1 - p0, p2 - p0);
        const D3 edge = node_[b].pos - node_[a].pos;
        D3 m = glm::cross(edge, normal);
        const double len = std::sqrt(glm::dot(m, m));
        if (len <= 0) return;
        m /= len;
        const Quadric q = Quadric::plane(m, -glm::dot(m, node_[a].pos), static_cast<double>(opt_.border_weight));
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
            const D3 p((c00 * bx + c01 * by + c02 * bz) / det, (c01 * bx + c11 * by + c12 * bz) / det,
                       (c02 * bx + c12 * by + c22 * bz) / det);
            // a solution far outside the edge's neighbourhood is a numerical accident
            const D3 mid = (node_[u].pos + node_[v].pos) / 2.0;
            const D3 half = node_[v].pos - mid;
            const D3 off = p - mid;
            if (glm::dot(off, off) <= 4.0 * glm::dot(half, half)) return p;
        }
        const D3 mid = (node_[u].pos + node_[v].pos) / 2.0;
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
    std::uint32_t cheapest(std::uint32_t u, const LiveTris& tris, double& best, Skip&& skip) const {
        best = std::numeric_limits<double>::infinity();
        std::uint32_t best_v = u;
        // the neighbours' nodes (two cache lines each) asked for from memory all at once: the
        // loop below then waits about once instead of once per neighbour (the collapse loop is
        // bound by those waits: docs/measurements.md); results unchanged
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

    // Each node's triangles, in one array (adj_, from adj_first_[x] on), made from the live
    // triangles at the build and after every pass. During a pass a collapse u -> v does not
    // add u's triangles to v's list: v is locked for the rest of the pass, and the lists the
    // pass still reads (of nodes in no collapse yet) hold all their live triangles (a
    // triangle changes its corners, never its nodes' lists, unless it dies).
    void adjacency() {
        const std::size_t n = node_.size(), t_count = tri_alive_.size();
        adj_first_.assign(n + 1, 0);
        for (std::size_t t = 0; t < t_count; ++t)
            if (tri_alive_[t])
                for (int k = 0; k < 3; ++k) ++adj_first_[tri_[6 * t + k] + 1];
        for (std::size_t x = 0; x < n; ++x) adj_first_[x + 1] += adj_first_[x];
        adj_.resize(adj_first_[n]);
        fill_.assign(adj_first_.begin(), adj_first_.end() - 1);
        for (std::size_t t = 0; t < t_count; ++t)
            if (tri_alive_[t])
                for (int k = 0; k < 3; ++k) adj_[fill_[tri_[6 * t + k]]++] = static_cast<std::uint32_t>(t);
    }

    LiveTris live_tris(std::uint32_t x) const {
        return {adj_.data() + adj_first_[x], adj_.data() + adj_first_[x + 1], tri_alive_.data()};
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
        if (p != node_[v].pos && flips(v, u, p)) return false;
        return true;
    }

    // whether a triangle of x that does not hold y is spoiled (simplify_parts.h) when x moves to p
    bool flips(std::uint32_t x, std::uint32_t y, const D3& p) {
        const D3& px = node_[x].pos;
        for (std::uint32_t t : live_tris(x)) {
            if (contains(t, y)) continue;
            const int k = corner(t, x);
            const D3& a = node_[tri_[6 * t + (k + 1) % 3]].pos;
            const D3& b = node_[tri_[6 * t + (k + 2) % 3]].pos;
            if (spoiled(glm::cross(a - px, b - px), glm::cross(a - p, b - p), a, b, p)) return true;
        }
        return false;
    }

    // u -> v with the survivor at p, after allowed(u, v, p)
    void collapse(std::uint32_t u, std::uint32_t v, const D3& p) {
        for (std::uint32_t t : live_tris(u)) {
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
        }
        node_[u].blocked = kNone;
        node_[v].q += node_[u].q;
        node_[v].pos = p;
        node_[u].alive = 0;
        target_[u] = u;  // no collapse
        fit_.collapsed(u, v);

        // what changed: v's quadric and position, and the neighbourhoods of v and its ring, so
        // their collapses are ranked again and what was blocked there is tried again
        mark(v);
        node_[v].blocked = kNone;
        for (std::uint32_t w : {u, v})  // v's triangles: its own and u's that live on
            for (std::uint32_t t : live_tris(w))
                for (int k = 0; k < 3; ++k) {
                    const std::uint32_t x = tri_[6 * t + k];
                    mark(x);
                    node_[x].blocked = kNone;
                }
    }

    // (first: the clock starts before the weld, the first thing the constructor does)
    std::chrono::steady_clock::time_point clock_ = std::chrono::steady_clock::now();
    SimplifyResult::Phases phases_;
    SimplifyOptions opt_;
    const std::uint32_t* caller_tris_;  // the caller's triangles (its vertex indices), as given
    Mesh mesh_;
    Fit fit_;  // the input as it was, and the fit after the collapses (refit.cpp)
    BigVector<Node> node_;
    BigVector<std::uint32_t> tri_;  // per triangle: 3 nodes, then its 3 corners' input vertices
    BigVector<std::uint8_t> tri_alive_;
    BigVector<std::uint32_t> adj_first_, adj_, fill_;  // adjacency()
    // collapses found not allowed, per node, until its neighbourhood changes: a linked list in
    // one pool (blocks are rare; a vector per node cost 24 bytes and a page fault per 170 nodes)
    struct Blocked {
        std::uint32_t target, next;
    };
    std::vector<Blocked> blocked_pool_;
    void block(std::uint32_t u, std::uint32_t v) {
        blocked_pool_.push_back({v, node_[u].blocked});
        node_[u].blocked = static_cast<std::uint32_t>(blocked_pool_.size() - 1);
    }
    static constexpr float kNoCost = std::numeric_limits<float>::infinity();
    BigVector<float> cost_;  // each node's cheapest collapse's cost, as ranked
    BigVector<std::uint32_t> target_;  // and where it goes (the node itself: none)
    BigVector<std::uint8_t> is_dirty_;
    std::vector<std::uint32_t> dirty_;  // the nodes to rank again after this pass
    std::vector<std::uint32_t> seen_;
    std::vector<std::uint32_t> count_, ring_;
    std::uint32_t stamp_counter_ = 0;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> wedge_map_;
    std::size_t live_triangles_ = 0;
    D3 centre_{0.0};  // node positions are relative to it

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
    using detail::require_in;
    require_in("importance_factor", options.importance_factor, 0.0f, 1e6f, "0..1e6");
    if (!(options.target_error >= 0.0f)) fail("target_error must be >= 0, got ", options.target_error);
    require_in("border_weight", options.border_weight, 0.0f, 1e6f, "0..1e6");
    require_in("weld_tolerance", options.weld_tolerance, 0.0f, 1.0f,
               "[0, 1) (a share of the bounding box's diagonal)", false, true);
    require_in("refit_iterations", options.refit_iterations, 0, 100, "0..100");
    require_in("refit_reverse_weight", options.refit_reverse_weight, 0.0f, 1e6f, "0..1e6");
    require_in("refit_regularization", options.refit_regularization, 0.0f, 1e6f, "(0, 1e6]", true);
    Simplifier s(positions, vertex_count, triangles, triangle_count, importance, options);
    return s.run();
}

}  // namespace facekeep
