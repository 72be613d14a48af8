// FaceKeep's simplify against meshoptimizer's meshopt_simplify in one binary, on the same
// meshes (issue 30's yardstick):
//
//   build/native/facekeep_vs_meshopt [--ratio 0.1] [--repeat 3] [--sizes 100000,1000000,3000000 | 0]
//                                    [--memory TRIANGLES] [--refit ROUNDS] [MESH.fkmesh ...]
//
// Meshes: a smooth and a noisy (1 % radial, seeded) sphere per size (triangles), and any
// .fkmesh files given (scripts/bench/dump_meshes.py writes the samples: uint32 V, uint32 T,
// float32 positions[V][3], uint32 triangles[T][3]). Both simplifiers run without importance,
// to the same triangle target, repeats interleaved; printed per mesh: the medians and their
// ratio, the triangles reached, and the error of each: the two-sided mean surface distance
// (points sampled on each surface, area-weighted, their distance to the other), over the
// bounding box's diagonal. --memory N: one FaceKeep run on the noisy sphere of N triangles,
// its peak RSS above the process's before it (the input arrays counted as the caller's).
#include <meshoptimizer.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include "facekeep/simplify.h"
#include "simplify_parts.h"
#include "uv_sphere.h"

namespace {

using facekeep::simplify_detail::closest_on_triangle;
using D3 = facekeep::simplify_detail::D3;

struct Mesh {
    std::string name;
    std::vector<float> positions;
    std::vector<std::uint32_t> triangles;
    std::size_t vertices() const { return positions.size() / 3; }
    std::size_t tris() const { return triangles.size() / 3; }
};

// About `t` triangles (uv_sphere.h); noise: radial, relative, seeded.
Mesh sphere(std::size_t t, double noise) {
    const std::size_t n = t / 2;
    const int seg = static_cast<int>(std::lround(std::sqrt(2.0 * static_cast<double>(n))));
    const int rings = std::max(2, static_cast<int>(n / static_cast<std::size_t>(seg)));
    Mesh s;
    s.name = std::string(noise > 0 ? "noisy" : "smooth") + " sphere";
    std::mt19937 rng(2026);
    std::normal_distribution<double> jitter(0.0, noise);
    facekeep::bench::uv_sphere(seg, rings, [&] { return noise > 0 ? 1.0 + jitter(rng) : 1.0; }, s.positions,
                               s.triangles);
    return s;
}

bool load(const char* path, Mesh& m) {
    std::ifstream f(path, std::ios::binary);
    std::uint32_t v = 0, t = 0;
    if (!f.read(reinterpret_cast<char*>(&v), 4) || !f.read(reinterpret_cast<char*>(&t), 4)) return false;
    m.positions.resize(3 * std::size_t{v});
    m.triangles.resize(3 * std::size_t{t});
    f.read(reinterpret_cast<char*>(m.positions.data()), static_cast<std::streamsize>(m.positions.size() * 4));
    f.read(reinterpret_cast<char*>(m.triangles.data()), static_cast<std::streamsize>(m.triangles.size() * 4));
    m.name = path;
    const auto slash = m.name.find_last_of('/');
    if (slash != std::string::npos) m.name = m.name.substr(slash + 1);
    return bool(f);
}

// Nearest-point queries on a triangle soup: a uniform grid of the triangles' boxes, searched
// in growing shells until the best distance is inside the searched radius.
class Surface {
public:
    Surface(const std::vector<float>& pos, const std::vector<std::uint32_t>& tris) : pos_(pos), tris_(tris) {
        lo_ = D3(HUGE_VAL), hi_ = D3(-HUGE_VAL);
        for (std::size_t i = 0; i < pos.size(); i += 3)
            for (int k = 0; k < 3; ++k) lo_[k] = std::min(lo_[k], double(pos[i + k])), hi_[k] = std::max(hi_[k], double(pos[i + k]));
        const std::size_t t = tris.size() / 3;
        const D3 ext = hi_ - lo_;
        const double vol = std::max(ext.x, 1e-12) * std::max(ext.y, 1e-12) * std::max(ext.z, 1e-12);
        cell_ = std::cbrt(vol / std::max<double>(1.0, double(t) / 2.0));
        for (int k = 0; k < 3; ++k) dim_[k] = std::max(1, std::min(1024, int(std::ceil(ext[k] / cell_)) + 1));
        for (std::size_t i = 0; i < t; ++i) {
            D3 a = at(tris[3 * i]), b = at(tris[3 * i + 1]), c = at(tris[3 * i + 2]);
            D3 mn = glm::min(a, glm::min(b, c)), mx = glm::max(a, glm::max(b, c));
            int i0[3], i1[3];
            for (int k = 0; k < 3; ++k) i0[k] = index(mn[k], k), i1[k] = index(mx[k], k);
            for (int x = i0[0]; x <= i1[0]; ++x)
                for (int y = i0[1]; y <= i1[1]; ++y)
                    for (int z = i0[2]; z <= i1[2]; ++z) cells_[key(x, y, z)].push_back(std::uint32_t(i));
        }
    }
    double distance(const D3& p) const {
        int c[3];
        for (int k = 0; k < 3; ++k) c[k] = index(p[k], k);
        double best = HUGE_VAL;
        const int most = std::max(dim_[0], std::max(dim_[1], dim_[2]));
        for (int r = 0; r <= most; ++r) {
            for (int x = c[0] - r; x <= c[0] + r; ++x)
                for (int y = c[1] - r; y <= c[1] + r; ++y)
                    for (int z = c[2] - r; z <= c[2] + r; ++z) {
                        if (std::max({std::abs(x - c[0]), std::abs(y - c[1]), std::abs(z - c[2])}) != r) continue;
                        auto it = cells_.find(key(x, y, z));
                        if (it == cells_.end()) continue;
                        for (std::uint32_t t : it->second) {
                            double w[3];
                            best = std::min(best, closest_on_triangle(p, at(tris_[3 * t]), at(tris_[3 * t + 1]),
                                                                      at(tris_[3 * t + 2]), w));
                        }
                    }
            if (best < HUGE_VAL && std::sqrt(best) <= r * cell_) break;  // nothing nearer beyond this shell
        }
        return std::sqrt(best);
    }
    D3 at(std::uint32_t v) const { return D3(pos_[3 * v], pos_[3 * v + 1], pos_[3 * v + 2]); }
    D3 diagonal() const { return hi_ - lo_; }

private:
    int index(double x, int k) const { return std::clamp(int((x - lo_[k]) / cell_), 0, dim_[k] - 1); }
    static std::int64_t key(int x, int y, int z) { return (std::int64_t(x) << 42) ^ (std::int64_t(y) << 21) ^ z; }
    const std::vector<float>& pos_;
    const std::vector<std::uint32_t>& tris_;
    D3 lo_, hi_;
    double cell_ = 1;
    int dim_[3] = {1, 1, 1};
    std::unordered_map<std::int64_t, std::vector<std::uint32_t>> cells_;
};

// `n` points on the surface, area-weighted (seeded).
std::vector<D3> samples(const std::vector<float>& pos, const std::vector<std::uint32_t>& tris, std::size_t n) {
    const Surface s(pos, tris);  // (for at())
    std::vector<double> cdf;
    double total = 0;
    for (std::size_t i = 0; i < tris.size(); i += 3) {
        total += 0.5 * glm::length(glm::cross(s.at(tris[i + 1]) - s.at(tris[i]), s.at(tris[i + 2]) - s.at(tris[i])));
        cdf.push_back(total);
    }
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<D3> out;
    for (std::size_t k = 0; k < n && total > 0; ++k) {
        const std::size_t t = std::size_t(std::lower_bound(cdf.begin(), cdf.end(), u(rng) * total) - cdf.begin());
        double a = u(rng), b = u(rng);
        if (a + b > 1) a = 1 - a, b = 1 - b;
        const std::size_t i = 3 * std::min(t, cdf.size() - 1);
        out.push_back(s.at(tris[i]) * (1 - a - b) + s.at(tris[i + 1]) * a + s.at(tris[i + 2]) * b);
    }
    return out;
}

double two_sided(const Mesh& in, const std::vector<float>& lod_pos, const std::vector<std::uint32_t>& lod_tris) {
    constexpr std::size_t kSamples = 100000;
    const Surface a(in.positions, in.triangles), b(lod_pos, lod_tris);
    double sum_ab = 0, sum_ba = 0;
    const auto pa = samples(in.positions, in.triangles, kSamples), pb = samples(lod_pos, lod_tris, kSamples);
    for (const D3& p : pa) sum_ab += b.distance(p);
    for (const D3& p : pb) sum_ba += a.distance(p);
    return (sum_ab / double(pa.size()) + sum_ba / double(pb.size())) / 2.0 / glm::length(a.diagonal());
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

long peak_rss_kb() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss;
}

int g_refit = facekeep::SimplifyOptions{}.refit_iterations;  // --refit N

void compare(const Mesh& m, double ratio, int repeat) {
    const std::size_t target = std::size_t(std::llround(ratio * double(m.tris())));
    std::vector<double> t_fk, t_mo;
    facekeep::SimplifyResult fk;
    std::vector<std::uint32_t> mo(m.triangles.size());
    std::size_t mo_count = 0;
    for (int r = 0; r < repeat; ++r) {  // interleaved: a noisy machine slows both alike
        auto t0 = std::chrono::steady_clock::now();
        facekeep::SimplifyOptions opt;
        opt.target_triangles = target;
        opt.refit_iterations = g_refit;
        fk = facekeep::simplify(m.positions.data(), m.vertices(), m.triangles.data(), m.tris(), nullptr, opt);
        t_fk.push_back(seconds_since(t0));
        t0 = std::chrono::steady_clock::now();
        mo_count = meshopt_simplify(mo.data(), m.triangles.data(), m.triangles.size(), m.positions.data(), m.vertices(),
                                    3 * sizeof(float), 3 * target, FLT_MAX, 0, nullptr);
        t_mo.push_back(seconds_since(t0));
    }
    mo.resize(mo_count);
    const double e_fk = two_sided(m, fk.positions, fk.triangles);
    const double e_mo = two_sided(m, m.positions, mo);
    const double a = median(t_fk), b = median(t_mo);
    std::printf("%-28s %9zu tris -> FaceKeep %8zu in %7.3f s, meshopt %8zu in %7.3f s: time %5.2fx, "
                "error %.6f / %.6f = %.3fx\n",
                m.name.c_str(), m.tris(), fk.triangles.size() / 3, a, mo_count / 3, b, a / b, e_fk, e_mo, e_fk / e_mo);
    const auto& p = fk.phases;  // (the last run's)
    std::printf("%-28s FaceKeep's phases: weld %.3f, build %.3f, collapse %.3f, refit %.3f, resample %.3f, "
                "output %.3f s\n", "", p.weld, p.build, p.collapse, p.refit, p.resample, p.output);
    std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
    double ratio = 0.1;
    int repeat = 3;
    std::vector<std::size_t> sizes = {100000, 1000000, 3000000};
    std::vector<Mesh> files;
    std::size_t memory = 0;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--ratio" && i + 1 < argc) ratio = std::atof(argv[++i]);
        else if (a == "--repeat" && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
        else if (a == "--memory" && i + 1 < argc) memory = std::strtoull(argv[++i], nullptr, 10);
        else if (a == "--refit" && i + 1 < argc) g_refit = std::atoi(argv[++i]);
        else if (a == "--sizes" && i + 1 < argc) {
            sizes.clear();
            for (char* p = argv[++i]; *p;) {
                sizes.push_back(std::strtoull(p, &p, 10));
                if (*p == ',') ++p;
            }
        } else {
            Mesh m;
            if (!load(argv[i], m)) {
                std::fprintf(stderr, "cannot read %s\n", argv[i]);
                return 2;
            }
            files.push_back(std::move(m));
        }
    }
    if (memory) {
        const Mesh m = sphere(memory, 0.01);
        const long base = peak_rss_kb();
        facekeep::SimplifyOptions opt;
        opt.target_triangles = std::size_t(ratio * double(m.tris()));
        auto r = facekeep::simplify(m.positions.data(), m.vertices(), m.triangles.data(), m.tris(), nullptr, opt);
        const double bytes = double(peak_rss_kb() - base) * 1024.0;
        std::printf("noisy sphere %zu tris -> %zu: peak RSS %.0f MB above the input's, %.0f bytes per input "
                    "triangle\n", m.tris(), r.triangles.size() / 3, bytes / 1048576.0, bytes / double(m.tris()));
        return 0;
    }
    std::printf("meshoptimizer %d.%d, ratio %g, medians of %d interleaved runs, FaceKeep's fit %d rounds\n",
                MESHOPTIMIZER_VERSION / 1000, MESHOPTIMIZER_VERSION % 1000 / 10, ratio, repeat, g_refit);
    for (std::size_t t : sizes)  // (--sizes 0: no spheres)
        if (t >= 100)
            for (double noise : {0.0, 0.01}) compare(sphere(t, noise), ratio, repeat);
    for (const Mesh& m : files) compare(m, ratio, repeat);
    return 0;
}
