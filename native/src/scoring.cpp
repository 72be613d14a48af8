// Radial scoring of projected vertices with an exact visibility test.
//
// Based on: Henriksson 2015 §3.5 (vertices inside the circle inscribed in a
// detection box gain 1 - d/r; visibility by an offset depth test), with the
// depth map replaced by Embree occlusion rays against every rendered surface.
// Data flow: boxes -> clipped circles; every vertex -> clip space -> pixel ->
// gain; vertices with gain -> rays from the camera (packets) -> visible ones
// accumulate.
#include "facekeep/scoring.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "check.h"

namespace facekeep {
namespace {

struct Circle {
    float cx, cy, r, weight;
};

// Row-major 4x4 inverse in double (GLM); false when the matrix is singular. The test is
// scale-free: the inverse must reproduce the identity, which holds for a camera 1 km from the
// origin as for one at 1 mm (a determinant threshold depends on the translation's units).
bool invert4(const float m[16], double out[16]) {
    glm::dmat4 a;  // GLM is column-major: a[column][row]
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) a[c][r] = m[4 * r + c];
    const double det = glm::determinant(a);
    if (!std::isfinite(det) || det == 0.0) return false;
    const glm::dmat4 inv = glm::inverse(a);
    const glm::dmat4 id = a * inv;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) {
            if (!std::isfinite(inv[c][r]) || std::fabs(id[c][r] - (r == c ? 1.0 : 0.0)) > 1e-6) return false;
            out[4 * r + c] = inv[c][r];
        }
    return true;
}

void check_arguments(const Mesh& mesh, const float view[16], const float projection[16], int width, int height,
                     const float* rects, std::size_t rect_count, int rect_columns, const float* scores,
                     float depth_tolerance) {
    using detail::fail;
    detail::require_finite("view", view, 16, 4);
    detail::require_finite("projection", projection, 16, 4);
    if (width < 1 || height < 1) fail("width and height must be >= 1 pixel, got ", width, "x", height);
    if (rect_columns != 4 && rect_columns != 5) fail("rects must have 4 or 5 columns, got ", rect_columns);
    detail::require_finite("rects", rects, rect_count * rect_columns, rect_columns);
    if (std::isnan(depth_tolerance)) fail("depth_tolerance is NaN");
    // the scores are accumulated in place: a NaN (or inf) there would spread through every stage after
    detail::require_finite("scores", scores, mesh.vertex_count(), 1);
}

struct Camera {
    const float* view;    // world -> camera, row-major
    double view_inv[16];  // camera -> world
    bool ortho;
    double position[3];   // perspective: where every ray starts
};

Camera camera_from(const float view[16], const float projection[16]) {
    using detail::fail;
    Camera cam{view, {}, projection[12] == 0.0f && projection[13] == 0.0f && projection[14] == 0.0f, {}};
    double proj_inv[16];
    if (!invert4(view, cam.view_inv)) fail("view is singular: it must be an invertible world -> camera matrix");
    if (!invert4(projection, proj_inv)) fail("projection is singular");
    for (int a = 0; a < 3; ++a) cam.position[a] = cam.view_inv[4 * a + 3] / cam.view_inv[15];
    for (double c : cam.position)  // rays start there (or on the camera plane): Embree needs them representable
        if (!(std::fabs(c) <= 1e17))
            fail("view puts the camera at (", cam.position[0], ", ", cam.position[1], ", ", cam.position[2],
                 "), outside -1e17..1e17");
    return cam;
}

// boxes -> circles inscribed in the boxes clipped to the image (empty boxes and weights <= 0 dropped)
std::vector<Circle> inscribed_circles(const float* rects, std::size_t rect_count, int rect_columns, int width,
                                      int height) {
    std::vector<Circle> circles;
    for (std::size_t i = 0; i < rect_count; ++i) {
        const float* r = rects + i * rect_columns;
        float weight = rect_columns == 5 ? r[4] : 1.0f;
        float x0 = std::max(0.0f, r[0]), y0 = std::max(0.0f, r[1]);
        float x1 = std::min<float>(static_cast<float>(width), r[0] + r[2]);
        float y1 = std::min<float>(static_cast<float>(height), r[1] + r[3]);
        if (x1 <= x0 || y1 <= y0 || weight <= 0.0f) continue;
        circles.push_back({0.5f * (x0 + x1), 0.5f * (y0 + y1), 0.5f * std::min(x1 - x0, y1 - y0), weight});
    }
    return circles;
}

