// The fit after the collapses: nearest points both ways between the LOD and the input, then
// the free survivors' moves by least squares (Hoppe et al. 1993's fit step), and the
// resampling of moved vertices' corner data (UVs) from the input triangle they lie on now.
#include "refit.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace facekeep::simplify_detail {
namespace {

constexpr int kWalk = 4;                  // steps of a nearest-point walk (input: twice)
constexpr int kConjugateGradients = 10;  // iterations per fit round, at most
// ... or until the squared residual fell by this much (1e-2..1e-6 gave the same errors to
// 0.3 % on the samples, in 3-5 iterations: docs/measurements.md)
constexpr double kResidual = 1e-3;

std::array<float, 3> to_float(const D3& p) {
    return {static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2])};
}

D3 tri_normal(const LodView& lod, std::uint32_t t) {
    const D3 &a = lod.node[lod.tri[6 * t]].pos, &b = lod.node[lod.tri[6 * t + 1]].pos,
             &c = lod.node[lod.tri[6 * t + 2]].pos;
    return glm::cross(b - a, c - a);
}

// whether triangle t (normal `before` when the fit began) is spoiled now (the collapses' test)
bool turned(const LodView& lod, const D3& before, std::uint32_t t) {
    const D3 &a = lod.node[lod.tri[6 * t]].pos, &b = lod.node[lod.tri[6 * t + 1]].pos,
             &c = lod.node[lod.tri[6 * t + 2]].pos;
    return spoiled(before, tri_normal(lod, t), a, b, c);
}

}  // namespace

// The two surfaces a nearest-point walk runs on: the LOD (its own compact copy, made for the
// fit: vertices numbered 0.. in node order, triangles by their index among the live ones,
// each vertex's fan; a tenth of the input's size, so the walks stay in cache) and the input
// (as it was before the collapses).
struct Fit::LodSurface {
    const Fit& s;
    std::uint32_t node(std::uint32_t t, int k) const { return s.lod_tri_[3 * t + k]; }
    D3 at(std::uint32_t x) const { return s.lod_pos_[x]; }
    template <class F>
    void around(std::uint32_t x, F&& f) const {
        for (std::uint32_t i = s.fan_first_[x]; i < s.fan_first_[x + 1]; ++i) f(s.fan_[i]);
    }
};
struct Fit::InputSurface {
    const Fit& s;
    std::uint32_t node(std::uint32_t t, int k) const { return s.input_tri_[3 * t + k]; }
    D3 at(std::uint32_t x) const { return s.input_at(x); }
    template <class F>
    void around(std::uint32_t x, F&& f) const {
        for (std::uint32_t i = s.input_first_[x]; i < s.input_first_[x + 1]; ++i) f(s.input_list_[i]);
    }
};

void Fit::keep_input(const LodView& lod, const std::vector<std::uint32_t>& degree, std::size_t t_count) {
    const std::size_t n = lod.node.size();
    input_pos_.resize(3 * n);
    for (std::size_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) input_pos_[3 * i + k] = static_cast<float>(lod.node[i].pos[k]);
    input_first_.assign(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i) input_first_[i + 1] = input_first_[i] + degree[i];
    input_tri_.resize(3 * t_count);
    input_list_.resize(input_first_[n]);
    std::vector<std::uint32_t> fill(input_first_.begin(), input_first_.end() - 1);
    for (std::size_t t = 0; t < t_count; ++t) {
        for (int k = 0; k < 3; ++k) input_tri_[3 * t + k] = lod.tri[6 * t + k];
        if (lod.tri_alive[t])
            for (int k = 0; k < 3; ++k) input_list_[fill[lod.tri[6 * t + k]]++] = static_cast<std::uint32_t>(t);
    }
    parent_.resize(n);
    for (std::size_t i = 0; i < n; ++i) parent_[i] = static_cast<std::uint32_t>(i);
}

std::uint32_t Fit::survivor(const LodView& lod, std::uint32_t x) {
    std::uint32_t r = x;
    while (!lod.node[r].alive) r = parent_[r];
    while (x != r) {  // full path compression: later look-ups are O(1)
        const std::uint32_t next = parent_[x];
        parent_[x] = r;
        x = next;
    }
    return r;
}

