// Morphological clean-up of per-vertex scores on mesh connectivity (thesis §3.6.1).
//
// All three work on the welded nodes of the mesh (a node's value is the maximum
// of its vertices' values) and write every vertex its node's result, so vertices
// on both sides of a seam end equal. "Non-zero" means != 0.
#pragma once

#include "facekeep/mesh.h"

namespace facekeep {

// scores: #V input values; out: #V results (may be the same array as scores).
// iterations >= 0 (0 copies the input). NaN in scores is an error.

// Each zero node with non-zero neighbours gets the mean of its initially
// non-zero neighbours' values ("initially": as at the start of the iteration).
void dilate(const Mesh& mesh, const float* scores, float* out, int iterations = 1);
// Each non-zero node with at least one initially zero neighbour becomes zero.
void erode(const Mesh& mesh, const float* scores, float* out, int iterations = 1);
// dilate `iterations` times, then erode `iterations` times (fills small holes).
void close(const Mesh& mesh, const float* scores, float* out, int iterations = 1);

}  // namespace facekeep
