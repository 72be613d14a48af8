// Normalised importance, Simplygon-style decimation weights, Laplacian smoothing.
//
// Based on: Henriksson 2015 §3.6.4 (weight = 1 + A * d / d_max) and umbrella-
// operator Laplacian smoothing (Taubin 1995, first pass only).
// Data flow: scores -> d_max -> mapped weights; smoothing: vertices -> nodes
// -> Jacobi iterations over the one-ring -> vertices. Geodesic dilation: a
// multi-source Dijkstra (each source starts at (1 - value) * radius) bounded by
// the radius.
#include "facekeep/weights.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>
#include <utility>
#include <vector>

#include "check.h"

namespace facekeep {
namespace {

float max_score(const float* scores, std::size_t n) {
    detail::require_finite("scores", scores, n, 1);
    float m = 0.0f;
    for (std::size_t i = 0; i < n; ++i) m = std::max(m, scores[i]);
    return m;
}

}  // namespace

void decimation_weights(const float* scores, std::size_t n, float importance, float* out) {
    if (!std::isfinite(importance) || importance < 0.0f)
        detail::fail("importance must be a finite value >= 0, got ", importance);
    const float m = max_score(scores, n);
    for (std::size_t i = 0; i < n; ++i) out[i] = m > 0.0f ? 1.0f + importance * std::max(0.0f, scores[i]) / m : 1.0f;
}

void importance_weights(const float* scores, std::size_t n, float* out) {
    const float m = max_score(scores, n);
    for (std::size_t i = 0; i < n; ++i) out[i] = m > 0.0f ? std::clamp(scores[i] / m, 0.0f, 1.0f) : 0.0f;
}

void smooth(const Mesh& mesh, const float* values, float* out, int iterations, float factor) {
    detail::require_iterations(iterations);
    if (!(factor >= 0.0f && factor <= 1.0f)) detail::fail("factor must be in [0, 1], got ", factor);
    detail::require_finite("values", values, mesh.vertex_count(), 1);
    const auto& off = mesh.node_offsets();
    const auto& adj = mesh.node_adjacency();
    std::vector<float> cur = gather_nodes(mesh, values), prev;
    for (int it = 0; it < iterations; ++it) {
        prev = cur;
        for (std::size_t n = 0; n < cur.size(); ++n) {
            const std::uint32_t b = off[n], e = off[n + 1];
            if (b == e) continue;
            double sum = 0.0;
            for (std::uint32_t k = b; k < e; ++k) sum += prev[adj[k]];
            cur[n] = static_cast<float>((1.0 - factor) * prev[n] + factor * sum / (e - b));
        }
        if (cur == prev) break;  // a fixed point: further iterations change nothing
    }
    scatter_nodes(mesh, cur, out);
}

void geodesic_dilate(const Mesh& mesh, const float* values, float* out, float radius) {
    if (!(radius > 0.0f) || !std::isfinite(radius)) detail::fail("radius must be a finite value > 0, got ", radius);
    detail::require_finite("values", values, mesh.vertex_count(), 1);
    const auto& off = mesh.node_offsets();
    const auto& adj = mesh.node_adjacency();
    const auto& first = mesh.node_first_vertex();
    const float* pos = mesh.positions().data();
    std::vector<float> nodes = gather_nodes(mesh, values);
    const std::size_t n = nodes.size();
    const double r = radius;
    std::vector<double> dist(n, std::numeric_limits<double>::infinity());
    using Item = std::pair<double, std::uint32_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
    for (std::size_t i = 0; i < n; ++i)
        if (nodes[i] > 0.0f) {
            dist[i] = (1.0 - std::min(1.0f, nodes[i])) * r;
            queue.push({dist[i], static_cast<std::uint32_t>(i)});
        }
    while (!queue.empty()) {
        auto [d, a] = queue.top();
        queue.pop();
        if (d > dist[a] || d >= r) continue;
        const float* pa = pos + 3 * first[a];
        for (std::uint32_t k = off[a]; k < off[a + 1]; ++k) {
            const std::uint32_t b = adj[k];
            const float* pb = pos + 3 * first[b];
            const double dx = pa[0] - pb[0], dy = pa[1] - pb[1], dz = pa[2] - pb[2];
            const double nd = d + std::sqrt(dx * dx + dy * dy + dz * dz);
            if (nd < dist[b] && nd < r) {
                dist[b] = nd;
                queue.push({nd, b});
            }
        }
    }
    for (std::size_t i = 0; i < n; ++i) {
        const double spread = dist[i] < r ? 1.0 - dist[i] / r : 0.0;
        nodes[i] = std::max(std::max(nodes[i], 0.0f), static_cast<float>(spread));
    }
    scatter_nodes(mesh, nodes, out);
}

}  // namespace facekeep
