// Grouping of scored vertices and height-biased group filtering (thesis §3.6.2-3, §3.6.5).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "facekeep/mesh.h"

namespace facekeep {

// labels: #V output. 0 where the score is 0, else 1..G by connected component of
// the non-zero welded nodes, numbered in order of each group's lowest vertex.
// Returns G. Iterative flood fill (no recursion). NaN in scores is an error.
int label_groups(const Mesh& mesh, const float* scores, std::int32_t* labels);

struct GroupInfo {
    std::size_t vertex_count = 0;     // original vertices in the group
    float max_score = 0.0f;           // largest score in the group
    std::array<float, 3> mean{};      // mean position of the group's welded nodes
    float height_bias = 0.0f;         // 1 at the model's bottom .. 2 at its top (along up)
    float biased_score = 0.0f;        // max_score * height_bias
};

struct FilterInfo {
    int dominant_group = 0;           // 1-based label of the winner; 0 when there is no group
    float biased_max_score = 0.0f;    // the winner's biased score (0 without groups)
    int group_count = 0;
    std::vector<int> kept_groups;     // labels kept (the dominant one included), ascending
    float model_height = 0.0f;        // extent of the mesh along up
    std::vector<GroupInfo> groups;    // index label - 1
    std::vector<std::int32_t> labels; // #V labels as label_groups() gives them
};

// scores: #V; up: finite, non-zero; keep_distance >= 0 (fraction of model height).
// filtered: #V output (may alias scores): scores of the kept groups, 0 elsewhere.
// The dominant group has the largest max_score * height_bias; every group whose
// mean lies within keep_distance * model height of the dominant group's mean is kept.
FilterInfo filter_groups(const Mesh& mesh, const float* scores, const std::array<float, 3>& up,
                         float keep_distance, float* filtered);

}  // namespace facekeep
