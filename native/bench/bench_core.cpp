// Benchmarks of the native stages at 10k, 100k and 1M vertices (not pass/fail).
//
// Scenes: a UV sphere of radius 1 (about 2 triangles per vertex), and a flat
// grid ("wall") that fills the frame, seen from the front by a 40 degree
// perspective camera at distance 3, 512 x 512 pixels, with one face box covering
// 10 % of the image in its centre.
// Run:  build/native/facekeep_bench                  (all benchmarks)
//       build/native/facekeep_bench --peak-rss 1000000 (peak memory of the 1M pipeline)
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "facekeep/facekeep.h"
#include "uv_sphere.h"

using namespace facekeep;

namespace {

struct Sphere {
    std::vector<float> positions;
    std::vector<std::uint32_t> triangles;
    std::size_t vertices() const { return positions.size() / 3; }
    std::size_t tris() const { return triangles.size() / 3; }
};

// About n vertices: rings x segments with rings ~ segments / 2, poles shared (uv_sphere.h).
Sphere make_sphere(std::size_t n) {
    const int seg = static_cast<int>(std::lround(std::sqrt(2.0 * static_cast<double>(n))));
    const int rings = std::max(2, static_cast<int>(n / seg));
    Sphere s;
    facekeep::bench::uv_sphere(seg, rings, [] { return 1.0; }, s.positions, s.triangles);
    return s;
}

// A square grid of about n vertices in the plane y = 0 that fills the camera's frame:
// the worst case for score_view (every vertex projects into the image, the box's
// circle holds 7.9 % of them).
Sphere make_wall(std::size_t n) {
    const int side = static_cast<int>(std::lround(std::sqrt(static_cast<double>(n))));
    const float half = 3.0f * std::tan(20.0f * static_cast<float>(M_PI) / 180.0f);
    Sphere s;
    for (int j = 0; j < side; ++j)
        for (int i = 0; i < side; ++i)
            s.positions.insert(s.positions.end(), {-half + 2 * half * static_cast<float>(i) / static_cast<float>(side - 1), 0.0f,
                                                   -half + 2 * half * static_cast<float>(j) / static_cast<float>(side - 1)});
    for (int j = 0; j + 1 < side; ++j)
        for (int i = 0; i + 1 < side; ++i) {
            auto a = static_cast<std::uint32_t>(j * side + i), b = a + 1, c = a + static_cast<std::uint32_t>(side), d = c + 1;
            s.triangles.insert(s.triangles.end(), {a, b, d, a, d, c});
        }
    return s;
}

// camera at (0, -3, 0) looking at the origin, +Z up: world -> camera
const float kView[16] = {1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, -3, 0, 0, 0, 1};
std::array<float, 16> projection() {
    const float t = 1.0f / std::tan(20.0f * static_cast<float>(M_PI) / 180.0f), n = 0.1f, f = 100.0f;
    return {t, 0, 0, 0, 0, t, 0, 0, 0, 0, -(f + n) / (f - n), -2 * f * n / (f - n), 0, 0, -1, 0};
}
const int kSize = 512;
// 10 % of the image area, centred
const float kSide = std::sqrt(0.1f) * kSize;
const float kRect[4] = {(kSize - kSide) / 2, (kSize - kSide) / 2, kSide, kSide};

struct World {
    Sphere sphere;
    std::unique_ptr<Mesh> mesh;
    std::unique_ptr<Occluders> occ;
    std::vector<float> scores;
};

World& world(std::size_t n) {
    static std::map<std::size_t, std::unique_ptr<World>> cache;
    auto& w = cache[n];
    if (!w) {
        w = std::make_unique<World>();
        w->sphere = make_sphere(n);
        w->mesh = std::make_unique<Mesh>(w->sphere.positions.data(), w->sphere.vertices(), w->sphere.triangles.data(),
                                         w->sphere.tris());
        w->occ = std::make_unique<Occluders>(w->sphere.positions.data(), w->sphere.vertices(),
                                             w->sphere.triangles.data(), w->sphere.tris());
        w->scores.assign(w->sphere.vertices(), 0.0f);
        auto p = projection();
        score_view(*w->mesh, *w->occ, kView, p.data(), kSize, kSize, kRect, 1, 4, w->scores.data());
    }
    return *w;
}

void set_counters(benchmark::State& state, const World& w) {
    state.counters["vertices"] = static_cast<double>(w.sphere.vertices());
    state.counters["triangles"] = static_cast<double>(w.sphere.tris());
    state.SetComplexityN(static_cast<benchmark::IterationCount>(w.sphere.vertices()));
}

void BM_MeshBuild(benchmark::State& state) {
    World& w = world(static_cast<std::size_t>(state.range(0)));
    for (auto _ : state) {
        Mesh m(w.sphere.positions.data(), w.sphere.vertices(), w.sphere.triangles.data(), w.sphere.tris());
        benchmark::DoNotOptimize(m.node_count());
    }
    set_counters(state, w);
}

void BM_OccludersBuild(benchmark::State& state) {
    World& w = world(static_cast<std::size_t>(state.range(0)));
    for (auto _ : state) {
        Occluders o(w.sphere.positions.data(), w.sphere.vertices(), w.sphere.triangles.data(), w.sphere.tris());
        benchmark::DoNotOptimize(o.triangle_count());
    }
    set_counters(state, w);
}

void BM_ScoreView(benchmark::State& state) {
    World& w = world(static_cast<std::size_t>(state.range(0)));
    auto p = projection();
    std::vector<float> scores(w.sphere.vertices(), 0.0f);
    std::size_t gained = 0;
    for (auto _ : state) gained = score_view(*w.mesh, *w.occ, kView, p.data(), kSize, kSize, kRect, 1, 4, scores.data());
    set_counters(state, w);
    state.counters["gained"] = static_cast<double>(gained);
}

void BM_ScoreViewWall(benchmark::State& state) {
    Sphere wall = make_wall(static_cast<std::size_t>(state.range(0)));
    Mesh mesh(wall.positions.data(), wall.vertices(), wall.triangles.data(), wall.tris());
    Occluders occ(wall.positions.data(), wall.vertices(), wall.triangles.data(), wall.tris());
    auto p = projection();
    std::vector<float> scores(wall.vertices(), 0.0f);
    std::size_t gained = 0;
    for (auto _ : state) gained = score_view(mesh, occ, kView, p.data(), kSize, kSize, kRect, 1, 4, scores.data());
    state.counters["vertices"] = static_cast<double>(wall.vertices());
    state.counters["gained"] = static_cast<double>(gained);
    state.SetComplexityN(static_cast<benchmark::IterationCount>(wall.vertices()));
}

// close(1) + label_groups + filter_groups + smooth(3), the add-on's post-processing
void BM_PostProcess(benchmark::State& state) {
    World& w = world(static_cast<std::size_t>(state.range(0)));
    const std::size_t n = w.sphere.vertices();
    std::vector<float> a(n), b(n);
    std::vector<std::int32_t> labels(n);
    for (auto _ : state) {
        close(*w.mesh, w.scores.data(), a.data(), 1);
        label_groups(*w.mesh, a.data(), labels.data());
        FilterInfo info = filter_groups(*w.mesh, a.data(), {0, 0, 1}, 0.1f, b.data());
        smooth(*w.mesh, b.data(), a.data(), 3, 0.5f);
        benchmark::DoNotOptimize(info.group_count);
    }
    set_counters(state, w);
}

void BM_Detect3Cascades(benchmark::State& state) {
    const std::string root = FACEKEEP_CASCADES;
    FaceDetector det({root + "/haarcascades/haarcascade_frontalface_alt2.xml",
                      root + "/haarcascades/haarcascade_frontalface_default.xml",
                      root + "/lbpcascades/lbpcascade_frontalface_improved.xml"});
    cv::Mat bgr = cv::imread(std::string(FACEKEEP_FIXTURES) + "/makehuman_face_512.bmp"), rgb;
    if (bgr.empty()) {
        state.SkipWithError("fixture image missing");
        return;
    }
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    ImageView v{rgb.data, rgb.cols, rgb.rows, 3, PixelType::UInt8, rgb.step1()};
    std::size_t boxes = 0;
    for (auto _ : state) boxes = det.detect(v).size();
    state.counters["boxes"] = static_cast<double>(boxes);
}

long peak_rss_kb() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss;
}

