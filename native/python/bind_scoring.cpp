// facekeep._native: score_view (thesis §3.5).
#include "convert.h"

namespace facekeep::bind {

void bind_scoring(py::module_& m) {
    m.def(
        "score_view",
        [](py::handle mesh_, py::handle occluders_, py::object view, py::object projection, int width,
           int height, py::object rects, py::object scores, float depth_tolerance) {
            const Mesh& mesh = live<Mesh>(mesh_, "mesh");
            const Occluders& occluders = live<Occluders>(occluders_, "occluders");
            FloatArray v = float_array(view, "view", 4, 4);
            FloatArray p = float_array(projection, "projection", 4, 4);
            py::array r0 = as_numeric(rects, "rects", "fiu");
            FloatArray r;
            int columns = 4;
            if (r0.size() == 0 && r0.ndim() <= 2) {
                r = FloatArray(py::ssize_t{0});
            } else {
                if (r0.ndim() != 2 || (r0.shape(1) != 4 && r0.shape(1) != 5))
                    value_error("rects must have shape (R, 4) or (R, 5), got ", shape_of(r0));
                columns = static_cast<int>(r0.shape(1));
                r = FloatArray::ensure(r0);
            }
            auto s = py::array_t<float>::ensure(scores);
            if (!s || !py::isinstance<py::array_t<float>>(scores) || s.ndim() != 1 ||
                static_cast<std::size_t>(s.shape(0)) != mesh.vertex_count() ||
                !(s.flags() & py::array::c_style) || !s.writeable())
                value_error("scores must be a writeable, C-contiguous float32 array of shape (", mesh.vertex_count(),
                            ",); it is accumulated in place");
            float* out = s.mutable_data();
            const std::size_t count = columns ? static_cast<std::size_t>(r.size()) / columns : 0;
            py::gil_scoped_release release;
            return score_view(mesh, occluders, v.data(), p.data(), width, height, r.data(), count, columns, out,
                              depth_tolerance);
        },
        py::arg("mesh"), py::arg("occluders"), py::arg("view"), py::arg("projection"), py::arg("width"),
        py::arg("height"), py::arg("rects"), py::arg("scores"), py::arg("depth_tolerance") = -1.0f,
        R"doc(score_view(mesh, occluders, view, projection, width, height, rects, scores, depth_tolerance=-1) -> int

Thesis §3.5: accumulates one view's boxes into scores (float32[V], in place)
and returns how many vertices gained score. view: world -> camera (camera looks
down -Z; Blender's matrix_world.inverted()); projection: camera -> clip, OpenGL
convention (calc_matrix_camera), perspective or orthographic. Pixel
x = (ndc_x + 1)/2 * width, y = (1 - ndc_y)/2 * height, origin top-left.
rects: float[R, 4|5] x, y, w, h (+ confidence). A vertex inside a box's
inscribed circle (centre c, r = min(w, h)/2) gains (1 - |p - c|/r) (x confidence)
only if visible: nothing in occluders is hit closer than distance - depth_tolerance
along the ray from the camera. depth_tolerance < 0: 1e-3 x mesh diagonal.
Boxes outside the image are clipped.)doc");
}

}  // namespace facekeep::bind
