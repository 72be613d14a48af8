// Mesh connectivity for the per-vertex stages (morphology, groups, smoothing).
//
// A Mesh keeps the caller's vertices (V of them, original order) and joins those
// that share a position, within a tolerance, into "welded" nodes. Connectivity
// (the one-ring through triangle edges, stored as CSR) is built on the welded
// nodes, so a UV seam or a hard edge never cuts a region apart, while every
// per-vertex array stays indexed by the original vertex. Vertices that are not
// welded together and share no edge (eyes, teeth, separate objects) stay in
// separate connected components.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace facekeep {

class Mesh {
public:
    // positions:       #V by 3 floats, row-major, world units; finite; V >= 1.
    // triangles:       #T by 3 vertex indices into positions, row-major; T may be 0.
    //                  Triangles whose corners weld onto fewer than 3 distinct nodes
    //                  are degenerate and are skipped for connectivity.
    // weld_tolerance:  vertices closer than weld_tolerance x (bounding-box diagonal)
    //                  are one node; 0 joins only bit-identical positions; < 0 or
    //                  non-finite is an error.
    // connectivity:    false builds only the weld (vertex_node, node_first_vertex): the
    //                  simplifier keeps its own triangle lists, and the one-ring CSR is a
    //                  quarter of a 1M-triangle Mesh's build time; node_offsets() and
    //                  node_adjacency() and triangles() are then empty (a copy of a 1M-
    //                  triangle input is 12 MB of the simplifier's peak) and
    //                  valid_triangle_count() is 0.
    // Throws std::invalid_argument naming the argument on bad input.
    Mesh(const float* positions, std::size_t vertex_count, const std::uint32_t* triangles,
         std::size_t triangle_count, float weld_tolerance = 1e-6f, bool connectivity = true);

    std::size_t vertex_count() const { return positions_.size() / 3; }
    std::size_t triangle_count() const { return triangle_count_; }
    // Triangles that survived the degeneracy check.
    std::size_t valid_triangle_count() const { return valid_triangles_; }
    // Number of welded nodes (<= vertex_count()).
    std::size_t node_count() const { return node_first_vertex_.size(); }

    const std::vector<float>& positions() const { return positions_; }
    const std::vector<std::uint32_t>& triangles() const { return triangles_; }
    // #V: welded node of every original vertex.
    const std::vector<std::uint32_t>& vertex_node() const { return vertex_node_; }
    // #N: lowest original vertex index of every node (its representative).
    const std::vector<std::uint32_t>& node_first_vertex() const { return node_first_vertex_; }
    // CSR one-ring of the welded nodes: neighbours of node n are
    // node_adjacency()[node_offsets()[n] .. node_offsets()[n+1]), sorted, unique, never n.
    const std::vector<std::uint32_t>& node_offsets() const { return offsets_; }
    const std::vector<std::uint32_t>& node_adjacency() const { return adjacency_; }

    // Neighbours of original vertex v as node representatives (original vertex ids,
    // sorted ascending). Throws std::out_of_range for v >= vertex_count().
    std::vector<std::uint32_t> neighbors(std::size_t v) const;

    // Axis-aligned bounds {min x, min y, min z, max x, max y, max z}.
    std::array<float, 6> bounds() const { return bounds_; }
    float diagonal() const;

    // Number of connected components of the welded graph (isolated nodes count).
    std::size_t component_count() const;

    // The connected component of every original vertex, numbered 0..component_count()-1 in
    // the order of their lowest vertex (seam twins share their node's component).
    std::vector<std::uint32_t> component_labels() const;

private:
    std::vector<float> positions_;
    std::vector<std::uint32_t> triangles_;
    std::vector<std::uint32_t> vertex_node_;
    std::vector<std::uint32_t> node_first_vertex_;
    std::vector<std::uint32_t> offsets_;
    std::vector<std::uint32_t> adjacency_;
    std::array<float, 6> bounds_{};
    std::size_t valid_triangles_ = 0;
    std::size_t triangle_count_ = 0;
};

// Per-node value from a per-vertex array: the maximum over the node's vertices.
std::vector<float> gather_nodes(const Mesh& mesh, const float* vertex_values);
// Per-vertex value from a per-node array (every vertex gets its node's value).
void scatter_nodes(const Mesh& mesh, const std::vector<float>& node_values, float* vertex_values);

}  // namespace facekeep
