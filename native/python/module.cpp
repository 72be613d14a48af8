// facekeep._native: pybind11 bindings of the FaceKeep core.
//
// Every function validates and converts its numpy arguments here (dtype kind,
// ndim, shape; ValueError naming the argument), then releases the GIL around
// the native work. Float arrays become float32 C-contiguous (no copy when they
// already are), index arrays uint32 after a range check.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "facekeep/facekeep.h"

namespace py = pybind11;
using namespace facekeep;

namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

template <typename... Parts>
[[noreturn]] void value_error(const Parts&... parts) {
    std::ostringstream out;
    (out << ... << parts);
    throw py::value_error(out.str());
}

std::string shape_of(const py::array& a) {
    std::ostringstream out;
    out << "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) out << (i ? ", " : "") << a.shape(i);
    out << (a.ndim() == 1 ? ",)" : ")");
    return out.str();
}

py::array as_numeric(py::handle obj, const char* name, const char* kinds) {
    py::array a;
    try {
        a = py::array::ensure(obj);
    } catch (const py::error_already_set&) {
    }
    if (!a) value_error(name, " must be a numpy array (or convertible to one)");
    const char kind = a.dtype().kind();
    if (std::string(kinds).find(kind) == std::string::npos)
        value_error(name, " has dtype ", std::string(py::str(a.dtype())), "; expected ",
                    std::string(kinds) == "fiu" ? "a real number type (float32 preferred)" : "an integer type");
    return a;
}

// A float32 C-contiguous array of shape (rows, cols); rows < 0 means any; cols < 0 means 1-D.
FloatArray float_array(py::handle obj, const char* name, py::ssize_t rows, py::ssize_t cols) {
    py::array a = as_numeric(obj, name, "fiu");
    const bool ok = cols < 0 ? (a.ndim() == 1 && (rows < 0 || a.shape(0) == rows))
                             : (a.ndim() == 2 && a.shape(1) == cols && (rows < 0 || a.shape(0) == rows));
    if (!ok) {
        std::ostringstream want;
        if (cols < 0) want << "(" << (rows < 0 ? std::string("N") : std::to_string(rows)) << ",)";
        else want << "(" << (rows < 0 ? std::string("N") : std::to_string(rows)) << ", " << cols << ")";
        value_error(name, " must have shape ", want.str(), ", got ", shape_of(a));
    }
    return FloatArray::ensure(a);
}

std::vector<std::uint32_t> index_array(py::handle obj, const char* name) {
    py::array a = as_numeric(obj, name, "iu");
    if (a.ndim() != 2 || a.shape(1) != 3) value_error(name, " must have shape (N, 3), got ", shape_of(a));
    auto wide = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
    const std::int64_t* p = wide.data();
    const std::size_t n = static_cast<std::size_t>(wide.size());
    std::vector<std::uint32_t> out(n);
    for (std::size_t i = 0; i < n; ++i) {
        if (p[i] < 0 || p[i] >= std::numeric_limits<std::uint32_t>::max())
            value_error(name, "[", i / 3, ", ", i % 3, "] = ", p[i], " is out of range");
        out[i] = static_cast<std::uint32_t>(p[i]);
    }
    return out;
}

Vec3 vec3(py::handle obj, const char* name) {
    FloatArray a = float_array(obj, name, 3, -1);
    return {a.data()[0], a.data()[1], a.data()[2]};
}

FloatArray per_vertex(py::handle obj, const char* name, const Mesh& mesh) {
    py::array a = as_numeric(obj, name, "fiu");
    if (a.ndim() != 1 || static_cast<std::size_t>(a.shape(0)) != mesh.vertex_count())
        value_error(name, " must have shape (", mesh.vertex_count(), ",) (one value per mesh vertex), got ",
                    shape_of(a));
    return FloatArray::ensure(a);
}