// The triangle of `surface` nearest p (kNone if the seeds gave none) and the barycentric
// weights w of the point on it: the triangles `seed` offers (seed(consider, expand): consider
// one triangle, or expand a node, all its triangles), then, while the point is on the best
// one's border and that brings it nearer, those around the nodes of that edge or corner (a
// walk over the surface, `steps` at most). A node is expanded once.
template <class Surface, class Seed>
std::uint32_t Fit::nearest(const Surface& surface, const D3& p, int steps, Seed&& seed, double w[3]) {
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
        // the nearest point inside the best triangle: p is over it, the walk ends; on an
        // edge or a corner: on across it, from that edge's or corner's nodes only
        if (w[0] > 0 && w[1] > 0 && w[2] > 0) break;
        const std::uint32_t was = best_t;
        const bool on[3] = {w[0] > 0, w[1] > 0, w[2] > 0};
        for (int k = 0; k < 3; ++k)
            if (on[k]) expand(surface.node(was, k));
        if (best_t == was) break;
    }
    return best_t;
}

// The point of the input's surface nearest p, walking from the input triangles of the given
// nodes (kNone: none).
D3 Fit::nearest_on_input(const D3& p, std::uint32_t a, std::uint32_t b, std::uint32_t c) const {
    const InputSurface in{*this};
    double w[3];
    const std::uint32_t t = nearest(in, p, 2 * kWalk, [&](auto&&, auto&& expand) {
        for (std::uint32_t x : {a, b, c})
            if (x != kNone) expand(x);
    }, w);
    if (t == kNone) return p;
    D3 q(0.0);
    for (int k = 0; k < 3; ++k) {
        const D3 corner = in.at(in.node(t, k));
        for (int j = 0; j < 3; ++j) q[j] += w[k] * corner[j];
    }
    return q;
}

// The live triangles, each node's list of them, every input node's survivor, and the unknowns
// (the free survivors that are in a triangle) with their index per triangle corner.
void Fit::prepare(const LodView& lod) {
    const std::size_t n = lod.node.size(), t_count = lod.tri_alive.size();
    live_.clear();
    for (std::size_t t = 0; t < t_count; ++t)
        if (lod.tri_alive[t]) live_.push_back(static_cast<std::uint32_t>(t));
    std::vector<std::uint8_t> in_lod(n, 0);  // in a live triangle
    for (std::uint32_t t : live_)
        for (int k = 0; k < 3; ++k) in_lod[lod.tri[6 * t + k]] = 1;
    lod_nodes_.clear();
    lod_index_.assign(n, kNone);
    unknown_.assign(n, kNone);
    nodes_.clear();
    for (std::uint32_t x = 0; x < n; ++x) {
        if (!lod.node[x].alive || !in_lod[x]) continue;
        lod_index_[x] = static_cast<std::uint32_t>(lod_nodes_.size());
        lod_nodes_.push_back(x);
        if (!lod.node[x].free) continue;
        unknown_[x] = static_cast<std::uint32_t>(nodes_.size());
        nodes_.push_back(x);
    }
    const std::size_t lod_n = lod_nodes_.size();
    corner_.resize(3 * live_.size());
    lod_tri_.resize(3 * live_.size());
    fan_first_.assign(lod_n + 1, 0);
    for (std::size_t i = 0; i < live_.size(); ++i)
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t x = lod.tri[6 * live_[i] + k];
            corner_[3 * i + k] = unknown_[x];
            lod_tri_[3 * i + k] = lod_index_[x];
            ++fan_first_[lod_index_[x] + 1];
        }
    for (std::size_t v = 0; v < lod_n; ++v) fan_first_[v + 1] += fan_first_[v];
    fan_.resize(3 * live_.size());
    fill_.assign(fan_first_.begin(), fan_first_.end() - 1);
    for (std::size_t i = 0; i < live_.size(); ++i)
        for (int k = 0; k < 3; ++k) fan_[fill_[lod_tri_[3 * i + k]]++] = static_cast<std::uint32_t>(i);
    lod_pos_.resize(lod_n);
    start_.resize(n);
    for (std::uint32_t x = 0; x < n; ++x)  // in no input triangle, or its survivor in no LOD triangle: none
        start_[x] = input_first_[x] == input_first_[x + 1] ? kNone : lod_index_[survivor(lod, x)];
    last_tri_.assign(n, kNone);
    prepared_ = true;
}