int run_peak_rss(std::size_t n) {
    const long base = peak_rss_kb();
    World& w = world(n);  // sphere, Mesh, Occluders, one score_view
    std::vector<float> a(w.sphere.vertices()), b(w.sphere.vertices());
    close(*w.mesh, w.scores.data(), a.data(), 1);
    FilterInfo info = filter_groups(*w.mesh, a.data(), {0, 0, 1}, 0.1f, b.data());
    smooth(*w.mesh, b.data(), a.data(), 3, 0.5f);
    std::printf("peak RSS for %zu vertices / %zu triangles (input arrays, Mesh, Occluders, scoring, "
                "post-processing): %.1f MB (process start: %.1f MB), %d groups\n",
                w.sphere.vertices(), w.sphere.tris(), static_cast<double>(peak_rss_kb()) / 1024.0,
                static_cast<double>(base) / 1024.0, info.group_count);
    return 0;
}

}  // namespace

// Simplification to 10 % of the triangles; the argument is the sphere's vertex count (about
// half its triangles: 500000 is the 1M-triangle case).
void BM_Simplify(benchmark::State& state) {
    World& w = world(static_cast<std::size_t>(state.range(0)));
    SimplifyOptions opt;
    opt.target_triangles = w.sphere.tris() / 10;
    if (state.range(1) >= 0) opt.refit_iterations = static_cast<int>(state.range(1));
    for (auto _ : state) {
        auto r = simplify(w.sphere.positions.data(), w.sphere.vertices(), w.sphere.triangles.data(), w.sphere.tris(),
                          nullptr, opt);
        benchmark::DoNotOptimize(r.triangles.data());
    }
    set_counters(state, w);
}

