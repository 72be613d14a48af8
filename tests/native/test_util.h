// Small meshes and cameras shared by the native tests.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace facekeep::test {

struct TriMesh {
    std::vector<float> positions;
    std::vector<std::uint32_t> triangles;
    std::size_t vertex_count() const { return positions.size() / 3; }
    std::size_t triangle_count() const { return triangles.size() / 3; }
};

// A (nx+1) x (ny+1) grid of vertices on the plane z, spanning [x0, x1] x [y0, y1],
// vertex (i, j) at index j * (nx + 1) + i, two triangles per cell.
inline TriMesh grid(int nx, int ny, float x0, float x1, float y0, float y1, float z) {
    TriMesh m;
    for (int j = 0; j <= ny; ++j)
        for (int i = 0; i <= nx; ++i) {
            m.positions.push_back(x0 + (x1 - x0) * static_cast<float>(i) / static_cast<float>(nx));
            m.positions.push_back(y0 + (y1 - y0) * static_cast<float>(j) / static_cast<float>(ny));
            m.positions.push_back(z);
        }
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            std::uint32_t a = static_cast<std::uint32_t>(j * (nx + 1) + i), b = a + 1,
                          c = a + static_cast<std::uint32_t>(nx + 1), d = c + 1;
            m.triangles.insert(m.triangles.end(), {a, b, d, a, d, c});
        }
    return m;
}

inline void append(TriMesh& into, const TriMesh& other) {
    const auto base = static_cast<std::uint32_t>(into.vertex_count());
    into.positions.insert(into.positions.end(), other.positions.begin(), other.positions.end());
    for (auto t : other.triangles) into.triangles.push_back(t + base);
}

using Mat4 = std::array<float, 16>;  // row-major

// Camera at (0, 0, eye_z) looking down -Z with +Y up: world -> camera.
inline Mat4 look_down_z(float eye_z) { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -eye_z, 0, 0, 0, 1}; }

// OpenGL orthographic projection of the box [-h, h]^2 between near and far.
inline Mat4 ortho(float h, float n, float f) {
    return {1 / h, 0, 0, 0, 0, 1 / h, 0, 0, 0, 0, -2 / (f - n), -(f + n) / (f - n), 0, 0, 0, 1};
}

// OpenGL perspective projection with focal factor t (= 1 / tan(fov / 2)), square aspect.
inline Mat4 perspective(float t, float n, float f) {
    return {t, 0, 0, 0, 0, t, 0, 0, 0, 0, -(f + n) / (f - n), -2 * f * n / (f - n), 0, 0, -1, 0};
}

}  // namespace facekeep::test