// From the last round's triangle (the surface moved little), else from the survivor's.
std::uint32_t Fit::nearest_on_lod(std::uint32_t x, double w[3]) const {
    const std::uint32_t s = start_[x];
    if (s == kNone) return kNone;
    const LodSurface surface{*this};
    const std::uint32_t hint = last_tri_[x];
    return nearest(surface, input_at(x), kWalk, [&](auto&& consider, auto&& expand) {
        if (hint != kNone) consider(hint);
        else expand(s);
    }, w);
}

void Fit::measure(const LodView& lod, const Mesh& mesh, SimplifyResult& out) {
    if (!prepared_) prepare(lod);
    const std::size_t n = lod.node.size();
    for (std::size_t v = 0; v < lod_nodes_.size(); ++v) lod_pos_[v] = lod.node[lod_nodes_[v]].pos;
    std::vector<float> node_distance(n, std::numeric_limits<float>::quiet_NaN());
    const LodSurface surface{*this};
    const auto ln = static_cast<std::int64_t>(n);
#pragma omp parallel for schedule(dynamic, 4096)
    for (std::int64_t i = 0; i < ln; ++i) {
        const auto x = static_cast<std::uint32_t>(i);
        double w[3];
        const std::uint32_t t = nearest_on_lod(x, w);
        if (t == kNone) continue;
        D3 q(0.0);
        for (int k = 0; k < 3; ++k) q += w[k] * surface.at(surface.node(t, k));
        node_distance[x] = static_cast<float>(glm::length(input_at(x) - q));
    }
    const auto& node_of = mesh.vertex_node();
    out.distances.resize(mesh.vertex_count());
    for (std::size_t i = 0; i < mesh.vertex_count(); ++i) out.distances[i] = node_distance[node_of[i]];
}

// One round: nearest points both ways, then the free survivors' moves by least squares
//   sum_s w_s |sum_k b_sk x_k - target_s|^2 + mu sum_v m_v |x_v - x0_v|^2
// (m_v the fit weight on v) by conjugate gradients, then any move that turns a triangle over
// (or nearly: the collapses' own test) undone. The samples' terms are summed per LOD triangle
// first (a 3x3 block each), so the solver's iterations run over the LOD's triangles and
// unknowns, not over the samples and the input's nodes.
void Fit::round(const LodView& lod, double reverse_weight, double regularization) {
    if (live_.empty() || nodes_.empty()) return;
    if (!sample_both_ways(lod, reverse_weight)) return;
    normal_equations();
    solve(regularization);
    move_and_undo(lod);
}

// The samples: the input's nodes onto the LOD, then the LOD's vertices and triangle centres
// onto the input (a slot without a point keeps tri = kNone). False without a sample of the
// input (nothing to fit).
bool Fit::sample_both_ways(const LodView& lod, double reverse_weight) {
    const std::size_t n = lod.node.size();
    const std::size_t lod_n = lod_nodes_.size();
    const std::size_t slots = n + lod_n + live_.size();
    samples_.resize(slots);
    input_samples_ = n;
    for (std::size_t v = 0; v < lod_n; ++v) lod_pos_[v] = lod.node[lod_nodes_[v]].pos;
    const auto ln = static_cast<std::int64_t>(n), lv = static_cast<std::int64_t>(lod_n),
               lt = static_cast<std::int64_t>(live_.size());
#pragma omp parallel for schedule(dynamic, 4096)
    for (std::int64_t i = 0; i < ln; ++i) {
        const auto x = static_cast<std::uint32_t>(i);
        Sample& smp = samples_[x];
        smp.tri = kNone;
        double w[3];
        const std::uint32_t t = nearest_on_lod(x, w);
        if (t == kNone) continue;
        last_tri_[x] = t;
        smp = {t, {float(w[0]), float(w[1]), float(w[2])}, to_float(input_at(x))};
    }
#pragma omp parallel for schedule(dynamic, 4096)
    for (std::int64_t i = 0; i < lv; ++i) {
        const auto v = static_cast<std::uint32_t>(i);
        const std::uint32_t t = fan_[fan_first_[v]];
        Sample& smp = samples_[n + static_cast<std::size_t>(i)];
        smp = {t, {0, 0, 0}, to_float(nearest_on_input(lod_pos_[v], lod_nodes_[v]))};
        for (int k = 0; k < 3; ++k)
            if (lod_tri_[3 * t + k] == v) smp.b[k] = 1.0f;
    }
#pragma omp parallel for schedule(dynamic, 4096)
    for (std::int64_t i = 0; i < lt; ++i) {
        const std::uint32_t t = live_[static_cast<std::size_t>(i)];
        D3 c(0.0);
        for (int k = 0; k < 3; ++k)
            for (int j = 0; j < 3; ++j) c[j] += lod_pos_[lod_tri_[3 * i + k]][j] / 3.0;
        samples_[n + lod_n + static_cast<std::size_t>(i)] = {
            static_cast<std::uint32_t>(i), {1 / 3.0f, 1 / 3.0f, 1 / 3.0f},
            to_float(nearest_on_input(c, lod.tri[6 * t], lod.tri[6 * t + 1], lod.tri[6 * t + 2]))};
    }
    std::size_t forward = 0, reverse = 0;
    for (std::size_t i = 0; i < slots; ++i)
        if (samples_[i].tri != kNone) ++(i < n ? forward : reverse);
    if (forward == 0) return false;
    reverse_weight_ =
        reverse ? reverse_weight * static_cast<double>(forward) / static_cast<double>(reverse) : 0.0;
    return true;
}

