// Occluders: an Embree scene of everything the renders show, for exact visibility.
//
// score_view() asks whether the segment from the camera to a vertex is blocked.
// The scene must hold every rendered surface (the character itself, hair, hats,
// clothes) so that visibility matches the images the boxes came from.
// This class is the one owner of the Embree device and scene (non-copyable);
// the Embree 3 API is used only here.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace facekeep {

class Occluders {
public:
    // positions:  #P by 3 floats, world units, finite; P >= 1. Copied.
    // triangles:  #Q by 3 indices into positions; Q >= 1; indices < P.
    //             Degenerate triangles are kept (Embree never hits them).
    // Throws std::invalid_argument on bad input, std::runtime_error when Embree fails.
    Occluders(const float* positions, std::size_t vertex_count, const std::uint32_t* triangles,
              std::size_t triangle_count);
    ~Occluders();
    Occluders(const Occluders&) = delete;
    Occluders& operator=(const Occluders&) = delete;

    std::size_t vertex_count() const { return vertex_count_; }
    std::size_t triangle_count() const { return triangle_count_; }

    // Is anything hit along origin + t * direction for t in (t_near, t_far)?
    // direction need not be normalised (t is then in units of |direction|).
    // A ray Embree cannot represent (a non-finite value, or an origin or direction
    // component above 1.8e18) is not traced and reports false. Thread-safe.
    bool occluded(const float origin[3], const float direction[3], float t_near, float t_far) const;

    // Batch form: for each of n rays (origins, directions: n by 3), out[i] = 1 if blocked
    // in (t_near[i], t_far[i]), else 0. Uses ray packets where the CPU has them. Thread-safe.
    void occluded_batch(std::size_t n, const float* origins, const float* directions, const float* t_near,
                        const float* t_far, std::uint8_t* out) const;

    // First hits: for each of n rays (origins, directions: n by 3, t in units of |direction|),
    // t_hit[i] = the nearest hit's t in (0, inf) and triangle[i] its triangle, or inf and -1
    // when the ray hits nothing (or cannot be represented). Thread-safe.
    void intersect(std::size_t n, const float* origins, const float* directions, float* t_hit,
                   std::int32_t* triangle) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::size_t vertex_count_ = 0;
    std::size_t triangle_count_ = 0;
};

}  // namespace facekeep
