// The one translation unit that includes Embree (DESIGN.md: trace module).
#include "delight/trace/tracer.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <bit>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include <embree3/rtcore.h>

#include "delight/core/error.h"

namespace delight::trace {

namespace {

/// Embree reports errors through a C callback that must not throw; the first message is kept
/// here and turned into an exception by the caller once the Embree call has returned.
struct ErrorSink {
    std::mutex mutex;
    RTCError code = RTC_ERROR_NONE;
    std::string message;
};

void embree_error_callback(void* user, RTCError code, const char* str) {
    auto* sink = static_cast<ErrorSink*>(user);
    std::lock_guard<std::mutex> lock(sink->mutex);
    if (sink->code != RTC_ERROR_NONE) return;  // keep the first, it is the cause
    sink->code = code;
    sink->message = str ? str : "";
}

const char* error_name(RTCError code) {
    switch (code) {
        case RTC_ERROR_NONE: return "none";
        case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
        case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
        case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
        case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
        case RTC_ERROR_CANCELLED: return "cancelled";
        default: return "unknown error";
    }
}

/// Fills the Embree ray fields from a TRay (hit fields reset so the result is unambiguous).
inline void to_embree(const TRay& r, RTCRay& e) {
    e.org_x = r.o.x; e.org_y = r.o.y; e.org_z = r.o.z;
    e.dir_x = r.d.x; e.dir_y = r.d.y; e.dir_z = r.d.z;
    e.tnear = r.tmin;
    e.tfar = r.tmax;
    e.time = 0.0f;
    e.mask = ~0u;
    e.id = 0;
    e.flags = 0;
}

inline void to_embree(const TRay& r, RTCRayHit& e) {
    to_embree(r, e.ray);
    e.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    e.hit.primID = RTC_INVALID_GEOMETRY_ID;
    e.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

/// Rays per Embree stream call: big enough to amortise the call, small enough for the stack.
/// Streams (rtcIntersect1M / rtcOccluded1M) measured against loops of single-ray calls on one
/// core (AVX2, 160k triangles, incoherent rays): closest hit 3.7 vs 3.3 Mrays/s, occlusion 15.9
/// vs 9.8 Mrays/s; so the batched calls use streams.
constexpr std::size_t kStreamChunk = 256;

}  // namespace

/// Unit geometric normal of triangle t, (p1 − p0) × (p2 − p0) normalised (+z if degenerate).
static Vec3f unit_face_normal(const scene::Mesh& mesh, uint32_t t) {
    const auto& tri = mesh.triangles[t];
    const Vec3f& p0 = mesh.positions[tri[0]];
    Vec3f n = cross(mesh.positions[tri[1]] - p0, mesh.positions[tri[2]] - p0);
    float len = length(n);
    return len > 0.0f ? n / len : Vec3f{0.0f, 0.0f, 1.0f};
}

struct Tracer::Impl {
    ErrorSink errors;
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    /// Per mesh, the unit geometric normal of every triangle (the cheap hit record's ng).
    std::vector<std::vector<Vec3f>> face_normals;

    /// Throws when Embree reported an error since the last check (called after every device or
    /// scene call of the build, never from inside a callback).
    void check(const char* what) {
        RTCError code;
        std::string message;
        {
            std::lock_guard<std::mutex> lock(errors.mutex);
            code = errors.code;
            message = errors.message;
        }
        if (code == RTC_ERROR_NONE && device) code = rtcGetDeviceError(device);
        if (code == RTC_ERROR_NONE) return;
        ErrorKind kind = code == RTC_ERROR_OUT_OF_MEMORY ? ErrorKind::IO : ErrorKind::Solver;
        throw Error(kind, fmt::format("Embree: {} failed: {}{}{}", what, error_name(code),
                                      message.empty() ? "" : ": ", message));
    }