// The normal equations: per live triangle the samples' sum of w b b^T (symmetric, six
// numbers), per unknown the right-hand side sum of w b_k (target - point) and its fit weight
// sum of w b_k; an unknown without weight does not move.
void Fit::normal_equations() {
    const std::size_t m = nodes_.size();
    block_.assign(6 * live_.size(), 0.0);
    mass_.assign(m, 0.0);
    r_.assign(3 * m, 0.0), d_.assign(3 * m, 0.0), ap_.resize(3 * m);
    for (std::size_t i = 0; i < samples_.size(); ++i) {
        const Sample& s = samples_[i];
        if (s.tri == kNone) continue;
        const double w = i < input_samples_ ? 1.0 : reverse_weight_;
        const std::uint32_t* u = &corner_[3 * s.tri];
        if (u[0] == kNone && u[1] == kNone && u[2] == kNone) continue;
        const std::uint32_t* c = &lod_tri_[3 * s.tri];
        const double b[3] = {s.b[0], s.b[1], s.b[2]};
        double* q = &block_[6 * s.tri];
        q[0] += w * b[0] * b[0], q[1] += w * b[0] * b[1], q[2] += w * b[0] * b[2];
        q[3] += w * b[1] * b[1], q[4] += w * b[1] * b[2], q[5] += w * b[2] * b[2];
        D3 e(s.target[0], s.target[1], s.target[2]);
        for (int k = 0; k < 3; ++k)
            for (int j = 0; j < 3; ++j) e[j] -= b[k] * lod_pos_[c[k]][j];
        for (int k = 0; k < 3; ++k) {
            if (u[k] == kNone) continue;
            mass_[u[k]] += w * b[k];
            for (int j = 0; j < 3; ++j) r_[3 * u[k] + j] += w * b[k] * e[j];
        }
    }
    moves_.resize(m);
    for (std::size_t i = 0; i < m; ++i) {
        moves_[i] = mass_[i] > 0;
        if (!moves_[i]) r_[3 * i] = r_[3 * i + 1] = r_[3 * i + 2] = 0.0;
    }
}