// every vertex -> clip space -> pixel -> the summed radial gain of the circles it falls in
std::vector<float> projected_gains(const Mesh& mesh, const float view[16], const float projection[16], int width,
                                   int height, const std::vector<Circle>& circles) {
    const float* p = mesh.positions().data();
    const float fw = static_cast<float>(width), fh = static_cast<float>(height);
    std::vector<float> gain(mesh.vertex_count(), 0.0f);
    const long long nn = static_cast<long long>(mesh.vertex_count());
#pragma omp parallel for schedule(static)
    for (long long v = 0; v < nn; ++v) {
        const float x = p[3 * v], y = p[3 * v + 1], z = p[3 * v + 2];
        float c[4];
        for (int k = 0; k < 4; ++k) c[k] = view[4 * k] * x + view[4 * k + 1] * y + view[4 * k + 2] * z + view[4 * k + 3];
        float q[4];
        for (int k = 0; k < 4; ++k)
            q[k] = projection[4 * k] * c[0] + projection[4 * k + 1] * c[1] + projection[4 * k + 2] * c[2] +
                   projection[4 * k + 3] * c[3];
        if (!(q[3] > 0.0f)) continue;
        const float nz = q[2] / q[3];
        if (nz < -1.0f || nz > 1.0f) continue;
        const float px = (q[0] / q[3] + 1.0f) * 0.5f * fw, py = (1.0f - q[1] / q[3]) * 0.5f * fh;
        float g = 0.0f;
        for (const Circle& ci : circles) {
            float dx = px - ci.cx, dy = py - ci.cy;
            float d2 = dx * dx + dy * dy;
            if (d2 < ci.r * ci.r) g += (1.0f - std::sqrt(d2) / ci.r) * ci.weight;
        }
        gain[v] = g;
    }
    return gain;
}

// The segment from the camera to point x: its origin (ortho: the point on the camera plane
// straight behind x; perspective: the camera) and direction, whose end (t = 1) is x; t_far
// stops it tol short of x.
struct Segment {
    float org[3], dir[3], t_far;
};

Segment segment_to(const Camera& cam, const double x[3], float tol) {
    const float* view = cam.view;
    double o[3];
    if (cam.ortho) {
        const double cx = view[0] * x[0] + view[1] * x[1] + view[2] * x[2] + view[3];
        const double cy = view[4] * x[0] + view[5] * x[1] + view[6] * x[2] + view[7];
        for (int a = 0; a < 3; ++a)
            o[a] = cam.view_inv[4 * a] * cx + cam.view_inv[4 * a + 1] * cy + cam.view_inv[4 * a + 3];
    } else {
        for (int a = 0; a < 3; ++a) o[a] = cam.position[a];
    }
    const double d[3] = {x[0] - o[0], x[1] - o[1], x[2] - o[2]};
    const double dist = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    Segment s{};
    for (int a = 0; a < 3; ++a) {
        s.org[a] = static_cast<float>(o[a]);
        s.dir[a] = static_cast<float>(d[a]);
    }
    s.t_far = dist > 0.0 ? static_cast<float>((dist - tol) / dist) : 0.0f;
    return s;
}

// Which segments are blocked (packets of kChunk, in parallel); blocked[i] = 1 when so.
std::vector<std::uint8_t> blocked(const Occluders& occluders, const std::vector<Segment>& segments) {
    const long long m = static_cast<long long>(segments.size());
    constexpr long long kChunk = 256;
    std::vector<std::uint8_t> out(segments.size(), 0);
#pragma omp parallel for schedule(dynamic)
    for (long long begin = 0; begin < m; begin += kChunk) {
        const long long count = std::min(kChunk, m - begin);
        float org[3 * kChunk], dir[3 * kChunk], tn[kChunk], tf[kChunk];
        for (long long k = 0; k < count; ++k) {
            const Segment& s = segments[begin + k];
            for (int a = 0; a < 3; ++a) {
                org[3 * k + a] = s.org[a];
                dir[3 * k + a] = s.dir[a];
            }
            tn[k] = 0.0f;
            tf[k] = s.t_far;
        }
        occluders.occluded_batch(static_cast<std::size_t>(count), org, dir, tn, tf, out.data() + begin);
    }
    return out;
}

