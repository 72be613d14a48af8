// facekeep._native: pybind11 bindings of the FaceKeep core, one file per stage family
// (bind_*.cpp, sharing the conversions of convert.h).
//
// Every function validates and converts its numpy arguments (dtype kind, ndim, shape;
// ValueError naming the argument), then releases the GIL around the native work. Float
// arrays become float32 C-contiguous (no copy when they already are), index arrays
// uint32 after a range check.
#include "convert.h"

#ifndef FACEKEEP_VERSION
#define FACEKEEP_VERSION "unknown"
#endif
#ifndef FACEKEEP_NATIVE_API
#define FACEKEEP_NATIVE_API 0
#endif

PYBIND11_MODULE(_native, m) {
    using namespace facekeep::bind;
    m.doc() = R"doc(FaceKeep native core.

Finds the face of a humanoid mesh from rendered views and turns it into
per-vertex weights. Arrays are numpy: float arrays float32 (others are
converted), index arrays any integer type. Matrices are 4x4 row-major
(numpy's np.array(blender_matrix)). Bad input raises ValueError naming the
argument.)doc";

    // the add-on refuses a module whose API differs from its own (a stale build in the tree)
    m.attr("__version__") = FACEKEEP_VERSION;
    m.attr("api") = FACEKEEP_NATIVE_API;
    bind_mesh(m);
    bind_sampling(m);
    bind_detector(m);
    bind_scoring(m);
    bind_postprocess(m);
    bind_simplify(m);
}
