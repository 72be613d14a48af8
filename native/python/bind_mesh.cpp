// facekeep._native: Mesh (connectivity on welded positions) and Occluders (the Embree scene).
#include "convert.h"

namespace facekeep::bind {

void bind_mesh(py::module_& m) {
    py::class_<Mesh>(m, "Mesh", R"doc(Mesh(positions, triangles, weld_tolerance=1e-6)

A character mesh with one-ring connectivity for the per-vertex stages.

positions: float32[V, 3], world units, finite, V >= 1.
triangles: int[T, 3] indices into positions (T may be 0).
weld_tolerance: vertices closer than weld_tolerance x bounding-box diagonal are
    one node for connectivity (UV seams, hard edges and unwelded game meshes do
    not cut regions apart); 0 joins only identical positions. Scores and weights
    stay per original vertex.)doc")
        .def(py::init([](py::object positions, py::object triangles, float weld_tolerance) {
                 FloatArray p = float_array(positions, "positions", -1, 3);
                 std::vector<std::uint32_t> t = index_array(triangles, "triangles");
                 py::gil_scoped_release release;
                 return new Mesh(p.data(), static_cast<std::size_t>(p.shape(0)), t.data(), t.size() / 3,
                                 weld_tolerance);
             }),
             py::arg("positions"), py::arg("triangles"), py::arg("weld_tolerance") = 1e-6f)
        .def_property_readonly("vertex_count", [](py::handle self) { return live<Mesh>(self, "Mesh").vertex_count(); }, "Number of original vertices V.")
        .def_property_readonly("triangle_count", [](py::handle self) { return live<Mesh>(self, "Mesh").triangle_count(); }, "Number of triangles T as given.")
        .def_property_readonly("valid_triangle_count", &Mesh::valid_triangle_count,
                               "Triangles whose corners weld onto 3 distinct nodes (the rest are skipped).")
        .def_property_readonly("node_count", [](py::handle self) { return live<Mesh>(self, "Mesh").node_count(); }, "Number of welded nodes (<= vertex_count).")
        .def_property_readonly("diagonal", [](py::handle self) { return live<Mesh>(self, "Mesh").diagonal(); }, "Length of the bounding-box diagonal.")
        .def_property_readonly(
            "weld_map",
            [](py::handle self_) {
                const Mesh& self = live<Mesh>(self_, "Mesh");
                const auto& map = self.vertex_node();
                py::array_t<std::int32_t> out(static_cast<py::ssize_t>(map.size()));
                std::copy(map.begin(), map.end(), out.mutable_data());
                return out;
            },
            "int32[V]: the welded node of every vertex (nodes numbered by their lowest vertex).")
        .def(
            "neighbors",
            [](py::handle self_, py::ssize_t v) {
                const Mesh& self = live<Mesh>(self_, "Mesh");
                if (v < 0 || static_cast<std::size_t>(v) >= self.vertex_count())
                    throw py::index_error("vertex " + std::to_string(v) + " is out of range for " +
                                          std::to_string(self.vertex_count()) + " vertices");
                auto n = self.neighbors(static_cast<std::size_t>(v));
                py::array_t<std::int32_t> out(static_cast<py::ssize_t>(n.size()));
                std::copy(n.begin(), n.end(), out.mutable_data());
                return out;
            },
            py::arg("v"),
            "neighbors(v) -> int32[K]: the one-ring of vertex v through triangle edges, welded: each\n"
            "neighbouring position is given once, as its lowest vertex index; v's own seam twins are not listed.")
        .def(
            "bounds",
            [](py::handle self_) {
                const Mesh& self = live<Mesh>(self_, "Mesh");
                auto b = self.bounds();
                py::array_t<float> out({py::ssize_t{2}, py::ssize_t{3}});
                std::copy(b.begin(), b.end(), out.mutable_data());
                return out;
            },
            "bounds() -> float32[2, 3]: [[min x, min y, min z], [max x, max y, max z]].")
        .def("component_count", [](py::handle self_) {
                const Mesh& self = live<Mesh>(self_, "Mesh");
                py::gil_scoped_release release;
                return self.component_count();
            },
             "Connected components of the welded mesh (isolated vertices count as one each).")
        .def("component_labels", [](py::handle self_) {
                const Mesh& self = live<Mesh>(self_, "Mesh");
                std::vector<std::uint32_t> labels;
                {
                    py::gil_scoped_release release;
                    labels = self.component_labels();
                }
                py::array_t<std::int32_t> out(static_cast<py::ssize_t>(labels.size()));
                std::copy(labels.begin(), labels.end(), out.mutable_data());
                return out;
            },
             "component_labels() -> int32[V]: the connected component of every vertex of the welded\n"
             "mesh, numbered 0.. in the order of each component's lowest vertex.")
        .def("__repr__", [](py::handle self_) {
            const Mesh& self = live<Mesh>(self_, "Mesh");
            return "<facekeep.Mesh " + std::to_string(self.vertex_count()) + " vertices, " +
                   std::to_string(self.triangle_count()) + " triangles, " + std::to_string(self.node_count()) +
                   " welded nodes>";
        });

    py::class_<Occluders>(m, "Occluders", R"doc(Occluders(positions, triangles)

An Embree scene of every rendered surface (character, hair, clothes) for the
exact visibility test of score_view. positions: float32[P, 3]; triangles:
int[Q, 3], Q >= 1. Also Occluders(mesh) to use a Mesh's own triangles.)doc")
        .def(py::init([](py::object positions, py::object triangles) {
                 FloatArray p = float_array(positions, "positions", -1, 3);
                 std::vector<std::uint32_t> t = index_array(triangles, "triangles");
                 py::gil_scoped_release release;
                 return new Occluders(p.data(), static_cast<std::size_t>(p.shape(0)), t.data(), t.size() / 3);
             }),
             py::arg("positions"), py::arg("triangles"))
        .def(py::init([](py::handle mesh_) {
                 const Mesh& mesh = live<Mesh>(mesh_, "mesh");
                 py::gil_scoped_release release;
                 return new Occluders(mesh.positions().data(), mesh.vertex_count(), mesh.triangles().data(),
                                      mesh.triangle_count());
             }),
             py::arg("mesh"))
        .def_property_readonly("vertex_count", [](py::handle self) { return live<Occluders>(self, "Occluders").vertex_count(); })
        .def_property_readonly("triangle_count", [](py::handle self) { return live<Occluders>(self, "Occluders").triangle_count(); })
        .def(
            "occluded",
            [](py::handle self_, py::object origin, py::object target) {
                const Occluders& self = live<Occluders>(self_, "Occluders");
                Vec3 o = vec3(origin, "origin"), t = vec3(target, "target");
                for (int k = 0; k < 3; ++k)  // Embree aborts on rays it cannot represent
                    if (!(std::fabs(o[k]) <= 1e17f && std::fabs(t[k]) <= 1e17f))
                        value_error("origin and target must be finite points within -1e17..1e17, got (", o[0], ", ",
                                    o[1], ", ", o[2], ") and (", t[0], ", ", t[1], ", ", t[2], ")");
                float d[3] = {t[0] - o[0], t[1] - o[1], t[2] - o[2]};
                return self.occluded(o.data(), d, 0.0f, 1.0f);
            },
            py::arg("origin"), py::arg("target"),
            "occluded(origin, target) -> bool: does any occluder cut the open segment origin -> target?")
        .def(
            "intersect",
            [](py::handle self_, py::object origins, py::object directions) {
                const Occluders& self = live<Occluders>(self_, "Occluders");
                FloatArray o = float_array(origins, "origins", -1, 3);
                FloatArray d = float_array(directions, "directions", o.shape(0), 3);
                const std::size_t n = static_cast<std::size_t>(o.shape(0));
                for (std::size_t k = 0; k < 3 * n; ++k)
                    if (!(std::fabs(o.data()[k]) <= 1e17f && std::fabs(d.data()[k]) <= 1e17f))
                        value_error("origins and directions must be finite and within -1e17..1e17");
                py::array_t<float> t(static_cast<py::ssize_t>(n));
                py::array_t<std::int32_t> tri(static_cast<py::ssize_t>(n));
                float* tp = t.mutable_data();
                std::int32_t* trp = tri.mutable_data();
                {
                    py::gil_scoped_release release;
                    self.intersect(n, o.data(), d.data(), tp, trp);
                }
                return py::make_tuple(t, tri);
            },
            py::arg("origins"), py::arg("directions"),
            "intersect(origins[N, 3], directions[N, 3]) -> (t float32[N], triangle int32[N]): the first hit\n"
            "along origin + t * direction (t > 0), inf and -1 where the ray hits nothing.");
}

}  // namespace facekeep::bind