    ~Impl() {
        if (scene) rtcReleaseScene(scene);
        if (device) rtcReleaseDevice(device);
    }
};

Tracer::Tracer(const scene::Scene& scene) : m_impl(std::make_unique<Impl>()), m_scene(scene) {
    Impl& im = *m_impl;
    const char* config = std::getenv("DELIGHT_EMBREE_CONFIG");  // e.g. "isa=avx2" (README)
    im.device = rtcNewDevice(config);
    if (!im.device) {
        RTCError code = rtcGetDeviceError(nullptr);
        throw Error(config && *config ? ErrorKind::Usage : ErrorKind::Solver,
                    fmt::format("Embree: cannot create a device: {}{}", error_name(code),
                                config && *config ? fmt::format(" (DELIGHT_EMBREE_CONFIG=\"{}\")", config) : std::string()));
    }
    rtcSetDeviceErrorFunction(im.device, embree_error_callback, &im.errors);
    im.check("rtcNewDevice");

    im.scene = rtcNewScene(im.device);
    im.check("rtcNewScene");
    // Robust: watertight edges, so that paths do not leak through shared edges of a mesh.
    rtcSetSceneFlags(im.scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(im.scene, RTC_BUILD_QUALITY_HIGH);
    im.check("scene setup");

    im.face_normals.resize(scene.meshes.size());
    for (std::size_t i = 0; i < scene.meshes.size(); ++i) {
        const scene::Mesh& mesh = scene.meshes[i];
        if (mesh.triangles.empty() || mesh.positions.empty()) continue;  // nothing to hit
        for (const auto& tri : mesh.triangles)
            for (uint32_t v : tri)
                if (v >= mesh.positions.size())
                    throw Error(ErrorKind::Input, mesh.loc,
                                fmt::format("shape '{}': triangle index {} out of range ({} vertices)", mesh.id, v,
                                            mesh.positions.size()));
        RTCGeometry geom = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_TRIANGLE);
        im.check("rtcNewGeometry");
        // Copied rather than shared: Embree reads 16 bytes past the last vertex, which a
        // std::vector<Vec3f> does not promise; Embree pads its own buffers.
        auto* verts = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                                  3 * sizeof(float), mesh.positions.size()));
        auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                   3 * sizeof(uint32_t), mesh.triangles.size()));
        if (!verts || !idx) {
            rtcReleaseGeometry(geom);
            im.check("rtcSetNewGeometryBuffer");
            throw Error(ErrorKind::IO, "Embree: cannot allocate geometry buffers");
        }
        for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
            verts[3 * v + 0] = mesh.positions[v].x;
            verts[3 * v + 1] = mesh.positions[v].y;
            verts[3 * v + 2] = mesh.positions[v].z;
        }
        std::memcpy(idx, mesh.triangles.data(), mesh.triangles.size() * 3 * sizeof(uint32_t));
        auto& fn = im.face_normals[i];
        fn.resize(mesh.triangles.size());
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t) fn[t] = unit_face_normal(mesh, uint32_t(t));
        rtcCommitGeometry(geom);
        rtcAttachGeometryByID(im.scene, geom, unsigned(i));  // geomID = mesh index
        rtcReleaseGeometry(geom);                           // the scene holds it now
        im.check("geometry setup");
    }
    rtcCommitScene(im.scene);
    im.check("rtcCommitScene");
    m_face_normals = im.face_normals.data();

    // Packets where Embree traces 16-wide packets natively, or where fine geometry covers little
    // of the scene (Tracer::packets).
    m_fine_share = fine_share(m_scene);
    m_native16 = rtcGetDeviceProperty(im.device, RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED) != 0;
    m_packets = m_native16 || m_fine_share < kFineShare;
    if (const char* env = std::getenv("DELIGHT_EMBREE_PACKETS"); env && *env) m_packets = std::strcmp(env, "0") != 0;
}

Tracer::~Tracer() = default;

double Tracer::fine_share(const scene::Scene& scene) {
    Bounds3 b;
    for (const auto& mesh : scene.meshes)
        for (const auto& p : mesh.positions) b.expand(p);
    if (!b.valid()) return 0.0;
    const Vec3f e = b.extent();
    const double diag2 = double(e.x) * e.x + double(e.y) * e.y + double(e.z) * e.z;
    const double fine = diag2 * kFineArea;
    double total = 0.0, small = 0.0;
    for (const auto& mesh : scene.meshes)
        for (const auto& t : mesh.triangles) {
            const Vec3f& p0 = mesh.positions[t[0]];
            const double a = 0.5 * double(length(cross(mesh.positions[t[1]] - p0, mesh.positions[t[2]] - p0)));
            if (!std::isfinite(a)) continue;
            total += a;
            if (a < fine) small += a;
        }
    return total > 0.0 ? small / total : 0.0;
}

void Tracer::complete(Hit& hit) const {
    hit.ng = m_impl->face_normals[hit.shape][hit.triangle];
    surface(hit);
    const scene::Mesh& mesh = m_scene.meshes[hit.shape];
    const auto& tri = mesh.triangles[hit.triangle];
    if (!mesh.uvs.empty()) {
        const float b0 = 1.0f - hit.b1 - hit.b2;
        hit.uv = mesh.uvs[tri[0]] * b0 + mesh.uvs[tri[1]] * hit.b1 + mesh.uvs[tri[2]] * hit.b2;
    } else {
        hit.uv = {0.0f, 0.0f};
    }
}

namespace {
inline void read_hit(const RTCRayHit& e, Hit& hit) {
    hit = Hit{};
    if (e.hit.geomID == RTC_INVALID_GEOMETRY_ID) return;
    hit.valid = true;
    hit.shape = e.hit.geomID;
    hit.triangle = e.hit.primID;
    hit.t = e.ray.tfar;
    hit.b1 = e.hit.u;
    hit.b2 = e.hit.v;
}
}  // namespace

Hit Tracer::intersect(const TRay& ray, bool full) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh;
    to_embree(ray, rh);
    rtcIntersect1(m_impl->scene, &ctx, &rh);
    Hit hit;
    read_hit(rh, hit);
    if (!hit.valid) return hit;
    if (full) complete(hit);
    else hit.ng = m_impl->face_normals[hit.shape][hit.triangle];
    return hit;
}

