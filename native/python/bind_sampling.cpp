// facekeep._native: view directions (thesis §3.2).
#include "convert.h"

namespace facekeep::bind {

void bind_sampling(py::module_& m) {
    m.def(
        "latlong_directions",
        [](int n_long, int n_lat, py::object up) { return directions_to_numpy(latlong_directions(n_long, n_lat, vec3(up, "up"))); },
        py::arg("n_long"), py::arg("n_lat"), py::arg("up") = py::make_tuple(0.0f, 0.0f, 1.0f),
        R"doc(latlong_directions(n_long, n_lat, up=(0, 0, 1)) -> float32[n_long*n_lat, 3]

Fixed sampling (thesis §3.2): longitude i*360/n_long, latitude
j*180/(n_lat+1) - 90 for j = 1..n_lat (0 when n_lat == 1); poles never used.
Unit vectors from the model centre toward the camera; longitude 0 is the
front (-Y for +Z up, +Z for +Y up), longitude 90 is cross(up, front).)doc");
    m.def(
        "geosphere_directions",
        [](int level, py::object up) { return directions_to_numpy(geosphere_directions(level, vec3(up, "up"))); },
        py::arg("level"), py::arg("up") = py::make_tuple(0.0f, 0.0f, 1.0f),
        R"doc(geosphere_directions(level, up=(0, 0, 1)) -> float32[N, 3]

Dynamic sampling (thesis §3.2) by octahedron subdivision: level 0 is the 6
octahedron vertices (front, side, back, other side, up, down); level k >= 1
returns only the normalised edge midpoints new at that level (12, 48, 192 ...).)doc");
}

}  // namespace facekeep::bind