// out = A x for all three coordinates at once (they share A); an unknown that does not move
// has x = 0 throughout (its residual starts at 0 and its row is zeroed).
void Fit::apply(const BigVector<double>& x, BigVector<double>& out, double mu) const {
    std::fill(out.begin(), out.end(), 0.0);
    for (std::size_t t = 0; t < live_.size(); ++t) {
        const std::uint32_t* u = &corner_[3 * t];
        if (u[0] == kNone && u[1] == kNone && u[2] == kNone) continue;
        const double* q = &block_[6 * t];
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
    for (std::size_t i = 0; i < nodes_.size(); ++i)
        for (int j = 0; j < 3; ++j) out[3 * i + j] = moves_[i] ? out[3 * i + j] + mu * mass_[i] * x[3 * i + j] : 0.0;
}

// Conjugate gradients on the normal equations, per coordinate; the moves in d_.
void Fit::solve(double mu) {
    const std::size_t m = nodes_.size();
    auto &r = r_, &d = d_, &p = p_, &ap = ap_;
    p = r;
    D3 rs(0.0);
    for (std::size_t i = 0; i < m; ++i)
        for (int j = 0; j < 3; ++j) rs[j] += r[3 * i + j] * r[3 * i + j];
    const double rs0 = rs[0] + rs[1] + rs[2];
    for (int it = 0; it < kConjugateGradients; ++it) {
        apply(p, ap, mu);
        D3 pap(0.0), alpha(0.0), rn(0.0);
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
}

// Move, then undo the moves around any triangle that turned (or nearly) over or became a needle.
void Fit::move_and_undo(const LodView& lod) {
    const std::size_t m = nodes_.size();
    normal_.resize(live_.size());
    for (std::size_t i = 0; i < live_.size(); ++i) normal_[i] = tri_normal(lod, live_[i]);
    for (std::size_t i = 0; i < m; ++i)
        if (moves_[i])
            for (int j = 0; j < 3; ++j) lod.node[nodes_[i]].pos[j] += d_[3 * i + j];
    for (bool changed = true; changed;) {
        changed = false;
        for (std::size_t i = 0; i < live_.size(); ++i) {
            const std::uint32_t* u = &corner_[3 * i];
            auto moved = [&](int k) { return u[k] != kNone && moves_[u[k]]; };
            if (!(moved(0) || moved(1) || moved(2)) || !turned(lod, normal_[i], live_[i])) continue;
            for (int k = 0; k < 3; ++k)
                if (moved(k)) {
                    for (int j = 0; j < 3; ++j) lod.node[nodes_[u[k]]].pos[j] -= d_[3 * u[k] + j];
                    moves_[u[k]] = 0, changed = true;
                }
        }
    }
}

// For every vertex whose node moved: the nearest input triangle walking from the node (the
// fit's walk), or, when that one is of another chart (across a seam), the nearest of the
// node's own input triangles in the vertex's chart.
void Fit::resample(const LodView& lod, const Mesh& mesh, const std::uint32_t* caller_tris,
                   SimplifyResult& out) const {
    const std::size_t v_count = mesh.vertex_count(), n = lod.node.size(), t_count = lod.tri_alive.size();
    out.resample_triangle.assign(v_count, kNone);
    out.resample_weights.assign(3 * v_count, 0.0f);
    const auto& node_of = mesh.vertex_node();
    // charts: the caller's vertices joined by its triangles (union-find with path halving)
    std::vector<std::uint32_t> chart(v_count);
    for (std::size_t i = 0; i < v_count; ++i) chart[i] = static_cast<std::uint32_t>(i);
    auto root = [&](std::uint32_t x) {
        while (chart[x] != x) x = chart[x] = chart[chart[x]];
        return x;
    };
    for (std::size_t t = 0; t < t_count; ++t) {
        if (!input_alive(t)) continue;
        const std::uint32_t a = root(caller_tris[3 * t]);
        for (int k = 1; k < 3; ++k) {
            const std::uint32_t b = root(caller_tris[3 * t + k]);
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
        const std::array<float, 3> p = to_float(lod.node[x].pos);
        if (!lod.node[x].alive || (p[0] == input_pos_[3 * x] && p[1] == input_pos_[3 * x + 1] &&
                                   p[2] == input_pos_[3 * x + 2]))
            continue;
        double w[3];
        near[x] = nearest(in, lod.node[x].pos, 2 * kWalk, [&](auto&&, auto&& expand) { expand(x); }, w);
        weight[x] = {float(w[0]), float(w[1]), float(w[2])};
    }
    for (std::size_t i = 0; i < v_count; ++i) {
        const std::uint32_t x = node_of[i];
        std::uint32_t t = near[x];
        if (t == kNone) continue;
        std::array<float, 3> w = weight[x];
        if (chart[caller_tris[3 * t]] != chart[i]) {  // across a seam: the node's own triangles of i's chart
            double b[3];
            t = nearest(in, lod.node[x].pos, 0, [&](auto&& consider, auto&&) {
                in.around(x, [&](std::uint32_t c) {
                    if (chart[caller_tris[3 * c]] == chart[i]) consider(c);
                });
            }, b);
            if (t == kNone) continue;
            w = {float(b[0]), float(b[1]), float(b[2])};
        }
        out.resample_triangle[i] = t;
        for (int k = 0; k < 3; ++k) out.resample_weights[3 * i + k] = w[k];
    }
}

}  // namespace facekeep::simplify_detail