bool Tracer::occluded(const TRay& ray) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay r;
    to_embree(ray, r);
    rtcOccluded1(m_impl->scene, &ctx, &r);
    return r.tfar < 0.0f;  // Embree sets tfar to −inf on a hit
}

void Tracer::intersect(std::span<const TRay> rays, std::span<Hit> hits, bool full, bool coherent) const {
    if (hits.size() != rays.size())
        throw Error(ErrorKind::Usage, fmt::format("Tracer::intersect: {} rays but {} hits", rays.size(), hits.size()));
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    if (coherent) ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) RTCRayHit buf[kStreamChunk];
    for (std::size_t base = 0; base < rays.size(); base += kStreamChunk) {
        std::size_t n = std::min(kStreamChunk, rays.size() - base);
        for (std::size_t i = 0; i < n; ++i) to_embree(rays[base + i], buf[i]);
        rtcIntersect1M(m_impl->scene, &ctx, buf, unsigned(n), sizeof(RTCRayHit));
        for (std::size_t i = 0; i < n; ++i) {
            Hit& h = hits[base + i];
            read_hit(buf[i], h);
            if (!h.valid) continue;
            if (full) complete(h);
            else h.ng = m_impl->face_normals[h.shape][h.triangle];
        }
    }
}

// RayBatch writes Embree's records itself: 16-byte blocks (org, tnear | dir, time | tfar, mask,
// id, flags | Ng, u | v, primID, geomID, instID).
static_assert(sizeof(RTCRay) == 48 && offsetof(RTCRay, tnear) == 12 && offsetof(RTCRay, time) == 28 &&
              offsetof(RTCRay, tfar) == 32 && offsetof(RTCRay, mask) == 36 && offsetof(RTCRay, id) == 40 &&
              offsetof(RTCRay, flags) == 44);
static_assert(sizeof(RTCRayHit) == 80 && offsetof(RTCRayHit, hit) == 48 && offsetof(RTCHit, u) == 12 &&
              offsetof(RTCHit, v) == 16 && offsetof(RTCHit, primID) == 20 && offsetof(RTCHit, geomID) == 24 &&
              offsetof(RTCHit, instID) == 28 && RTC_INVALID_GEOMETRY_ID == ~0u);

void Tracer::occluded(RayBatch& b, Order order) const {
    if (b.m_n == 0) return;
    if (b.m_stride != 3) throw Error(ErrorKind::Usage, "Tracer::occluded: the RayBatch was made for closest hits");
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    if (packets_for(order)) ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    rtcOccluded1M(m_impl->scene, &ctx, reinterpret_cast<RTCRay*>(b.m_data.data()), unsigned(b.m_n), sizeof(RTCRay));
}

void Tracer::intersect(RayBatch& b, Order order) const {
    if (b.m_n == 0) return;
    if (b.m_stride != 5) throw Error(ErrorKind::Usage, "Tracer::intersect: the RayBatch was made without room for hits");
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    if (packets_for(order)) ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    rtcIntersect1M(m_impl->scene, &ctx, reinterpret_cast<RTCRayHit*>(b.m_data.data()), unsigned(b.m_n), sizeof(RTCRayHit));
}

void Tracer::intersect(RayBatch& b, std::span<const uint32_t> sequence, Order order) const {
    if (sequence.empty()) return;
    if (b.m_stride != 5) throw Error(ErrorKind::Usage, "Tracer::intersect: the RayBatch was made without room for hits");
    if (sequence.size() > b.m_n)
        throw Error(ErrorKind::Usage, fmt::format("Tracer::intersect: {} rays in the sequence, {} in the batch", sequence.size(), b.m_n));
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    if (packets_for(order)) ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    thread_local std::vector<RTCRayHit*> ptrs;
    ptrs.resize(sequence.size());
    RTCRayHit* base = reinterpret_cast<RTCRayHit*>(b.m_data.data());
    for (std::size_t i = 0; i < sequence.size(); ++i) {
        if (sequence[i] >= b.m_n)
            throw Error(ErrorKind::Usage, fmt::format("Tracer::intersect: place {} in the sequence, {} rays in the batch", sequence[i], b.m_n));
        ptrs[i] = base + sequence[i];
    }
    rtcIntersect1Mp(m_impl->scene, &ctx, ptrs.data(), unsigned(ptrs.size()));
}

void Tracer::occluded(std::span<const TRay> rays, std::span<uint8_t> result, bool coherent) const {
    if (result.size() != rays.size())
        throw Error(ErrorKind::Usage,
                    fmt::format("Tracer::occluded: {} rays but {} results", rays.size(), result.size()));
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    if (coherent) ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) RTCRay buf[kStreamChunk];
    for (std::size_t base = 0; base < rays.size(); base += kStreamChunk) {
        std::size_t n = std::min(kStreamChunk, rays.size() - base);
        for (std::size_t i = 0; i < n; ++i) to_embree(rays[base + i], buf[i]);
        rtcOccluded1M(m_impl->scene, &ctx, buf, unsigned(n), sizeof(RTCRay));
        for (std::size_t i = 0; i < n; ++i) result[base + i] = buf[i].tfar < 0.0f ? 1 : 0;
    }
}

}  // namespace delight::trace
