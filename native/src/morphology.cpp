// Dilation, erosion and closing of vertex scores over the one-ring.
//
// Based on: Henriksson 2015 §3.6.1 (mesh morphology on scores: dilate with the
// mean of the initially non-zero neighbours, erode where a neighbour is zero).
// Data flow: vertices -> nodes (max) -> Jacobi-style iterations that read
// only the previous iteration's values -> nodes -> vertices.
#include "facekeep/morphology.h"

#include <vector>

#include "check.h"

namespace facekeep {
namespace {

std::vector<float> checked_nodes(const Mesh& mesh, const float* scores, int iterations) {
    detail::require_iterations(iterations);
    detail::require_non_negative("scores", scores, mesh.vertex_count());
    return gather_nodes(mesh, scores);
}

void dilate_nodes(const Mesh& mesh, std::vector<float>& cur, int iterations) {
    const auto& off = mesh.node_offsets();
    const auto& adj = mesh.node_adjacency();
    std::vector<float> prev;
    for (int it = 0; it < iterations; ++it) {
        prev = cur;
        for (std::size_t n = 0; n < cur.size(); ++n) {
            if (prev[n] != 0.0f) continue;
            double sum = 0.0;
            int count = 0;
            for (std::uint32_t k = off[n]; k < off[n + 1]; ++k)
                if (prev[adj[k]] != 0.0f) {
                    sum += prev[adj[k]];
                    ++count;
                }
            if (count) cur[n] = static_cast<float>(sum / count);
        }
        if (cur == prev) break;  // converged: further iterations change nothing
    }
}

void erode_nodes(const Mesh& mesh, std::vector<float>& cur, int iterations) {
    const auto& off = mesh.node_offsets();
    const auto& adj = mesh.node_adjacency();
    std::vector<float> prev;
    for (int it = 0; it < iterations; ++it) {
        prev = cur;
        for (std::size_t n = 0; n < cur.size(); ++n) {
            if (prev[n] == 0.0f) continue;
            for (std::uint32_t k = off[n]; k < off[n + 1]; ++k)
                if (prev[adj[k]] == 0.0f) {
                    cur[n] = 0.0f;
                    break;
                }
        }
        if (cur == prev) break;  // converged
    }
}

}  // namespace

void dilate(const Mesh& mesh, const float* scores, float* out, int iterations) {
    auto nodes = checked_nodes(mesh, scores, iterations);
    dilate_nodes(mesh, nodes, iterations);
    scatter_nodes(mesh, nodes, out);
}

void erode(const Mesh& mesh, const float* scores, float* out, int iterations) {
    auto nodes = checked_nodes(mesh, scores, iterations);
    erode_nodes(mesh, nodes, iterations);
    scatter_nodes(mesh, nodes, out);
}

void close(const Mesh& mesh, const float* scores, float* out, int iterations) {
    auto nodes = checked_nodes(mesh, scores, iterations);
    dilate_nodes(mesh, nodes, iterations);
    erode_nodes(mesh, nodes, iterations);
    scatter_nodes(mesh, nodes, out);
}

}  // namespace facekeep
