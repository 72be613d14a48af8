// Occluders: Embree device + scene owner, Embree 3 or 4 (FACEKEEP_EMBREE, set by CMake).
//
// Based on: the Embree 3 and 4 APIs (rtcNewDevice, triangle geometry, rtcOccluded1/8,
// rtcIntersect1). Embree 4 dropped RTCIntersectContext: the query flags moved into optional
// RTCOccludedArguments / RTCIntersectArguments (its "Upgrading from Embree 3" notes); the
// small Query type below hides the difference.
// Data flow: copy positions and indices into Embree-owned buffers -> commit the
// geometry -> attach to the scene -> release our handle -> commit the scene.
// Errors reported through the device callback are collected and rethrown.
#include "facekeep/occluders.h"

#if FACEKEEP_EMBREE == 4
#include <embree4/rtcore.h>
#else
#include <embree3/rtcore.h>
#endif

#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>

#include "check.h"

namespace facekeep {
namespace {

// One ray query's context: Embree 3's RTCIntersectContext, Embree 4's arguments.
struct Query {
#if FACEKEEP_EMBREE == 4
    RTCOccludedArguments occ;
    RTCIntersectArguments hit;
    explicit Query(bool coherent = false) {
        rtcInitOccludedArguments(&occ);
        rtcInitIntersectArguments(&hit);
        if (coherent) occ.flags = RTC_RAY_QUERY_FLAG_COHERENT;
    }
    void occluded1(RTCScene s, RTCRay* r) { rtcOccluded1(s, r, &occ); }
    void occluded8(const int* valid, RTCScene s, RTCRay8* r) { rtcOccluded8(valid, s, r, &occ); }
    void intersect1(RTCScene s, RTCRayHit* r) { rtcIntersect1(s, r, &hit); }
#else
    RTCIntersectContext context;
    explicit Query(bool coherent = false) {
        rtcInitIntersectContext(&context);
        if (coherent) context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    }
    void occluded1(RTCScene s, RTCRay* r) { rtcOccluded1(s, &context, r); }
    void occluded8(const int* valid, RTCScene s, RTCRay8* r) { rtcOccluded8(valid, s, &context, r); }
    void intersect1(RTCScene s, RTCRayHit* r) { rtcIntersect1(s, &context, r); }
#endif
};

}  // namespace

struct Occluders::Impl {
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    bool packets8 = false;
    std::mutex error_mutex;
    std::string error;

    static void on_error(void* user, RTCError code, const char* message) {
        auto* self = static_cast<Impl*>(user);
        std::lock_guard<std::mutex> lock(self->error_mutex);
        if (self->error.empty())
            self->error = "Embree error " + std::to_string(static_cast<int>(code)) + ": " + (message ? message : "");
    }
    void raise_if_failed(const char* step) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error.empty()) throw std::runtime_error(std::string("Occluders: ") + step + ": " + error);
    }
    ~Impl() {
        if (scene) rtcReleaseScene(scene);
        if (device) rtcReleaseDevice(device);
    }
};

Occluders::Occluders(const float* positions, std::size_t vertex_count, const std::uint32_t* triangles,
                     std::size_t triangle_count)
    : impl_(std::make_unique<Impl>()), vertex_count_(vertex_count), triangle_count_(triangle_count) {
    using detail::fail;
    if (vertex_count == 0) fail("positions is empty: occluders need at least one vertex");
    if (triangle_count == 0) fail("triangles is empty: occluders need at least one triangle");
    detail::require_coordinates("positions", positions, 3 * vertex_count);
    detail::require_triangles(triangles, triangle_count, vertex_count);

    Impl& im = *impl_;
    im.device = rtcNewDevice(nullptr);
    if (!im.device) throw std::runtime_error("Occluders: rtcNewDevice failed (error " +
                                             std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
    rtcSetDeviceErrorFunction(im.device, &Impl::on_error, &im);
    im.packets8 = rtcGetDeviceProperty(im.device, RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED) != 0;

    im.scene = rtcNewScene(im.device);
    im.raise_if_failed("rtcNewScene");
    rtcSetSceneBuildQuality(im.scene, RTC_BUILD_QUALITY_MEDIUM);

    RTCGeometry geom = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    // Embree reads vertex buffers with 16-byte loads: the buffer it allocates is padded.
    auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                           3 * sizeof(float), vertex_count));
    auto* ib = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                   3 * sizeof(std::uint32_t), triangle_count));
    if (!vb || !ib) {
        rtcReleaseGeometry(geom);
        im.raise_if_failed("rtcSetNewGeometryBuffer");
        throw std::runtime_error("Occluders: Embree could not allocate geometry buffers");
    }
    std::memcpy(vb, positions, 3 * sizeof(float) * vertex_count);
    std::memcpy(ib, triangles, 3 * sizeof(std::uint32_t) * triangle_count);
    rtcCommitGeometry(geom);
    rtcAttachGeometry(im.scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(im.scene);
    im.raise_if_failed("rtcCommitScene");
}

