// View sampling: latitude/longitude grid and geodesic octahedron levels.
//
// Based on: Henriksson 2015, §3.2 (fixed and dynamic sampling of camera
// directions). Data flow: up -> orthonormal frame -> directions in that frame.
// The geosphere keeps a triangle list and an edge -> midpoint map per level so
// every level returns exactly the vertices new to it.
#include "facekeep/sampling.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "check.h"

namespace facekeep {
namespace {

constexpr double kPi = 3.14159265358979323846;

using D3 = glm::dvec3;  // directions are built in double, returned as float

D3 normalized(D3 a) { return glm::normalize(a); }
Vec3 to_vec(D3 a) { return {static_cast<float>(a.x), static_cast<float>(a.y), static_cast<float>(a.z)}; }
D3 from_vec(const Vec3& v) { return {v[0], v[1], v[2]}; }

}  // namespace

std::array<Vec3, 3> frame_from_up(const Vec3& up) {
    D3 u = from_vec(up);
    double len2 = dot(u, u);
    if (!std::isfinite(len2) || len2 <= 0.0)
        detail::fail("up must be a finite, non-zero vector, got (", up[0], ", ", up[1], ", ", up[2], ")");
    u = normalized(u);
    D3 front{0.0, -1.0, 0.0};
    if (std::fabs(u.y) > 0.999) front = {0.0, 0.0, 1.0};
    front = normalized(front + (-dot(front, u)) * u);
    D3 side = cross(u, front);
    return {to_vec(front), to_vec(side), to_vec(u)};
}

std::vector<Vec3> latlong_directions(int n_long, int n_lat, const Vec3& up) {
    constexpr int kMaxSteps = 1000;  // 1000 x 1000 directions: far more than any view plan renders
    if (n_long < 1 || n_long > kMaxSteps) detail::fail("n_long must be in 1..", kMaxSteps, ", got ", n_long);
    if (n_lat < 1 || n_lat > kMaxSteps) detail::fail("n_lat must be in 1..", kMaxSteps, ", got ", n_lat);
    auto f = frame_from_up(up);
    D3 front = from_vec(f[0]), side = from_vec(f[1]), u = from_vec(f[2]);
    std::vector<Vec3> out;
    out.reserve(static_cast<std::size_t>(n_long) * n_lat);
    for (int j = 1; j <= n_lat; ++j) {
        double lat = n_lat == 1 ? 0.0 : (j * 180.0 / (n_lat + 1) - 90.0) * kPi / 180.0;
        for (int i = 0; i < n_long; ++i) {
            double lon = i * 2.0 * kPi / n_long;
            D3 d = std::cos(lat) * (std::cos(lon) * front + std::sin(lon) * side) + std::sin(lat) * u;
            out.push_back(to_vec(normalized(d)));
        }
    }
    return out;
}

std::vector<Vec3> geosphere_directions(int level, const Vec3& up) {
    if (level < 0 || level > 8) detail::fail("level must be in 0..8, got ", level);
    auto f = frame_from_up(up);
    D3 fr = from_vec(f[0]), sd = from_vec(f[1]), u = from_vec(f[2]);
    std::vector<D3> verts = {fr, sd, -1.0 * fr, -1.0 * sd, u, -1.0 * u};
    // the 8 faces of the octahedron, counter-clockwise seen from outside
    std::vector<std::array<int, 3>> faces = {{0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4},
                                             {1, 0, 5}, {2, 1, 5}, {3, 2, 5}, {0, 3, 5}};
    std::size_t first_new = 0;
    for (int k = 1; k <= level; ++k) {
        first_new = verts.size();
        std::map<std::pair<int, int>, int> midpoint;
        auto mid = [&](int a, int b) {
            auto key = std::minmax(a, b);
            auto it = midpoint.find(key);
            if (it != midpoint.end()) return it->second;
            verts.push_back(normalized(verts[a] + verts[b]));
            int id = static_cast<int>(verts.size()) - 1;
            midpoint.emplace(key, id);
            return id;
        };
        std::vector<std::array<int, 3>> next;
        next.reserve(faces.size() * 4);
        for (const auto& t : faces) {
            int ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
            next.push_back({t[0], ab, ca});
            next.push_back({ab, t[1], bc});
            next.push_back({ca, bc, t[2]});
            next.push_back({ab, bc, ca});
        }
        faces = std::move(next);
    }
    std::vector<Vec3> out;
    for (std::size_t i = first_new; i < verts.size(); ++i) out.push_back(to_vec(verts[i]));
    return out;
}

}  // namespace facekeep
