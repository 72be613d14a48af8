// A closed UV sphere of radius about 1, for the benchmarks and the simplifier's tests (one
// construction, so their spheres are alike): `seg` segments around, `rings` rings from pole to
// pole (the poles shared), each vertex at radius radius() (1, or a seeded noise), bottom cap,
// bands (each quad as a, b, d / a, d, c), top cap.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace facekeep::bench {

template <class Radius>
void uv_sphere(int seg, int rings, Radius&& radius, std::vector<float>& positions, std::vector<std::uint32_t>& triangles) {
    positions.clear();
    triangles.clear();
    auto push = [&](double x, double y, double z) {
        const double r = radius();
        positions.push_back(float(r * x));  // (one by one: GCC 12 warns falsely on an insert into an empty vector)
        positions.push_back(float(r * y));
        positions.push_back(float(r * z));
    };
    push(0, 0, -1);
    for (int i = 1; i < rings; ++i) {
        const double th = M_PI * i / rings - M_PI / 2;
        for (int j = 0; j < seg; ++j) {
            const double ph = 2 * M_PI * j / seg;
            push(std::cos(th) * std::cos(ph), std::cos(th) * std::sin(ph), std::sin(th));
        }
    }
    push(0, 0, 1);
    const auto top = static_cast<std::uint32_t>(positions.size() / 3 - 1);
    auto ring = [&](int i, int j) { return static_cast<std::uint32_t>(1 + i * seg + (j % seg)); };
    for (int j = 0; j < seg; ++j) triangles.insert(triangles.end(), {0u, ring(0, j + 1), ring(0, j)});
    for (int i = 0; i + 2 < rings; ++i)
        for (int j = 0; j < seg; ++j) {
            const std::uint32_t a = ring(i, j), b = ring(i, j + 1), c = ring(i + 1, j), d = ring(i + 1, j + 1);
            triangles.insert(triangles.end(), {a, b, d, a, d, c});
        }
    for (int j = 0; j < seg; ++j) triangles.insert(triangles.end(), {top, ring(rings - 2, j), ring(rings - 2, j + 1)});
}

}  // namespace facekeep::bench
