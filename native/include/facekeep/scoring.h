// Projection of 2D face boxes back onto the mesh vertices (thesis §3.5).
#pragma once

#include <cstddef>

#include "facekeep/mesh.h"
#include "facekeep/occluders.h"

namespace facekeep {

// Accumulates one view's face boxes into per-vertex scores and returns how many
// vertices gained score.
//
// mesh:            the character; scores are per original vertex.
// occluders:       every rendered surface (including the character itself).
// view:            4x4 row-major world -> camera matrix (camera looks down -Z,
//                  +Y up; Blender's matrix_world.inverted()); finite, invertible.
// projection:      4x4 row-major camera -> clip matrix, OpenGL convention
//                  (Blender's calc_matrix_camera); perspective or orthographic;
//                  finite, non-singular.
// width, height:   image size in pixels (>= 1). Pixel x = (ndc_x + 1)/2 * width,
//                  y = (1 - ndc_y)/2 * height (origin top-left, rows down).
// rects:           #R by rect_columns floats: x, y, w, h (pixels, top-left
//                  origin) and, with rect_columns == 5, a confidence that scales
//                  the gain. Boxes are clipped to the image; empty ones, ones
//                  wholly outside and ones with confidence <= 0 are skipped.
// scores:          #V floats, accumulated in place.
// depth_tolerance: world units. A vertex is visible when the segment from the
//                  camera to it hits nothing closer than distance - depth_tolerance.
//                  < 0 selects 1e-3 x the mesh's bounding-box diagonal.
// A vertex inside a box's inscribed circle (centre c, radius r = min(w, h)/2)
// gains (1 - |p - c| / r) x confidence, summed over boxes, when it is visible
// and inside the view volume (clip w > 0, -1 <= ndc z <= 1).
// Throws std::invalid_argument on bad input (nothing is written then).
std::size_t score_view(const Mesh& mesh, const Occluders& occluders, const float view[16],
                       const float projection[16], int width, int height, const float* rects,
                       std::size_t rect_count, int rect_columns, float* scores, float depth_tolerance = -1.0f);

}  // namespace facekeep
