// The fit after the collapses (Hoppe et al. 1993's fit step) and the resampling of moved
// vertices' corner data: both measure against the input's surface as it was before the
// collapses, which this unit keeps.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "facekeep/mesh.h"
#include "facekeep/simplify.h"
#include "simplify_parts.h"

namespace facekeep::simplify_detail {

class Fit {
public:
    // The input's surface as it was, before any collapse: node positions, the triangles on
    // nodes (degree: live triangles per node), per node the triangles that hold it; every node
    // its own survivor.
    void keep_input(const LodView& lod, const std::vector<std::uint32_t>& degree, std::size_t t_count);
    // u collapsed onto v (what survivor() follows)
    void collapsed(std::uint32_t u, std::uint32_t v) {
        if (!parent_.empty()) parent_[u] = v;
    }
    // What stays the same from round to round, after the collapses (the fit moves vertices,
    // never triangles).
    void prepare(const LodView& lod);
    // One round of the fit (SimplifyOptions::refit_*).
    void round(const LodView& lod, double reverse_weight, double regularization);
    // SimplifyResult::resample_triangle/_weights (caller_tris: the caller's triangles).
    void resample(const LodView& lod, const Mesh& mesh, const std::uint32_t* caller_tris, SimplifyResult& out) const;
    // SimplifyResult::distances, after everything else (the LOD as it is returned).
    void measure(const LodView& lod, const Mesh& mesh, SimplifyResult& out);

private:
    struct Sample {
        std::uint32_t tri;             // the LOD triangle (its index among the live ones)
        std::array<float, 3> b;        // barycentric weights of the point on it
        std::array<float, 3> target;   // where that point should be
    };
    struct LodSurface;
    struct InputSurface;
    template <class Surface, class Seed>
    static std::uint32_t nearest(const Surface& surface, const D3& p, int steps, Seed&& seed, double w[3]);
    D3 nearest_on_input(const D3& p, std::uint32_t a, std::uint32_t b = kNone, std::uint32_t c = kNone) const;
    D3 input_at(std::uint32_t node) const {
        return {input_pos_[3 * node], input_pos_[3 * node + 1], input_pos_[3 * node + 2]};
    }
    bool input_alive(std::size_t t) const {
        const std::uint32_t* c = &input_tri_[3 * t];
        return c[0] != c[1] && c[1] != c[2] && c[0] != c[2];
    }
    std::uint32_t survivor(const LodView& lod, std::uint32_t x);
    // the LOD triangle nearest input node x (kNone: none) and the weights of the point on it
    std::uint32_t nearest_on_lod(std::uint32_t x, double w[3]) const;
    bool prepared_ = false;
    // the round's steps
    bool sample_both_ways(const LodView& lod, double reverse_weight);
    void normal_equations();
    void solve(double regularization);
    void move_and_undo(const LodView& lod);
    void apply(const BigVector<double>& x, BigVector<double>& out, double mu) const;

    // the input as it was
    std::vector<float> input_pos_;
    std::vector<std::uint32_t> input_first_, input_list_, input_tri_;
    BigVector<std::uint32_t> parent_;    // the node each removed one collapsed onto
    BigVector<std::uint32_t> last_tri_;  // the LOD triangle nearest each input node, last round
    // the fit's buffers, kept from round to round (fresh pages are zeroed by the kernel: a
    // second allocation per round cost ~0.1 s at 1M triangles)
    BigVector<Sample> samples_;
    std::size_t input_samples_ = 0;      // samples_[0, n): the input's nodes onto the LOD
    double reverse_weight_ = 0.0;        // the weight of the others (LOD onto the input)
    BigVector<std::uint32_t> live_, start_, lod_nodes_, nodes_, unknown_, corner_;
    BigVector<std::uint32_t> lod_index_, lod_tri_, fan_first_, fan_, fill_;
    BigVector<D3> lod_pos_;
    BigVector<double> block_, mass_, r_, d_, p_, ap_;
    BigVector<std::uint8_t> moves_;
    BigVector<D3> normal_;
};

}  // namespace facekeep::simplify_detail
