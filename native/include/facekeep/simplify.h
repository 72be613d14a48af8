// Importance-aware mesh simplification: edge collapses ordered by quadric error.
//
// A collapse u -> v removes vertex u; v survives with its own attributes, so the result keeps
// a subset of the caller's vertices and every per-vertex value of a kept vertex (groups, skin
// weights, shape keys, colours) survives exactly; only its position may move (to where the
// quadric error is least, as Blender's Decimate places it, then by the fit; with
// keep_positions every vertex stays where it was). The result is a list of triangles over
// the caller's vertex indices, every vertex's position, and for a vertex that moved where
// on the input its corners' UVs are to be read (resample_triangle: a texture stays in place).
//
// Topology works on welded positions (the Mesh weld), so a UV seam or a material border
// does not cut the surface apart; the caller's vertices at one position are that node's
// "wedges" (a glTF-style split mesh has one per UV island / material at the position).
// A collapse is allowed only when every wedge of u has a counterpart on v across the edge,
// so seams and material borders stay closed and only run along themselves (the vertex
// kinds of meshoptimizer's meshopt_simplify); open-border vertices never leave their place
// and only collapse along the border; non-manifold vertices never move; no triangle flips
// and no non-manifold edge appears (the link condition).
//
// Cost of a collapse: (Q_u + Q_v)(p) x (1 + importance_factor x max(w_u, w_v)), Q the plane
// quadrics of Garland & Heckbert 1997 (plus border planes), p the survivor's position.
// Importance multiplies the cost, so it decides where the budget goes without changing what
// error means: a flat region still simplifies at any importance. After the collapses, a fit
// moves the free survivors nearer the input's surface (SimplifyOptions::refit_iterations).
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace facekeep {

// "No vertex / triangle / node": the value of resample_triangle for a vertex that did not move,
// and the simplifier's own marker for an empty slot.
constexpr std::uint32_t kNone = 0xffffffffu;

struct SimplifyOptions {
    // Stop once at most this many triangles remain (0: as far as the constraints allow).
    std::size_t target_triangles = 0;
    // Stop before the first collapse whose error (world units: the RMS distance of the
    // survivor to the planes it stands for, before importance) exceeds this; infinity: none.
    float target_error = std::numeric_limits<float>::infinity();
    // A >= 0: cost x (1 + A x w). 0 is plain quadric simplification.
    float importance_factor = 0.0f;
    // Positions closer than weld_tolerance x bounding-box diagonal are one node (Mesh).
    float weld_tolerance = 1e-6f;
    // Weight of the planes that hold open borders in place (a surface plane weighs 1). 20:
    // swept over 1, 4, 20, 100 on the two samples with open borders (the UFO:AI female head,
    // the canonical face) at ratio 0.1; the others do not depend on it.
    float border_weight = 20.0f;
    // true: every kept vertex stays where it was (pure half-edge collapses, the LOD is a
    // subset of the input's vertices, positions too); false: a collapse of two free vertices
    // (off open borders, not locked) puts the survivor where its quadric is least, as
    // Garland & Heckbert and Blender's Decimate do (lower error; attributes still the survivor's).
    bool keep_positions = false;
    // Rounds of fitting after the collapses (0: none; ignored with keep_positions): the free
    // survivors (off open borders, not locked) move so that the LOD's surface passes nearer
    // the input's and the input's nearer the LOD's (least squares on the nearest points both
    // ways, the fit step of Hoppe et al. 1993's mesh optimization); a move that would flip or
    // nearly flip a triangle is undone. Measured at ratio 0.1 against Blender's plain Decimate
    // (the README's "LODs"): mean distance of the input's vertices to the LOD 0.6-0.8x what
    // the collapses alone leave.
    int refit_iterations = 2;
    // The LOD-to-input samples' share of the fit against the input-to-LOD ones (0: one-sided).
    float refit_reverse_weight = 0.5f;
    // Pull of every moved vertex back to where the collapses left it, per unit of fit weight.
    float refit_regularization = 0.05f;
    // Measure SimplifyResult::distances (what the LOD's switching distance is chosen by).
    bool measure_distances = false;
};

struct SimplifyResult {
    std::vector<std::uint32_t> triangles;  // #T' by 3 indices into the caller's vertices
    std::vector<std::uint32_t> source;     // #T': the input triangle each one was (corners moved)
    std::vector<float> positions;          // #V by 3: every vertex's position in the result
    std::size_t collapses = 0;             // collapses made
    float error = 0.0f;                    // largest collapse error made (world units)
    std::size_t input_triangles = 0;       // triangles taken as input (degenerate ones dropped)
    // Where the corner data (UVs) of a vertex that moved belongs now: the input triangle
    // nearest its new position among those of its own chart (the triangles connected to it
    // through shared caller vertices: with vertices split at UV seams, its UV island) and the
    // barycentric weights of that point, so the caller can read its UVs there (the texture
    // then stays where it was on the surface; a moved vertex with its own UVs drags the texture
    // along: the victim's face close-up, textured, at ratio 0.1 measured 1 - SSIM 1.14x plain
    // Decimate's). kNone for a vertex that did not move or is not in the result.
    std::vector<std::uint32_t> resample_triangle;  // #V
    std::vector<float> resample_weights;           // #V by 3
    // With measure_distances, per caller vertex: the distance from its input position to the
    // result's surface (world units), found by a walk over the result from the triangles of
    // the vertex's survivor, so an upper bound of the true distance (equal to it where the
    // walk's end is the nearest, as almost everywhere on a LOD). NaN for a vertex whose part
    // left the result (its survivor is in no triangle) or that was in no input triangle.
    std::vector<float> distances;  // #V, or empty
    // Where the time went, seconds per phase (a benchmark's counters).
    struct Phases {
        double weld = 0, build = 0, collapse = 0, refit = 0, resample = 0, measure = 0, output = 0;
    } phases;
};

// positions:  #V by 3 floats, world units, finite, V >= 1.
// triangles:  #T by 3 indices < V. Triangles whose corners weld onto fewer than three
//             nodes are degenerate and dropped from the result (counted out of
//             input_triangles); zero-area triangles are kept and simplified like others.
// importance: #V values in [0, 1] or nullptr (all 0); a node takes its wedges' maximum.
// Throws std::invalid_argument naming the argument on bad input.
SimplifyResult simplify(const float* positions, std::size_t vertex_count, const std::uint32_t* triangles,
                        std::size_t triangle_count, const float* importance, const SimplifyOptions& options);

}  // namespace facekeep
