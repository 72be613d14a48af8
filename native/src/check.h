// Boundary checks shared by the stages: data-dependent problems become
// std::invalid_argument with a message that names the argument and the value.
#pragma once

#include <cmath>
#include <cstddef>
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

}  // namespace facekeep::detail
