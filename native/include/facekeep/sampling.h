// View directions around the model (thesis §3.2).
//
// Every direction is a unit vector from the model centre toward the camera.
// Both samplers work in a frame built from `up`: "front" is the direction the
// character faces, -Y for any up that is not along Y (Blender: +Z up, face toward
// -Y) and +Z when up is along Y (Y-up formats such as glTF: face toward +Z);
// side = cross(up, front) (+X for +Z up): longitude grows from the front toward it.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

namespace facekeep {

using Vec3 = std::array<float, 3>;

// Orthonormal frame {front, side, up} for an up vector (any non-zero, finite length).
// front is -Y (or +Z when up is parallel to Y) made perpendicular to up;
// side = cross(up, front). Throws std::invalid_argument for a zero or non-finite up.
std::array<Vec3, 3> frame_from_up(const Vec3& up);

// Fixed sampling (thesis §3.2): n_long longitudes i*360/n_long (i = 0..n_long-1,
// longitude 0 = front, growing toward side) times n_lat latitudes
// j*180/(n_lat+1) - 90 (j = 1..n_lat; latitude 0 when n_lat == 1); the poles are
// never used. Latitude-major order (all longitudes of the lowest latitude first).
// n_long >= 1, n_lat >= 1. Returns n_long*n_lat directions.
std::vector<Vec3> latlong_directions(int n_long, int n_lat, const Vec3& up);

// Dynamic sampling by octahedron subdivision (thesis §3.2): level 0 returns the 6
// octahedron vertices (+front, +side, -front, -side, +up, -up); level k >= 1
// returns only the vertices that the k-th midpoint subdivision adds (12, 48, 192,
// 768, ... = 12 * 4^(k-1)), normalised, so levels can be rendered one after
// another. 0 <= level <= 8.
std::vector<Vec3> geosphere_directions(int level, const Vec3& up);

}  // namespace facekeep
