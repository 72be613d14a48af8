// Connected groups of scored vertices and the height-biased dominant group.
//
// Based on: Henriksson 2015 §3.6.2 (groups of connected non-zero vertices),
// §3.6.3 (bias each group's maximum score by its normalised height, 1 at the
// bottom and 2 at the top, keep the groups near the dominant one), §3.6.5
// (biased maximum score and group count as confidence metrics).
// Data flow: scores -> nodes -> iterative flood fill -> per-group statistics ->
// dominant group -> kept groups -> filtered scores.
#include "facekeep/groups.h"

#include <algorithm>
#include <cmath>

#include "check.h"
#include "facekeep/sampling.h"

namespace facekeep {
namespace {

int label_nodes(const Mesh& mesh, const std::vector<float>& nodes, std::vector<std::int32_t>& node_label) {
    const auto& off = mesh.node_offsets();
    const auto& adj = mesh.node_adjacency();
    node_label.assign(nodes.size(), 0);
    std::vector<std::uint32_t> stack;
    int groups = 0;
    for (std::size_t seed = 0; seed < nodes.size(); ++seed) {
        if (nodes[seed] == 0.0f || node_label[seed]) continue;
        const std::int32_t label = ++groups;
        node_label[seed] = label;
        stack.assign(1, static_cast<std::uint32_t>(seed));
        while (!stack.empty()) {
            std::uint32_t n = stack.back();
            stack.pop_back();
            for (std::uint32_t k = off[n]; k < off[n + 1]; ++k) {
                std::uint32_t m = adj[k];
                if (nodes[m] != 0.0f && !node_label[m]) {
                    node_label[m] = label;
                    stack.push_back(m);
                }
            }
        }
    }
    return groups;
}

}  // namespace

int label_groups(const Mesh& mesh, const float* scores, std::int32_t* labels) {
    detail::require_non_negative("scores", scores, mesh.vertex_count());
    std::vector<std::int32_t> node_label;
    int groups = label_nodes(mesh, gather_nodes(mesh, scores), node_label);
    const auto& map = mesh.vertex_node();
    for (std::size_t v = 0; v < map.size(); ++v) labels[v] = node_label[map[v]];
    return groups;
}

FilterInfo filter_groups(const Mesh& mesh, const float* scores, const std::array<float, 3>& up,
                         float keep_distance, float* filtered) {
    using detail::fail;
    detail::require_non_negative("scores", scores, mesh.vertex_count());
    if (!std::isfinite(keep_distance) || keep_distance < 0.0f)
        fail("keep_distance must be a finite value >= 0, got ", keep_distance);
    const Vec3 u = frame_from_up(up)[2];  // validates and normalises up

    FilterInfo info;
    const std::vector<float> nodes = gather_nodes(mesh, scores);
    std::vector<std::int32_t> node_label;
    info.group_count = label_nodes(mesh, nodes, node_label);
    info.groups.resize(info.group_count);

    // model extent along up
    const auto& pos = mesh.positions();
    const std::size_t nv = mesh.vertex_count();
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t v = 0; v < nv; ++v) {
        double h = u[0] * pos[3 * v] + u[1] * pos[3 * v + 1] + u[2] * pos[3 * v + 2];
        lo = std::min(lo, h);
        hi = std::max(hi, h);
    }
    info.model_height = static_cast<float>(hi - lo);

    // per-group statistics over welded nodes
    std::vector<std::array<double, 3>> sum(info.group_count, {0.0, 0.0, 0.0});
    std::vector<std::size_t> node_count(info.group_count, 0);
    const auto& first = mesh.node_first_vertex();
    for (std::size_t n = 0; n < nodes.size(); ++n) {
        if (!node_label[n]) continue;
        const int g = node_label[n] - 1;
        const std::uint32_t v = first[n];
        for (int k = 0; k < 3; ++k) sum[g][k] += pos[3 * v + k];
        ++node_count[g];
        info.groups[g].max_score = std::max(info.groups[g].max_score, nodes[n]);
    }
    const auto& map = mesh.vertex_node();
    for (std::size_t v = 0; v < nv; ++v)
        if (node_label[map[v]]) ++info.groups[node_label[map[v]] - 1].vertex_count;

    for (int g = 0; g < info.group_count; ++g) {
        GroupInfo& gi = info.groups[g];
        for (int k = 0; k < 3; ++k) gi.mean[k] = static_cast<float>(sum[g][k] / static_cast<double>(node_count[g]));
        double h = u[0] * gi.mean[0] + u[1] * gi.mean[1] + u[2] * gi.mean[2];
        gi.height_bias = hi > lo ? static_cast<float>(1.0 + (h - lo) / (hi - lo)) : 1.0f;
        gi.biased_score = gi.max_score * gi.height_bias;
        if (info.dominant_group == 0 || gi.biased_score > info.groups[info.dominant_group - 1].biased_score)
            info.dominant_group = g + 1;
    }

    // keep the groups near the dominant one
    std::vector<char> keep(info.group_count + 1, 0);
    if (info.dominant_group) {
        const GroupInfo& dom = info.groups[info.dominant_group - 1];
        info.biased_max_score = dom.biased_score;
        const double scale = info.model_height > 0.0f ? info.model_height : mesh.diagonal();
        const double limit = keep_distance * scale;
        for (int g = 0; g < info.group_count; ++g) {
            double d2 = 0.0;
            for (int k = 0; k < 3; ++k) d2 += (info.groups[g].mean[k] - dom.mean[k]) * (info.groups[g].mean[k] - dom.mean[k]);
            if (g + 1 == info.dominant_group || std::sqrt(d2) <= limit) {
                keep[g + 1] = 1;
                info.kept_groups.push_back(g + 1);
            }
        }
    }

    info.labels.resize(nv);
    for (std::size_t v = 0; v < nv; ++v) {
        const std::int32_t label = node_label[map[v]];
        info.labels[v] = label;
        filtered[v] = keep[label] ? scores[v] : 0.0f;
    }
    return info;
}

}  // namespace facekeep