Occluders::~Occluders() = default;

namespace {
// Embree asserts (and aborts) on a ray whose origin or direction is not finite or above 1.844e18.
bool representable(const float* origin, const float* direction, float t_near, float t_far) {
    constexpr float kLarge = 1.8e18f;
    for (int k = 0; k < 3; ++k)
        if (!(std::fabs(origin[k]) <= kLarge && std::fabs(direction[k]) <= kLarge)) return false;
    return std::isfinite(t_near) && !std::isnan(t_far);
}
}  // namespace

bool Occluders::occluded(const float origin[3], const float direction[3], float t_near, float t_far) const {
    if (!(t_far > t_near) || !representable(origin, direction, t_near, t_far)) return false;
    Query query;
    RTCRay ray;
    ray.org_x = origin[0];
    ray.org_y = origin[1];
    ray.org_z = origin[2];
    ray.dir_x = direction[0];
    ray.dir_y = direction[1];
    ray.dir_z = direction[2];
    ray.tnear = t_near;
    ray.tfar = t_far;
    ray.time = 0.0f;
    ray.mask = std::numeric_limits<unsigned>::max();
    ray.id = 0;
    ray.flags = 0;
    query.occluded1(impl_->scene, &ray);
    return ray.tfar < 0.0f;  // Embree sets tfar to -inf on a hit
}

void Occluders::occluded_batch(std::size_t n, const float* origins, const float* directions, const float* t_near,
                               const float* t_far, std::uint8_t* out) const {
    Query query(true);
    std::size_t i = 0;
    if (impl_->packets8) {
        alignas(32) RTCRay8 rays;
        alignas(32) int valid[8];
        for (; i + 8 <= n; i += 8) {
            for (int k = 0; k < 8; ++k) {
                std::size_t r = i + k;
                rays.org_x[k] = origins[3 * r];
                rays.org_y[k] = origins[3 * r + 1];
                rays.org_z[k] = origins[3 * r + 2];
                rays.dir_x[k] = directions[3 * r];
                rays.dir_y[k] = directions[3 * r + 1];
                rays.dir_z[k] = directions[3 * r + 2];
                rays.tnear[k] = t_near[r];
                rays.tfar[k] = t_far[r];
                rays.time[k] = 0.0f;
                rays.mask[k] = std::numeric_limits<unsigned>::max();
                rays.id[k] = static_cast<unsigned>(k);
                rays.flags[k] = 0;
                valid[k] = t_far[r] > t_near[r] &&
                                   representable(origins + 3 * r, directions + 3 * r, t_near[r], t_far[r]) ? -1 : 0;
            }
            query.occluded8(valid, impl_->scene, &rays);
            for (int k = 0; k < 8; ++k) out[i + k] = valid[k] && rays.tfar[k] < 0.0f;
        }
    }
    for (; i < n; ++i) out[i] = occluded(origins + 3 * i, directions + 3 * i, t_near[i], t_far[i]);
}

void Occluders::intersect(std::size_t n, const float* origins, const float* directions, float* t_hit,
                          std::int32_t* triangle) const {
    for (std::size_t i = 0; i < n; ++i) {
        t_hit[i] = std::numeric_limits<float>::infinity();
        triangle[i] = -1;
        const float* o = origins + 3 * i;
        const float* d = directions + 3 * i;
        if (!representable(o, d, 0.0f, std::numeric_limits<float>::infinity())) continue;
        Query query;
        RTCRayHit rh;
        rh.ray.org_x = o[0];
        rh.ray.org_y = o[1];
        rh.ray.org_z = o[2];
        rh.ray.dir_x = d[0];
        rh.ray.dir_y = d[1];
        rh.ray.dir_z = d[2];
        rh.ray.tnear = 0.0f;
        rh.ray.tfar = std::numeric_limits<float>::infinity();
        rh.ray.time = 0.0f;
        rh.ray.mask = std::numeric_limits<unsigned>::max();
        rh.ray.id = 0;
        rh.ray.flags = 0;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        query.intersect1(impl_->scene, &rh);
        if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
            t_hit[i] = rh.ray.tfar;
            triangle[i] = static_cast<std::int32_t>(rh.hit.primID);
        }
    }
}

}  // namespace facekeep