// The object behind a facekeep.Mesh / Occluders / FaceDetector argument. A TypeError
// for anything else and for an instance made with T.__new__(T) and never constructed
// (its C++ object does not exist: using it read freed or foreign memory).
template <typename T>
const T& live(py::handle obj, const char* name) {
    const char* type = std::is_same_v<T, Mesh> ? "Mesh" : std::is_same_v<T, Occluders> ? "Occluders" : "FaceDetector";
    const std::string what = std::string(name) == type ? std::string("this ") + type
                                                         : std::string(name) + (type[0] == 'O' ? " (an " : " (a ") + type + ")";
    if (!py::isinstance<T>(obj)) throw py::type_error(std::string(name) + " must be a facekeep " + type);
    auto* inst = reinterpret_cast<py::detail::instance*>(obj.ptr());
    auto vh = inst->get_value_and_holder(py::detail::get_type_info(typeid(T)));
    if (!vh || !vh.holder_constructed() || !vh.value_ptr())
        throw py::type_error(what + " was never constructed: create it with " + type + "(...)");
    return *static_cast<const T*>(vh.value_ptr());
}

FloatArray new_floats(std::size_t n) { return FloatArray(static_cast<py::ssize_t>(n)); }

py::array_t<float> directions_to_numpy(const std::vector<Vec3>& dirs) {
    py::array_t<float> out({static_cast<py::ssize_t>(dirs.size()), py::ssize_t{3}});
    auto m = out.mutable_unchecked<2>();
    for (std::size_t i = 0; i < dirs.size(); ++i)
        for (int k = 0; k < 3; ++k) m(i, k) = dirs[i][k];
    return out;
}

struct PyImage {
    py::array holder;
    ImageView view;
};

PyImage image_view(py::handle obj) {
    py::array a = as_numeric(obj, "image", "fiu");
    if (a.ndim() != 2 && a.ndim() != 3) value_error("image must be 2-D (gray) or 3-D (H, W, C), got ", shape_of(a));
    const py::ssize_t h = a.shape(0), w = a.shape(1), c = a.ndim() == 3 ? a.shape(2) : 1;
    if (h < 1 || w < 1) value_error("image is empty: shape ", shape_of(a));
    if (c != 1 && c != 3 && c != 4) value_error("image must have 1, 3 or 4 channels, got ", c);
    PyImage img;
    img.view.width = static_cast<int>(w);
    img.view.height = static_cast<int>(h);
    img.view.channels = static_cast<int>(c);
    if (a.dtype().kind() == 'u' && a.itemsize() == 1) {
        img.holder = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(a);
        img.view.type = PixelType::UInt8;
    } else if (a.dtype().kind() == 'f') {
        img.holder = FloatArray::ensure(a);
        img.view.type = PixelType::Float32;
    } else {
        value_error("image has dtype ", std::string(py::str(a.dtype())), "; expected uint8 (0..255) or float (0..1)");
    }
    img.view.data = img.holder.data();
    return img;
}

Confidence confidence_from(const std::string& s) {
    if (s == "neighbors") return Confidence::Neighbors;
    if (s == "level_weight") return Confidence::LevelWeight;
    if (s == "none") return Confidence::None;
    value_error("confidence must be 'neighbors', 'level_weight' or 'none', got '", s, "'");
}

std::vector<float> rotation_list(py::handle obj) {
    if (obj.is_none()) return {};
    FloatArray a = float_array(obj, "rotations", -1, -1);
    return std::vector<float>(a.data(), a.data() + a.size());
}

py::array_t<float> boxes_to_numpy(const std::vector<Box>& boxes) {
    py::array_t<float> out({static_cast<py::ssize_t>(boxes.size()), py::ssize_t{5}});
    auto m = out.mutable_unchecked<2>();
    for (std::size_t i = 0; i < boxes.size(); ++i) {
        m(i, 0) = boxes[i].x;
        m(i, 1) = boxes[i].y;
        m(i, 2) = boxes[i].w;
        m(i, 3) = boxes[i].h;
        m(i, 4) = boxes[i].confidence;
    }
    return out;
}

}  // namespace

