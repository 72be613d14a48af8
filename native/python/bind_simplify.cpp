// facekeep._native: the importance-aware simplifier (LODs).
#include <array>
#include <cmath>
#include <optional>

#include "convert.h"

namespace facekeep::bind {

namespace {
// The result as Python sees it: float64 positions come back as float64, shifted back from the
// frame they were simplified in (their centre at the origin, so float32 keeps their detail)
struct BoundResult : SimplifyResult {
    std::array<double, 3> shift{0.0, 0.0, 0.0};
    bool wide = false;
};
}  // namespace

void bind_simplify(py::module_& m) {
    py::class_<BoundResult>(m, "SimplifyResult", "What simplify() made.")
        .def_property_readonly(
            "triangles",
            [](const BoundResult& r) {
                py::array_t<std::int32_t> out({static_cast<py::ssize_t>(r.triangles.size() / 3), py::ssize_t{3}});
                std::copy(r.triangles.begin(), r.triangles.end(), out.mutable_data());
                return out;
            },
            "int32[T', 3]: the LOD's triangles over the input's vertex indices")
        .def_property_readonly(
            "source",
            [](const BoundResult& r) {
                py::array_t<std::int32_t> out(static_cast<py::ssize_t>(r.source.size()));
                std::copy(r.source.begin(), r.source.end(), out.mutable_data());
                return out;
            },
            "int32[T']: the input triangle each LOD triangle was, before its corners moved")
        .def_property_readonly(
            "positions",
            [](const BoundResult& r) -> py::object {
                const py::ssize_t n = static_cast<py::ssize_t>(r.positions.size() / 3);
                if (r.wide) {
                    py::array_t<double> out({n, py::ssize_t{3}});
                    double* o = out.mutable_data();
                    for (std::size_t i = 0; i < r.positions.size(); ++i)
                        o[i] = static_cast<double>(r.positions[i]) + r.shift[i % 3];
                    return std::move(out);
                }
                py::array_t<float> out({n, py::ssize_t{3}});
                std::copy(r.positions.begin(), r.positions.end(), out.mutable_data());
                return std::move(out);
            },
            "float32[V, 3] (float64 for float64 positions): every input vertex's position in the result (moved "
            "survivors, the rest as given)")
        .def_property_readonly(
            "resample_triangle",
            [](const BoundResult& r) {
                py::array_t<std::int32_t> out(static_cast<py::ssize_t>(r.resample_triangle.size()));
                std::transform(r.resample_triangle.begin(), r.resample_triangle.end(), out.mutable_data(),
                               [](std::uint32_t t) { return t == kNone ? -1 : static_cast<std::int32_t>(t); });
                return out;
            },
            "int32[V]: for a vertex that moved, the input triangle (in its own chart: UV island) nearest its new "
            "position, where its corner data (UVs) should be read; -1: it did not move (or is not in the result)")
        .def_property_readonly(
            "resample_weights",
            [](const BoundResult& r) {
                py::array_t<float> out({static_cast<py::ssize_t>(r.resample_weights.size() / 3), py::ssize_t{3}});
                std::copy(r.resample_weights.begin(), r.resample_weights.end(), out.mutable_data());
                return out;
            },
            "float32[V, 3]: the barycentric weights of that point on resample_triangle's corners")
        .def_property_readonly(
            "distances",
            [](const BoundResult& r) -> py::object {
                if (r.distances.empty()) return py::none();
                py::array_t<float> out(static_cast<py::ssize_t>(r.distances.size()));
                std::copy(r.distances.begin(), r.distances.end(), out.mutable_data());
                return std::move(out);
            },
            "float32[V] with measure_distances (else None): each input vertex's distance to the result's surface, "
            "world units (an upper bound found by a walk over the result; NaN where its part left the result)")
        .def_property_readonly(
            "phases",
            [](const BoundResult& r) {
                const auto& p = r.phases;
                py::dict d;
                d["weld"] = p.weld, d["build"] = p.build, d["collapse"] = p.collapse, d["refit"] = p.refit;
                d["resample"] = p.resample, d["measure"] = p.measure, d["output"] = p.output;
                return d;
            },
            "seconds per phase: weld, build (quadrics, kinds, first prices), collapse, refit, resample, measure, output")
        .def_readonly("collapses", &BoundResult::collapses, "edge collapses made")
        .def_readonly("error", &BoundResult::error,
                      "largest collapse error made: RMS distance of its quadric, world units, before importance")
        .def_readonly("input_triangles", &BoundResult::input_triangles,
                      "input triangles that were not degenerate on welded positions");

    m.def(
        "simplify",
        [](py::object positions, py::object triangles, py::object importance, std::int64_t target_triangles,
           std::optional<double> target_ratio, float target_error, float importance_factor, float weld_tolerance,
           float border_weight, bool keep_positions, int refit_iterations, float refit_reverse_weight,
           float refit_regularization, bool measure_distances) {
            // float64 positions are simplified relative to their bounding box's centre (in float32
            // that far from the origin they would weld or lose their detail) and shifted back
            BoundResult res;
            py::object given = positions;
            {
                py::array a = as_numeric(positions, "positions", "fiu");
                if (a.dtype().kind() == 'f' && a.dtype().itemsize() == 8 && a.ndim() == 2 && a.shape(1) == 3 &&
                    a.shape(0) > 0) {
                    auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
                    const double* q = d.data();
                    const std::size_t n = static_cast<std::size_t>(d.shape(0));
                    std::array<double, 3> lo{HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
                    for (std::size_t i = 0; i < n; ++i)
                        for (int k = 0; k < 3; ++k)
                            if (std::isfinite(q[3 * i + k])) {
                                lo[k] = std::min(lo[k], q[3 * i + k]);
                                hi[k] = std::max(hi[k], q[3 * i + k]);
                            }
                    for (int k = 0; k < 3; ++k) res.shift[k] = lo[k] <= hi[k] ? (lo[k] + hi[k]) / 2 : 0.0;
                    py::array_t<float> shifted({static_cast<py::ssize_t>(n), py::ssize_t{3}});
                    float* o = shifted.mutable_data();
                    for (std::size_t i = 0; i < 3 * n; ++i) o[i] = static_cast<float>(q[i] - res.shift[i % 3]);
                    given = shifted;
                    res.wide = true;
                }
            }
            FloatArray p = float_array(given, "positions", -1, 3);
            std::vector<std::uint32_t> t = index_array(triangles, "triangles");
            const std::size_t v_count = static_cast<std::size_t>(p.shape(0));
            const std::size_t t_count = t.size() / 3;
            FloatArray w;
            if (!importance.is_none()) w = float_array(importance, "importance", p.shape(0), -1);
            SimplifyOptions opt;
            if (target_ratio) {
                if (target_triangles != 0) value_error("give target_triangles or target_ratio, not both");
                const double r = *target_ratio;
                if (!(r >= 0.0 && r <= 1.0)) value_error("target_ratio must be in 0..1, got ", r);
                opt.target_triangles = static_cast<std::size_t>(std::llround(r * static_cast<double>(t_count)));
            } else {
                if (target_triangles < 0) value_error("target_triangles must be >= 0, got ", target_triangles);
                opt.target_triangles = static_cast<std::size_t>(target_triangles);
            }
            opt.target_error = target_error;
            opt.importance_factor = importance_factor;
            opt.weld_tolerance = weld_tolerance;
            opt.border_weight = border_weight;
            opt.keep_positions = keep_positions;
            opt.refit_iterations = refit_iterations;
            opt.refit_reverse_weight = refit_reverse_weight;
            opt.refit_regularization = refit_regularization;
            opt.measure_distances = measure_distances;
            const float* wp = importance.is_none() ? nullptr : w.data();
            py::gil_scoped_release release;
            static_cast<SimplifyResult&>(res) = simplify(p.data(), v_count, t.data(), t_count, wp, opt);
            return res;
        },
        py::arg("positions"), py::arg("triangles"), py::arg("importance") = py::none(),
        py::arg("target_triangles") = 0, py::arg("target_ratio") = py::none(),
        py::arg("target_error") = std::numeric_limits<float>::infinity(), py::arg("importance_factor") = 0.0f,
        py::arg("weld_tolerance") = 1e-6f, py::arg("border_weight") = 20.0f, py::arg("keep_positions") = false,
        py::arg("refit_iterations") = 2, py::arg("refit_reverse_weight") = 0.5f,
        py::arg("refit_regularization") = 0.05f, py::arg("measure_distances") = false,
        R"doc(simplify(positions, triangles, importance=None, target_triangles=0, target_ratio=None,
         target_error=inf, importance_factor=0, weld_tolerance=1e-6, border_weight=20,
         keep_positions=False, refit_iterations=2, refit_reverse_weight=0.5,
         refit_regularization=0.05, measure_distances=False) -> SimplifyResult

Edge collapses by quadric error, cost x (1 + importance_factor x importance): the result's
triangles use a subset of the input's vertices, so everything per vertex survives exactly
(positions may move: result.positions).
positions float32[V, 3] (float64 is simplified relative to its centre and comes back as float64);
triangles int[T, 3]; importance float32[V] in 0..1 (None: all 0). weld_tolerance in [0, 1); one
that welds every triangle onto fewer than three positions is refused (ValueError).
Stops at target_triangles (or round(target_ratio x T)) or before the first collapse whose error
(world units) exceeds target_error, or when no allowed collapse is left. Vertices at one position
(within weld_tolerance x diagonal) are one node: seams between them stay closed and slide only
along themselves, open borders only along the border (held by planes of border_weight), no
triangle flips, no non-manifold edges appear. keep_positions=False lets a collapse of two free
vertices (off open borders) place the survivor where the error is least (result.positions);
True keeps every vertex where it was. After the collapses, refit_iterations rounds of a
least-squares fit move the free survivors so the LOD's surface passes nearer the input's and
back (refit_reverse_weight: the LOD-to-input share; refit_regularization: the pull back to
where the collapses left them); a move that would flip a triangle is undone. measure_distances:
result.distances holds each input vertex's distance to the result's surface.)doc");
}

}  // namespace facekeep::bind
