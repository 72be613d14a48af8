// Conversions shared by the bindings: numpy arguments checked and converted (ValueError
// naming the argument), results turned into numpy arrays, native objects checked alive.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "facekeep/facekeep.h"

namespace facekeep::bind {

namespace py = pybind11;

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

template <typename... Parts>
[[noreturn]] inline void value_error(const Parts&... parts) {
    std::ostringstream out;
    (out << ... << parts);
    throw py::value_error(out.str());
}

inline std::string shape_of(const py::array& a) {
    std::ostringstream out;
    out << "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) out << (i ? ", " : "") << a.shape(i);
    out << (a.ndim() == 1 ? ",)" : ")");
    return out.str();
}

inline py::array as_numeric(py::handle obj, const char* name, const char* kinds) {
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
inline FloatArray float_array(py::handle obj, const char* name, py::ssize_t rows, py::ssize_t cols) {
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

inline std::vector<std::uint32_t> index_array(py::handle obj, const char* name) {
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

inline Vec3 vec3(py::handle obj, const char* name) {
    FloatArray a = float_array(obj, name, 3, -1);
    return {a.data()[0], a.data()[1], a.data()[2]};
}

inline FloatArray per_vertex(py::handle obj, const char* name, const Mesh& mesh) {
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
    const char* type = std::is_same_v<T, Mesh>                ? "Mesh"
                       : std::is_same_v<T, Occluders>         ? "Occluders"
                       : std::is_same_v<T, BlazeFaceDetector> ? "BlazeFace"
                                                              : "FaceDetector";
    const std::string what = std::string(name) == type ? std::string("this ") + type
                                                         : std::string(name) + (type[0] == 'O' ? " (an " : " (a ") + type + ")";
    if (!py::isinstance<T>(obj)) throw py::type_error(std::string(name) + " must be a facekeep " + type);
    auto* inst = reinterpret_cast<py::detail::instance*>(obj.ptr());
    auto vh = inst->get_value_and_holder(py::detail::get_type_info(typeid(T)));
    if (!vh || !vh.holder_constructed() || !vh.value_ptr())
        throw py::type_error(what + " was never constructed: create it with " + type + "(...)");
    return *static_cast<const T*>(vh.value_ptr());
}

inline FloatArray new_floats(std::size_t n) { return FloatArray(static_cast<py::ssize_t>(n)); }

inline py::array_t<float> directions_to_numpy(const std::vector<Vec3>& dirs) {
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

inline PyImage image_view(py::handle obj) {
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

// One value per vertex in, one out: the mesh and the values checked, then
// fn(mesh, in, out) without the GIL; returns the new float32[V].
template <typename Fn>
FloatArray per_vertex_map(py::handle mesh_, py::handle values, const char* name, Fn&& fn) {
    const Mesh& mesh = live<Mesh>(mesh_, "mesh");
    FloatArray in = per_vertex(values, name, mesh);
    FloatArray out = new_floats(mesh.vertex_count());
    const float* i = in.data();
    float* o = out.mutable_data();
    {
        py::gil_scoped_release release;
        fn(mesh, i, o);
    }
    return out;
}

// one binder per stage family, called by module.cpp
void bind_mesh(py::module_& m);
void bind_sampling(py::module_& m);
void bind_detector(py::module_& m);
void bind_scoring(py::module_& m);
void bind_postprocess(py::module_& m);
void bind_simplify(py::module_& m);

}  // namespace facekeep::bind