PYBIND11_MODULE(_native, m) {
    m.doc() = R"doc(FaceKeep native core.

Finds the face of a humanoid mesh from rendered views and turns it into
per-vertex weights. Arrays are numpy: float arrays float32 (others are
converted), index arrays any integer type. Matrices are 4x4 row-major
(numpy's np.array(blender_matrix)). Bad input raises ValueError naming the
argument.)doc";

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
            "occluded(origin, target) -> bool: does any occluder cut the open segment origin -> target?");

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

    py::class_<FaceDetector>(m, "FaceDetector", R"doc(FaceDetector(cascade_files, scale_factor=1.1, min_neighbors=3, min_size=0, max_size=0, equalize=True, max_side=0, confidence='neighbors', crop=True)

OpenCV cascade face detection (Haar or LBP XML files, all run on every image).
min_size / max_size: box side limits in input pixels (0 = cascade window / none).
max_side: down-sample images whose longer side exceeds it (0 = never); boxes are
scaled back. confidence: 'neighbors' (raw detections merged into the box),
'level_weight' (OpenCV's last-stage weight) or 'none' (1). crop: when the four
corners show one flat background, search only the bounding box of the pixels
that differ from it (renders have a flat world colour). A cascade file that
is missing or does not load raises ValueError naming it.)doc")
        .def(py::init([](std::vector<std::string> files, double scale_factor, int min_neighbors, int min_size,
                         int max_size, bool equalize, int max_side, const std::string& confidence, bool crop) {
                 DetectorOptions o;
                 o.scale_factor = scale_factor;
                 o.min_neighbors = min_neighbors;
                 o.min_size = min_size;
                 o.max_size = max_size;
                 o.equalize = equalize;
                 o.max_side = max_side;
                 o.confidence = confidence_from(confidence);
                 o.crop = crop;
                 py::gil_scoped_release release;
                 return new FaceDetector(files, o);
             }),
             py::arg("cascade_files"), py::arg("scale_factor") = 1.1, py::arg("min_neighbors") = 3,
             py::arg("min_size") = 0, py::arg("max_size") = 0, py::arg("equalize") = true, py::arg("max_side") = 0,
             py::arg("confidence") = "neighbors", py::arg("crop") = true)
        .def_property_readonly("cascade_files", [](py::handle self) { return live<FaceDetector>(self, "FaceDetector").cascade_files(); })
        .def(
            "detect",
            [](py::handle self_, py::object image, py::object rotations) {
                const FaceDetector& self = live<FaceDetector>(self_, "FaceDetector");
                PyImage img = image_view(image);
                std::vector<float> angles = rotation_list(rotations);
                std::vector<Box> boxes;
                {
                    py::gil_scoped_release release;
                    boxes = self.detect(img.view, angles);
                }
                return boxes_to_numpy(boxes);
            },
            py::arg("image"), py::arg("rotations") = py::none(),
            R"doc(detect(image, rotations=None) -> float32[R, 5]

image: uint8 (0..255) or float (0..1), shape (H, W), (H, W, 1), (H, W, 3) RGB
or (H, W, 4) RGBA, top row first (flip Blender's pixels, which start at the
bottom). rotations: extra in-plane angles in degrees to search (0 is always
searched). Rows: x, y, w, h in input pixels (origin top-left, clipped to the
image) and the confidence.)doc")
        .def(
            "detect_details",
            [](py::handle self_, py::object image, py::object rotations) {
                const FaceDetector& self = live<FaceDetector>(self_, "FaceDetector");
                PyImage img = image_view(image);
                std::vector<float> angles = rotation_list(rotations);
                std::vector<Box> boxes;
                {
                    py::gil_scoped_release release;
                    boxes = self.detect(img.view, angles);
                }
                py::array_t<std::int32_t> cascade(static_cast<py::ssize_t>(boxes.size()));
                py::array_t<float> angle(static_cast<py::ssize_t>(boxes.size()));
                for (std::size_t i = 0; i < boxes.size(); ++i) {
                    cascade.mutable_data()[i] = boxes[i].cascade;
                    angle.mutable_data()[i] = boxes[i].angle;
                }
                py::dict out;
                out["boxes"] = boxes_to_numpy(boxes);
                out["cascade"] = cascade;
                out["angle"] = angle;
                return out;
            },
            py::arg("image"), py::arg("rotations") = py::none(),
            "detect_details(image, rotations=None) -> dict(boxes=float32[R, 5], cascade=int32[R], angle=float32[R]):\n"
            "as detect(), plus which cascade (index into cascade_files) and rotation found each box.");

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

    auto morph = [&m](const char* name, void (*fn)(const Mesh&, const float*, float*, int), const char* doc) {
        m.def(
            name,
            [fn](py::handle mesh_, py::object scores, int iterations) {
                const Mesh& mesh = live<Mesh>(mesh_, "mesh");
                FloatArray s = per_vertex(scores, "scores", mesh);
                FloatArray out = new_floats(mesh.vertex_count());
                float* o = out.mutable_data();
                {
                    py::gil_scoped_release release;
                    fn(mesh, s.data(), o, iterations);
                }
                return out;
            },
            py::arg("mesh"), py::arg("scores"), py::arg("iterations") = 1, doc);
    };
    morph("dilate", &dilate,
          "dilate(mesh, scores, iterations=1) -> float32[V]\n\nThesis §3.6.1: every zero vertex with non-zero "
          "neighbours gets the mean of its initially non-zero neighbours, per iteration (on welded nodes).");
    morph("erode", &erode,
          "erode(mesh, scores, iterations=1) -> float32[V]\n\nThesis §3.6.1: every non-zero vertex with at least "
          "one initially zero neighbour becomes 0, per iteration (on welded nodes).");
    morph("close", &facekeep::close,
          "close(mesh, scores, iterations=1) -> float32[V]\n\nThesis §3.6.1: dilate `iterations` times, then "
          "erode `iterations` times.");

    m.def(
        "label_groups",
        [](py::handle mesh_, py::object scores) {
                const Mesh& mesh = live<Mesh>(mesh_, "mesh");
            FloatArray s = per_vertex(scores, "scores", mesh);
            py::array_t<std::int32_t> labels(static_cast<py::ssize_t>(mesh.vertex_count()));
            std::int32_t* l = labels.mutable_data();
            {
                py::gil_scoped_release release;
                label_groups(mesh, s.data(), l);
            }
            return labels;
        },
        py::arg("mesh"), py::arg("scores"),
        "label_groups(mesh, scores) -> int32[V]\n\n0 where the score is 0, else 1..G by connected component of the "
        "non-zero (welded) vertices, numbered by each group's lowest vertex.");

    m.def(
        "filter_groups",
        [](py::handle mesh_, py::object scores, py::object up, float keep_distance) {
                const Mesh& mesh = live<Mesh>(mesh_, "mesh");
            FloatArray s = per_vertex(scores, "scores", mesh);
            Vec3 u = vec3(up, "up");
            FloatArray out = new_floats(mesh.vertex_count());
            float* o = out.mutable_data();
            FilterInfo info;
            {
                py::gil_scoped_release release;
                info = filter_groups(mesh, s.data(), u, keep_distance, o);
            }
            py::list groups;
            for (const GroupInfo& g : info.groups) {
                py::dict d;
                d["vertex_count"] = g.vertex_count;
                d["max_score"] = g.max_score;
                d["mean"] = py::make_tuple(g.mean[0], g.mean[1], g.mean[2]);
                d["height_bias"] = g.height_bias;
                d["biased_score"] = g.biased_score;
                groups.append(d);
            }
            py::array_t<std::int32_t> labels(static_cast<py::ssize_t>(info.labels.size()));
            std::copy(info.labels.begin(), info.labels.end(), labels.mutable_data());
            py::dict d;
            d["dominant_group"] = info.dominant_group;
            d["biased_max_score"] = info.biased_max_score;
            d["group_count"] = info.group_count;
            d["kept_groups"] = info.kept_groups;
            d["model_height"] = info.model_height;
            d["groups"] = groups;
            d["labels"] = labels;
            return py::make_tuple(out, d);
        },
        py::arg("mesh"), py::arg("scores"), py::arg("up") = py::make_tuple(0.0f, 0.0f, 1.0f),
        py::arg("keep_distance") = 0.1f,
        R"doc(filter_groups(mesh, scores, up=(0, 0, 1), keep_distance=0.1) -> (float32[V], dict)

Thesis §3.6.3: each group's maximum score times its height bias (mean position
along up, 1 at the model's bottom .. 2 at its top); the largest biased maximum
dominates; groups whose mean lies within keep_distance x model height of the
dominant group's mean are kept, the rest zeroed. The dict holds dominant_group
(1-based label, 0 if none), biased_max_score, group_count, kept_groups,
model_height, groups (per-group vertex_count, max_score, mean, height_bias,
biased_score) and labels (int32[V]).)doc");

    m.def(
        "decimation_weights",
        [](py::object scores, float importance) {
            FloatArray s = float_array(scores, "scores", -1, -1);
            FloatArray out = new_floats(static_cast<std::size_t>(s.size()));
            float* o = out.mutable_data();
            py::gil_scoped_release release;
            decimation_weights(s.data(), static_cast<std::size_t>(s.size()), importance, o);
            return out;
        },
        py::arg("scores"), py::arg("importance") = 1.0f,
        "decimation_weights(scores, importance=1.0) -> float32[N]\n\nThesis §3.6.4, Simplygon's convention: "
        "1 + importance * d / d_max (above 1 = preserve more); all 1 when every score is 0.");
    m.def(
        "importance_weights",
        [](py::object scores) {
            FloatArray s = float_array(scores, "scores", -1, -1);
            FloatArray out = new_floats(static_cast<std::size_t>(s.size()));
            float* o = out.mutable_data();
            py::gil_scoped_release release;
            importance_weights(s.data(), static_cast<std::size_t>(s.size()), o);
            return out;
        },
        py::arg("scores"),
        "importance_weights(scores) -> float32[N]\n\nd / d_max in [0, 1] (all 0 when every score is 0), for "
        "Blender vertex groups.");
    m.def(
        "geodesic_dilate",
        [](py::handle mesh_, py::object values, float radius) {
                const Mesh& mesh = live<Mesh>(mesh_, "mesh");
            FloatArray s = per_vertex(values, "values", mesh);
            FloatArray out = new_floats(mesh.vertex_count());
            float* o = out.mutable_data();
            py::gil_scoped_release release;
            geodesic_dilate(mesh, s.data(), o, radius);
            return out;
        },
        py::arg("mesh"), py::arg("values"), py::arg("radius"),
        "geodesic_dilate(mesh, values, radius) -> float32[V]\n\nEvery vertex gets max over u of value(u) - "
        "geodesic(u, v) / radius (never below its own value or 0): a linear falloff of width `radius` (world "
        "units) along the welded mesh edges, the same on coarse and dense meshes. Values above 1 count as 1.");
    m.def(
        "smooth",
        [](py::handle mesh_, py::object values, int iterations, float factor) {
                const Mesh& mesh = live<Mesh>(mesh_, "mesh");
            FloatArray s = per_vertex(values, "values", mesh);
            FloatArray out = new_floats(mesh.vertex_count());
            float* o = out.mutable_data();
            py::gil_scoped_release release;
            smooth(mesh, s.data(), o, iterations, factor);
            return out;
        },
        py::arg("mesh"), py::arg("values"), py::arg("iterations") = 1, py::arg("factor") = 0.5f,
        "smooth(mesh, values, iterations=1, factor=0.5) -> float32[V]\n\nLaplacian smoothing on the welded "
        "one-ring: value <- (1 - factor) * value + factor * mean(neighbours), per iteration.");
}