// A vertex is seen when a point just inside one of its triangles is: this far (a share of the
// way to the triangle's centroid) from the vertex. The vertex itself is a poor target on a
// low-poly box: its segment runs exactly along the sides that meet there, or through an edge
// or corner of the box's front, and Embree calls such a touch a hit or a miss by rounding (a
// box head's back corners, behind its front corners in a view along an axis, came out seen
// at one scale and hidden at another). A point inside a side is either in plain view or
// behind a surface, never on an edge.
constexpr double kInside = 0.01;
// Triangles seen edge-on (|cos| between their normal and the segment below this) are not
// aimed at: those are the sides a segment grazes.
constexpr double kEdgeOn = 1e-3;

// segments from the camera to points just inside the triangles of each vertex with gain (the
// vertex itself when none of them is seen other than edge-on); a vertex whose segment of any
// of them is free is visible and adds its gain to scores. Returns how many did.
std::size_t accumulate_visible(const Mesh& mesh, const Occluders& occluders, const Camera& cam,
                               const std::vector<float>& gain, float tol, float* scores) {
    const float* p = mesh.positions().data();
    const std::vector<std::uint32_t>& tri = mesh.triangles();
    std::vector<Segment> segments;
    std::vector<std::uint32_t> owner;
    std::vector<std::uint8_t> aimed(mesh.vertex_count(), 0);
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        const std::uint32_t* c = &tri[3 * t];
        if (!(gain[c[0]] > 0.0f) && !(gain[c[1]] > 0.0f) && !(gain[c[2]] > 0.0f)) continue;
        const glm::dvec3 corners[3] = {{p[3 * c[0]], p[3 * c[0] + 1], p[3 * c[0] + 2]},
                                       {p[3 * c[1]], p[3 * c[1] + 1], p[3 * c[1] + 2]},
                                       {p[3 * c[2]], p[3 * c[2] + 1], p[3 * c[2] + 2]}};
        const glm::dvec3 n = glm::cross(corners[1] - corners[0], corners[2] - corners[0]);
        const double nl = glm::length(n);
        if (!(nl > 0.0)) continue;
        const glm::dvec3 centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
        for (int k = 0; k < 3; ++k) {
            if (!(gain[c[k]] > 0.0f)) continue;
            const glm::dvec3 q = corners[k] + kInside * (centroid - corners[k]);
            const double x[3] = {q.x, q.y, q.z};
            const Segment s = segment_to(cam, x, tol);
            const glm::dvec3 d(s.dir[0], s.dir[1], s.dir[2]);
            const double dl = glm::length(d);
            if (!(dl > 0.0) || std::fabs(glm::dot(n, d)) <= kEdgeOn * nl * dl) continue;
            segments.push_back(s);
            owner.push_back(c[k]);
            aimed[c[k]] = 1;
        }
    }
    for (std::size_t v = 0; v < gain.size(); ++v) {
        if (!(gain[v] > 0.0f) || aimed[v]) continue;
        const double x[3] = {p[3 * v], p[3 * v + 1], p[3 * v + 2]};
        segments.push_back(segment_to(cam, x, tol));
        owner.push_back(static_cast<std::uint32_t>(v));
    }
    const std::vector<std::uint8_t> hit = blocked(occluders, segments);
    std::vector<std::uint8_t> visible(mesh.vertex_count(), 0);
    for (std::size_t k = 0; k < segments.size(); ++k)
        if (!hit[k]) visible[owner[k]] = 1;
    std::size_t gained = 0;
    for (std::size_t v = 0; v < gain.size(); ++v) {
        if (!(gain[v] > 0.0f) || !visible[v]) continue;
        scores[v] += gain[v];
        ++gained;
    }
    return gained;
}

}  // namespace

std::size_t score_view(const Mesh& mesh, const Occluders& occluders, const float view[16],
                       const float projection[16], int width, int height, const float* rects,
                       std::size_t rect_count, int rect_columns, float* scores, float depth_tolerance) {
    check_arguments(mesh, view, projection, width, height, rects, rect_count, rect_columns, scores, depth_tolerance);
    const Camera cam = camera_from(view, projection);
    const float tol = depth_tolerance < 0.0f ? 1e-3f * mesh.diagonal() : depth_tolerance;
    const std::vector<Circle> circles = inscribed_circles(rects, rect_count, rect_columns, width, height);
    if (circles.empty()) return 0;
    const std::vector<float> gain = projected_gains(mesh, view, projection, width, height, circles);
    return accumulate_visible(mesh, occluders, cam, gain, tol, scores);
}

}  // namespace facekeep
