// Mesh: welding by position and one-ring connectivity in CSR form.
//
// Based on: the usual spatial-hash vertex welding (cells of twice the tolerance,
// so a vertex only has to look into the 2x2x2 block of cells nearest to it) and
// union-find with path halving; CSR adjacency as in libigl's adjacency_list.
// Data flow: positions -> cell of every vertex -> union of close pairs -> node id
// per vertex (numbered by lowest vertex) -> triangle edges on nodes -> CSR.
#include "facekeep/mesh.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>

#include "check.h"

namespace facekeep {
namespace {

struct UnionFind {
    std::vector<std::uint32_t> parent;
    explicit UnionFind(std::size_t n) : parent(n) {
        for (std::size_t i = 0; i < n; ++i) parent[i] = static_cast<std::uint32_t>(i);
    }
    std::uint32_t find(std::uint32_t x) {
        while (parent[x] != x) {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        return x;
    }
    // The smaller index becomes the root, so a set's root is its lowest member.
    void unite(std::uint32_t a, std::uint32_t b) {
        a = find(a);
        b = find(b);
        if (a == b) return;
        if (a < b) parent[b] = a;
        else parent[a] = b;
    }
};

void weld_exact(const std::vector<float>& p, UnionFind& sets) {
    const std::size_t n = p.size() / 3;
    std::vector<std::uint32_t> order(n);
    for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<std::uint32_t>(i);
    auto key = [&](std::uint32_t i) { return std::make_tuple(p[3 * i], p[3 * i + 1], p[3 * i + 2]); };
    std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return key(a) < key(b); });
    for (std::size_t i = 1; i < n; ++i)
        if (key(order[i]) == key(order[i - 1])) sets.unite(order[i], order[i - 1]);
}

// LSD radix sort of (key, index) pairs by the low `bits` bits of the key; stable,
// so equal keys keep ascending indices.
void radix_sort(std::vector<std::pair<std::uint64_t, std::uint32_t>>& items, int bits) {
    constexpr int kDigit = 11;
    constexpr std::size_t kBuckets = std::size_t{1} << kDigit;
    std::vector<std::pair<std::uint64_t, std::uint32_t>> tmp(items.size());
    std::vector<std::size_t> count(kBuckets);
    for (int shift = 0; shift < bits; shift += kDigit) {
        std::fill(count.begin(), count.end(), 0);
        for (const auto& it : items) ++count[(it.first >> shift) & (kBuckets - 1)];
        std::size_t sum = 0;
        for (auto& c : count) {
            std::size_t here = c;
            c = sum;
            sum += here;
        }
        for (const auto& it : items) tmp[count[(it.first >> shift) & (kBuckets - 1)]++] = it;
        items.swap(tmp);
    }
}

// Cells of at least the tolerance, keyed by 21 bits per axis (index + 1, so a
// neighbour offset never under- or overflows a field): key(c + d) = key(c) + key(d).
// Vertices sorted by key; for each of the 13 "forward" neighbour offsets a cursor
// walks the sorted cells once, so every lookup is sequential.
void weld_tolerant(const std::vector<float>& p, const std::array<float, 6>& box, double tol, UnionFind& sets) {
    const std::size_t n = p.size() / 3;
    constexpr int kBits = 21;
    constexpr std::int64_t kMaxCell = (std::int64_t{1} << kBits) - 4;
    double extent = 0.0;
    for (int k = 0; k < 3; ++k) extent = std::max(extent, static_cast<double>(box[3 + k]) - box[k]);
    const double cell = std::max(tol, extent / static_cast<double>(kMaxCell));
    const double tol2 = tol * tol;

    std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(n);
    for (std::size_t i = 0; i < n; ++i) {
        std::uint64_t key = 0;
        for (int k = 0; k < 3; ++k) {
            auto c = static_cast<std::int64_t>((static_cast<double>(p[3 * i + k]) - box[k]) / cell);
            key = (key << kBits) | static_cast<std::uint64_t>(std::clamp<std::int64_t>(c, 0, kMaxCell) + 1);
        }
        keyed[i] = {key, static_cast<std::uint32_t>(i)};
    }
    radix_sort(keyed, 3 * kBits);

    // runs of equal keys = occupied cells
    std::vector<std::uint64_t> cell_key;
    std::vector<std::uint32_t> cell_start;
    for (std::size_t i = 0; i < n; ++i)
        if (i == 0 || keyed[i].first != keyed[i - 1].first) {
            cell_key.push_back(keyed[i].first);
            cell_start.push_back(static_cast<std::uint32_t>(i));
        }
    const std::size_t cells = cell_key.size();
    cell_start.push_back(static_cast<std::uint32_t>(n));

    auto close_pair = [&](std::uint32_t a, std::uint32_t b) {
        double d2 = 0.0;
        for (int k = 0; k < 3; ++k) {
            double d = static_cast<double>(p[3 * a + k]) - p[3 * b + k];
            d2 += d * d;
        }
        return d2 <= tol2;
    };
    auto join_cells = [&](std::size_t u, std::size_t w) {
        for (std::uint32_t i = cell_start[u]; i < cell_start[u + 1]; ++i)
            for (std::uint32_t j = (u == w ? i + 1 : cell_start[w]); j < cell_start[w + 1]; ++j)
                if (close_pair(keyed[i].second, keyed[j].second)) sets.unite(keyed[i].second, keyed[j].second);
    };

    for (std::size_t u = 0; u < cells; ++u) join_cells(u, u);
    for (int dx = 0; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
            for (int dz = -1; dz <= 1; ++dz) {
                // forward offsets only: each unordered pair of cells is visited once
                if (dx == 0 && (dy < 0 || (dy == 0 && dz <= 0))) continue;
                const std::int64_t delta = (std::int64_t{dx} << (2 * kBits)) + (std::int64_t{dy} << kBits) + dz;
                std::size_t cursor = 0;
                for (std::size_t u = 0; u < cells; ++u) {
                    const std::uint64_t target = cell_key[u] + static_cast<std::uint64_t>(delta);
                    while (cursor < cells && cell_key[cursor] < target) ++cursor;
                    if (cursor == cells) break;
                    if (cell_key[cursor] == target) join_cells(u, cursor);
                }
            }
}

// The three welded nodes of triangle t; false when two corners weld together (degenerate).
bool triangle_nodes(const std::vector<std::uint32_t>& triangles, const std::vector<std::uint32_t>& vertex_node,
                    std::size_t t, std::uint32_t n3[3]) {
    for (int k = 0; k < 3; ++k) n3[k] = vertex_node[triangles[3 * t + k]];
    return n3[0] != n3[1] && n3[1] != n3[2] && n3[0] != n3[2];
}

std::array<float, 6> bounding_box(const std::vector<float>& p) {
    std::array<float, 6> box = {p[0], p[1], p[2], p[0], p[1], p[2]};
    for (std::size_t i = 0; i < p.size(); i += 3)
        for (int k = 0; k < 3; ++k) {
            box[k] = std::min(box[k], p[i + k]);
            box[3 + k] = std::max(box[3 + k], p[i + k]);
        }
    return box;
}

// node ids, numbered in order of their lowest vertex
void number_nodes(UnionFind& sets, std::size_t vertex_count, std::vector<std::uint32_t>& vertex_node,
                  std::vector<std::uint32_t>& node_first_vertex) {
    vertex_node.resize(vertex_count);
    for (std::size_t v = 0; v < vertex_count; ++v) {
        std::uint32_t root = sets.find(static_cast<std::uint32_t>(v));
        if (root == v) {
            vertex_node[v] = static_cast<std::uint32_t>(node_first_vertex.size());
            node_first_vertex.push_back(root);
        } else {
            vertex_node[v] = vertex_node[root];
        }
    }
}

// CSR one-rings of the nodes through the edges of the non-degenerate triangles; returns
// how many triangles those are.
std::size_t build_adjacency(const std::vector<std::uint32_t>& triangles, const std::vector<std::uint32_t>& vertex_node,
                            std::size_t nodes, std::vector<std::uint32_t>& offsets,
                            std::vector<std::uint32_t>& adjacency) {
    const std::size_t triangle_count = triangles.size() / 3;
    std::uint32_t n3[3];
    // count edge ends per node (both directions of all three edges)
    std::size_t valid = 0;
    std::vector<std::uint32_t> degree(nodes + 1, 0);
    for (std::size_t t = 0; t < triangle_count; ++t) {
        if (!triangle_nodes(triangles, vertex_node, t, n3)) continue;
        ++valid;
        for (std::uint32_t n : n3) degree[n] += 2;
    }
    // CSR offsets, then fill
    std::vector<std::uint32_t> start(nodes + 1, 0);
    for (std::size_t n = 0; n < nodes; ++n) start[n + 1] = start[n] + degree[n];
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    std::vector<std::uint32_t> ends(start[nodes]);
    for (std::size_t t = 0; t < triangle_count; ++t) {
        if (!triangle_nodes(triangles, vertex_node, t, n3)) continue;
        for (int k = 0; k < 3; ++k) {
            std::uint32_t a = n3[k], b = n3[(k + 1) % 3];
            ends[fill[a]++] = b;
            ends[fill[b]++] = a;
        }
    }
    // sort and deduplicate each row in place
    offsets.assign(nodes + 1, 0);
    std::size_t out = 0;
    for (std::size_t n = 0; n < nodes; ++n) {
        auto first = ends.begin() + start[n], last = ends.begin() + start[n + 1];
        std::sort(first, last);
        last = std::unique(first, last);
        for (auto it = first; it != last; ++it) ends[out++] = *it;
        offsets[n + 1] = static_cast<std::uint32_t>(out);
    }
    ends.resize(out);
    ends.shrink_to_fit();
    adjacency = std::move(ends);
    return valid;
}

}  // namespace

Mesh::Mesh(const float* positions, std::size_t vertex_count, const std::uint32_t* triangles,
           std::size_t triangle_count, float weld_tolerance, bool connectivity) {
    using detail::fail;
    // check the input
    if (vertex_count == 0) fail("positions is empty: a mesh needs at least one vertex");
    if (!std::isfinite(weld_tolerance) || weld_tolerance < 0.0f)
        fail("weld_tolerance must be a finite value >= 0, got ", weld_tolerance);
    detail::require_coordinates("positions", positions, 3 * vertex_count);
    detail::require_triangles(triangles, triangle_count, vertex_count);
    positions_.assign(positions, positions + 3 * vertex_count);
    triangle_count_ = triangle_count;

    bounds_ = bounding_box(positions_);
    // weld: vertices within tolerance x diagonal become one node
    UnionFind sets(vertex_count);
    const double tol = static_cast<double>(weld_tolerance) * diagonal();
    if (tol > 0.0) weld_tolerant(positions_, bounds_, tol, sets);
    else weld_exact(positions_, sets);
    number_nodes(sets, vertex_count, vertex_node_, node_first_vertex_);
    if (connectivity) {
        triangles_.assign(triangles, triangles + 3 * triangle_count);
        valid_triangles_ = build_adjacency(triangles_, vertex_node_, node_first_vertex_.size(), offsets_, adjacency_);
    }
}

std::vector<std::uint32_t> Mesh::neighbors(std::size_t v) const {
    if (v >= vertex_count())
        throw std::out_of_range("vertex " + std::to_string(v) + " is out of range for " +
                                std::to_string(vertex_count()) + " vertices");
    std::uint32_t n = vertex_node_[v];
    std::vector<std::uint32_t> result;
    for (std::uint32_t k = offsets_[n]; k < offsets_[n + 1]; ++k) result.push_back(node_first_vertex_[adjacency_[k]]);
    std::sort(result.begin(), result.end());
    return result;
}

float Mesh::diagonal() const {
    // in double: float squares of extents near 1e19 overflow, near 1e-20 underflow to 0
    const double dx = double(bounds_[3]) - bounds_[0], dy = double(bounds_[4]) - bounds_[1],
                 dz = double(bounds_[5]) - bounds_[2];
    return static_cast<float>(std::sqrt(dx * dx + dy * dy + dz * dz));
}

std::vector<std::uint32_t> Mesh::component_labels() const {
    if (offsets_.size() != node_count() + 1)
        throw std::logic_error("component_labels: the mesh was built without connectivity");
    UnionFind sets(node_count());
    for (std::size_t n = 0; n < node_count(); ++n)
        for (std::uint32_t k = offsets_[n]; k < offsets_[n + 1]; ++k)
            sets.unite(static_cast<std::uint32_t>(n), adjacency_[k]);
    // nodes are numbered by their lowest vertex, so numbering roots in node order numbers the
    // components by their lowest vertex
    constexpr std::uint32_t unset = std::numeric_limits<std::uint32_t>::max();
    std::vector<std::uint32_t> root_label(node_count(), unset), labels(vertex_node_.size());
    std::uint32_t next = 0;
    for (std::size_t n = 0; n < node_count(); ++n) {
        std::uint32_t r = sets.find(static_cast<std::uint32_t>(n));
        if (root_label[r] == unset) root_label[r] = next++;
    }
    for (std::size_t v = 0; v < vertex_node_.size(); ++v) labels[v] = root_label[sets.find(vertex_node_[v])];
    return labels;
}

std::size_t Mesh::component_count() const {
    const auto labels = component_labels();
    std::uint32_t most = 0;
    for (auto l : labels) most = std::max(most, l + 1);
    return node_count() == 0 ? 0 : most;
}

std::vector<float> gather_nodes(const Mesh& mesh, const float* vertex_values) {
    std::vector<float> nodes(mesh.node_count(), -std::numeric_limits<float>::infinity());
    const auto& map = mesh.vertex_node();
    for (std::size_t v = 0; v < map.size(); ++v) nodes[map[v]] = std::max(nodes[map[v]], vertex_values[v]);
    return nodes;
}

void scatter_nodes(const Mesh& mesh, const std::vector<float>& node_values, float* vertex_values) {
    const auto& map = mesh.vertex_node();
    for (std::size_t v = 0; v < map.size(); ++v) vertex_values[v] = node_values[map[v]];
}

}  // namespace facekeep