// The same on a sphere whose vertices are moved along the radius by 1 % noise (seeded): no
// two neighbouring collapses cost alike, as on scanned or sculpted characters.
void BM_SimplifyNoisy(benchmark::State& state) {
    Sphere s = make_sphere(static_cast<std::size_t>(state.range(0)));
    std::mt19937 rng(2026);
    std::normal_distribution<float> noise(0.0f, 0.01f);
    for (std::size_t v = 0; v < s.vertices(); ++v) {
        const float r = 1.0f + noise(rng);
        for (int k = 0; k < 3; ++k) s.positions[3 * v + k] *= r;
    }
    SimplifyOptions opt;
    opt.target_triangles = s.tris() / 10;
    for (auto _ : state) {
        auto r = simplify(s.positions.data(), s.vertices(), s.triangles.data(), s.tris(), nullptr, opt);
        benchmark::DoNotOptimize(r.triangles.data());
    }
    state.counters["triangles"] = static_cast<double>(s.tris());
}

BENCHMARK(BM_MeshBuild)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->Complexity();
BENCHMARK(BM_OccludersBuild)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->Complexity();
BENCHMARK(BM_ScoreView)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->Complexity();
BENCHMARK(BM_ScoreViewWall)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->Complexity();
BENCHMARK(BM_PostProcess)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->Complexity();
BENCHMARK(BM_Detect3Cascades)->Unit(benchmark::kMillisecond);
// second argument: refit rounds (-1: the default)
BENCHMARK(BM_Simplify)
    ->Args({5000, -1})
    ->Args({50000, -1})
    ->Args({500000, -1})
    ->Args({500000, 0})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimplifyNoisy)->Arg(50000)->Arg(500000)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
    for (int i = 1; i + 1 < argc; ++i)
        if (std::strcmp(argv[i], "--peak-rss") == 0) return run_peak_rss(std::stoul(argv[i + 1]));
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
