// Boundary checks shared by the stages: data-dependent problems become
// std::invalid_argument with a message that names the argument and the value.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace facekeep::detail {

template <typename... Parts>
[[noreturn]] void fail(const Parts&... parts) {
    std::ostringstream out;
    (out << ... << parts);
    throw std::invalid_argument(out.str());
}

// First non-finite entry of values[0..n), or n when all are finite.
inline std::size_t first_non_finite(const float* values, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i)
        if (!std::isfinite(values[i])) return i;
    return n;
}

inline void require_finite(const char* name, const float* values, std::size_t n, std::size_t row_width) {
    std::size_t bad = first_non_finite(values, n);
    if (bad != n)
        fail(name, " holds a non-finite value (", values[bad], ") at row ", bad / row_width, ", column ",
             bad % row_width);
}

// An option within its range (NaN never is): lo <= value <= hi, or lo < value with open_low,
// value < hi with open_high; else "NAME must be in RANGE, got VALUE" (RANGE as the caller
// writes it for a person: "0..1e6", "(0, 1e6]", "[0, 1) (a share of ...)").
template <typename T>
void require_in(const char* name, T value, T lo, T hi, const char* range, bool open_low = false,
                bool open_high = false) {
    const bool above = open_low ? value > lo : value >= lo;
    const bool below = open_high ? value < hi : value <= hi;
    if (!(above && below)) fail(name, " must be in ", range, ", got ", value);
}

// Coordinates are at most this large in magnitude: squares and sums of them stay finite in
// float (3.4e38), a ray between two such points is one Embree accepts (it aborts on ray
// origins or directions above 1.8e18), and a character at 1e17 units is no character.
constexpr float kMaxCoordinate = 1e17f;

inline void require_coordinates(const char* name, const float* values, std::size_t n) {
    require_finite(name, values, n, 3);
    for (std::size_t i = 0; i < n; ++i)
        if (std::fabs(values[i]) > kMaxCoordinate)
            fail(name, "[", i / 3, ", ", i % 3, "] = ", values[i], " is outside the allowed range -1e17..1e17");
}

inline void require_non_negative(const char* name, const float* values, std::size_t n) {
    require_finite(name, values, n, 1);
    for (std::size_t i = 0; i < n; ++i)
        if (values[i] < 0.0f) fail(name, "[", i, "] = ", values[i], " is negative; scores must be finite and >= 0");
}

// Every triangle corner indexes one of vertex_count vertices (which 32-bit indices can address).
inline void require_triangles(const std::uint32_t* triangles, std::size_t triangle_count, std::size_t vertex_count) {
    if (vertex_count >= std::numeric_limits<std::uint32_t>::max())
        fail("positions has ", vertex_count, " rows, more than 32-bit indices can address");
    for (std::size_t i = 0; i < 3 * triangle_count; ++i)
        if (triangles[i] >= vertex_count)
            fail("triangles[", i / 3, ", ", i % 3, "] = ", triangles[i], " is out of range for ", vertex_count,
                 " vertices");
}

// Iteration counts of the per-vertex stages: every stage costs O(V) per iteration.
constexpr int kMaxIterations = 1000;

inline void require_iterations(int iterations) {
    if (iterations < 0 || iterations > kMaxIterations)
        fail("iterations must be in 0..", kMaxIterations, ", got ", iterations);
}

}  // namespace facekeep::detail
