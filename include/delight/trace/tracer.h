#pragma once
/// The one facade over Embree 3: every shape of a scene in one BVH; closest-hit and occlusion
/// queries, single and batched; thread-safe after construction.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <span>

#include <vector>

#include "delight/core/math.h"
#include "delight/core/simd.h"
#include "delight/scene/scene.h"

namespace delight::trace {

/// A ray for the tracer (float, as Embree).
struct TRay {
    Vec3f o, d;             ///< origin, direction (need not be unit; t is in units of |d|)
    float tmin = 0.0f, tmax = INFINITY;
};

/// A closest hit.
struct Hit {
    bool valid = false;
    uint32_t shape = 0;     ///< index into Scene::meshes
    uint32_t triangle = 0;  ///< triangle within that mesh
    float t = INFINITY;
    float b1 = 0, b2 = 0;   ///< barycentrics: p = (1−b1−b2)·v0 + b1·v1 + b2·v2
    Vec3f p;                ///< position (interpolated on the triangle, not o + t·d)
    Vec3f ng;               ///< geometric normal, unit, from the winding (v1−v0)×(v2−v0)
    Vec3f ns;               ///< shading normal, unit (= ng for flat shapes)
    Vec2f uv;               ///< interpolated uv (0 when the mesh has none)
};

/// Rays (and, after a closest-hit query, their hits) stored as Embree's own RTCRay / RTCRayHit
/// records, which its streams read and write in place: no conversion on the way in or out
/// (tracer.cpp checks the layout). Filled one ray at a time, four lanes from one origin (a lane
/// pushed inactive is skipped by Embree, tnear > tfar, and reads back as "not visible, no
/// hit"), or the active lanes of eight, packed.
/// Reused buffers: clear() keeps the memory.
class RayBatch {
public:
    /// With `hits`, room for closest hits (reset on every push).
    explicit RayBatch(bool hits = false) : m_stride(hits ? 5 : 3) {}
    void clear() { m_n = 0; }
    std::size_t size() const { return m_n; }
    /// Appends four rays leaving o along (dx, dy, dz)[l], over [0, tmax[l]]; inactive where
    /// active[l] is 0.
    void push4(const Vec3f& o, simd::v4f dx, simd::v4f dy, simd::v4f dz, simd::v4f tmax, simd::v4i active) {
        using namespace simd;
        if (m_n + 4 > m_cap) grow(m_n + 4);
        const v4f org{o.x, o.y, o.z, 0.0f};
        // Lanes to records by one 4×4 transpose: row l = (dir_x, dir_y, dir_z, time = 0) of ray l;
        // and (tfar, mask = all, id = 0, flags = 0) by a second.
        v4f d0 = dx, d1 = dy, d2 = dz, d3{};
        transpose4(d0, d1, d2, d3);
        v4f t0 = select(active, tmax, v4f{} - 1.0f), t1 = bits(v4u{} + ~0u), t2{}, t3{};
        transpose4(t0, t1, t2, t3);
        const v4f dir[4] = {d0, d1, d2, d3}, far[4] = {t0, t1, t2, t3};
        v4f* r = m_data.data() + m_n * m_stride;
        for (int l = 0; l < 4; ++l, r += m_stride) {
            r[0] = org;     // org_x, org_y, org_z, tnear = 0
            r[1] = dir[l];
            r[2] = far[l];
            if (m_stride == 5) r[4] = bits(v4u{0u, 0u, ~0u, ~0u});  // v, primID, geomID, instID = invalid
        }
        m_n += 4;
    }
    /// Appends only the active lanes of eight rays, in lane order (lane l leaving from
    /// `below[l] ? o_below : o`): no inactive rays for Embree to carry in its packets. Returns
    /// how many; visible8_packed reads their answers back into their lanes.
    std::size_t push8_packed(const Vec3f& o, const Vec3f& o_below, simd::v8f dx, simd::v8f dy, simd::v8f dz,
                             simd::v8f tmax, simd::v8i active, simd::v8i below) {
        using namespace simd;
        if (m_n + 9 > m_cap) grow(m_n + 9);  // one spare record: visible8_packed may look one past the end
        const v4f org[2] = {v4f{o.x, o.y, o.z, 0.0f}, v4f{o_below.x, o_below.y, o_below.z, 0.0f}};
        v4f* r = m_data.data() + m_n * m_stride;
        std::size_t k = 0;
        for (int h = 0; h < 2; ++h) {
            v4f d0 = h ? hi(dx) : lo(dx), d1 = h ? hi(dy) : lo(dy), d2 = h ? hi(dz) : lo(dz), d3{};
            transpose4(d0, d1, d2, d3);
            v4f t0 = h ? hi(tmax) : lo(tmax), t1 = bits(v4u{} + ~0u), t2{}, t3{};
            transpose4(t0, t1, t2, t3);
            const v4f dir[4] = {d0, d1, d2, d3}, far[4] = {t0, t1, t2, t3};
            for (int l = 0; l < 4; ++l) {
                // Written whatever the lane; the next active lane writes over an inactive one's.
                v4f* q = r + k * m_stride;
                q[0] = org[below[4 * h + l] ? 1 : 0];
                q[1] = dir[l];
                q[2] = far[l];
                if (m_stride == 5) q[4] = bits(v4u{0u, 0u, ~0u, ~0u});
                k += active[4 * h + l] ? 1 : 0;
            }
        }
        m_n += k;
        return k;
    }
    /// After Tracer::occluded: the lanes of a push8_packed group (its rays from `first`, its
    /// `active` lanes' bits) whose rays reached their tmax unoccluded; inactive lanes: 0.
    simd::v8i visible8_packed(std::size_t first, unsigned active) const {
        simd::v8i v{};
        std::size_t k = first;
        for (int l = 0; l < 8; ++l) {
            const int on = int(active >> l) & 1;
            v[l] = on & int(t(k) >= 0.0f) ? -1 : 0;
            k += std::size_t(on);
        }
        return v;
    }
    /// Appends one ray.
    void push(const TRay& ray) {
        using namespace simd;
        if (m_n + 1 > m_cap) grow(m_n + 1);
        v4f* r = m_data.data() + m_n * m_stride;
        r[0] = v4f{ray.o.x, ray.o.y, ray.o.z, ray.tmin};
        r[1] = v4f{ray.d.x, ray.d.y, ray.d.z, 0.0f};
        r[2] = bits(v4u{0u, ~0u, 0u, 0u});
        r[2][0] = ray.tmax;
        if (m_stride == 5) r[4] = bits(v4u{0u, 0u, ~0u, ~0u});
        ++m_n;
    }
    /// Ray k's tfar: after Tracer::occluded, −∞ where something was in the way (inactive: −1);
    /// after Tracer::intersect, the hit distance.
    float t(std::size_t k) const { return field(k, 2)[0]; }
    /// After Tracer::occluded: rays k..k+3 that reached their tmax unoccluded (inactive: 0).
    simd::v4i visible4(std::size_t k) const { return simd::v4f{t(k), t(k + 1), t(k + 2), t(k + 3)} >= 0.0f; }
    /// After Tracer::intersect: whether ray k hit anything, and what (shape, triangle and
    /// barycentrics, as in a cheap Hit record).
    bool hit(std::size_t k) const { return uint_at(k, 4, 2) != ~0u; }
    uint32_t shape(std::size_t k) const { return uint_at(k, 4, 2); }
    uint32_t triangle(std::size_t k) const { return uint_at(k, 4, 1); }
    /// Embree's geometric normal of the hit, (v1−v0)×(v2−v0) unnormalised: its sign tells front from back.
    Vec3f ng(std::size_t k) const {
        const simd::v4f n = field(k, 3);
        return {n[0], n[1], n[2]};
    }
    float b1(std::size_t k) const { return field(k, 3)[3]; }
    float b2(std::size_t k) const { return field(k, 4)[0]; }
    Vec3f dir(std::size_t k) const {
        const simd::v4f d = field(k, 1);
        return {d[0], d[1], d[2]};
    }
    Vec3f origin(std::size_t k) const {
        const simd::v4f o = field(k, 0);
        return {o[0], o[1], o[2]};
    }
    /// Ray k as pushed (before a query: a closest-hit query shortens its tfar).
    TRay ray(std::size_t k) const { return {origin(k), dir(k), field(k, 0)[3], field(k, 2)[0]}; }
    /// After Tracer::intersect: rays k..k+3 lane by lane — distance, shape (~0u: no hit),
    /// triangle, barycentrics, and whether the ray met the front of what it hit (dir · Ng < 0).
    struct Hits4 {
        simd::v4f t, b1, b2;
        simd::v4u shape, triangle;
        simd::v4i front;
    };
    Hits4 hits4(std::size_t k) const {
        using namespace simd;
        v4f d0 = field(k, 1), d1 = field(k + 1, 1), d2 = field(k + 2, 1), d3 = field(k + 3, 1);  // dir, time
        v4f n0 = field(k, 3), n1 = field(k + 1, 3), n2 = field(k + 2, 3), n3 = field(k + 3, 3);  // Ng, u
        v4f h0 = field(k, 4), h1 = field(k + 1, 4), h2 = field(k + 2, 4), h3 = field(k + 3, 4);  // v, primID, geomID, instID
        transpose4(d0, d1, d2, d3);
        transpose4(n0, n1, n2, n3);
        transpose4(h0, h1, h2, h3);
        Hits4 r;
        r.t = v4f{t(k), t(k + 1), t(k + 2), t(k + 3)};
        r.b1 = n3, r.b2 = h0;
        r.triangle = reinterpret_cast<v4u>(h1), r.shape = reinterpret_cast<v4u>(h2);
        r.front = d0 * n0 + d1 * n1 + d2 * n2 < 0.0f;
        return r;
    }

private:
    friend class Tracer;
    static simd::v4f bits(simd::v4u u) { return reinterpret_cast<simd::v4f>(u); }
    const simd::v4f& field(std::size_t k, int block) const { return m_data[k * m_stride + std::size_t(block)]; }
    uint32_t uint_at(std::size_t k, int block, int lane) const { return reinterpret_cast<const simd::v4u&>(field(k, block))[lane]; }
    void grow(std::size_t n) {
        m_cap = std::max<std::size_t>(n, m_cap * 2);
        m_data.resize(m_cap * m_stride);
    }
    std::size_t m_stride;  // 16-byte blocks a ray: 3 (RTCRay), 5 (RTCRayHit)
    std::size_t m_n = 0, m_cap = 0;
    std::vector<simd::v4f> m_data;  // 16-byte aligned, as Embree asks
};

/// How the rays of a RayBatch go together, which decides how Embree is asked to trace them.
enum class Order {
    None,       ///< no order: an incoherent stream
    OneOrigin,  ///< one origin, directions spread (a texel's shadow rays): packets where Tracer::packets() says they pay
    Sorted,     ///< runs of rays from nearly one origin in nearly one direction: packets where Tracer::packets() says they pay
};

/// Built once from a scene; holds no reference to the scene's vertex arrays after construction
/// besides the scene itself, which must outlive it.
class Tracer {
public:
    explicit Tracer(const scene::Scene& scene);
    ~Tracer();
    Tracer(const Tracer&) = delete;
    Tracer& operator=(const Tracer&) = delete;

    /// Closest hit along the ray within [tmin, tmax]. With `full` false only shape, triangle, t,
    /// barycentrics and the geometric normal are filled (p, ns, uv are not): cheaper.
    Hit intersect(const TRay& ray, bool full = true) const;
    /// True when anything lies along the ray within [tmin, tmax].
    bool occluded(const TRay& ray) const;
    /// Batched closest hits (Embree streams); hits.size() must equal rays.size(). `full` as for
    /// one ray; `coherent`: the rays share an origin or direction (Embree packets them).
    void intersect(std::span<const TRay> rays, std::span<Hit> hits, bool full = true, bool coherent = false) const;
    /// Batched occlusion; result[i] = 1 when occluded. `coherent`: the rays share an origin or
    /// a direction (Embree then traces them as packets).
    void occluded(std::span<const TRay> rays, std::span<uint8_t> result, bool coherent = false) const;

    /// Batched occlusion of a RayBatch in place (one Embree stream, no copy): afterwards
    /// batch.visible4 tells which rays were unoccluded. `order`: how the caller's rays go
    /// together; Order::OneOrigin and Order::Sorted batches are traced as packets (Embree's
    /// coherent flag) where packets() says they pay.
    void occluded(RayBatch& batch, Order order = Order::None) const;
    /// Batched closest hits of a RayBatch made with hits = true, in place (`order` as above).
    void intersect(RayBatch& batch, Order order = Order::None) const;
    /// The same, Embree given the rays in the order `sequence` lists them (each once): rays
    /// sorted for coherence without moving them.
    void intersect(RayBatch& batch, std::span<const uint32_t> sequence, Order order) const;
    /// Whether Order::OneOrigin and Order::Sorted batches go to Embree as packets (its coherent
    /// flag) rather than as incoherent streams. Which is faster depends on the CPU and the scene.
    /// With 16-wide packets (AVX-512, Xeon Skylake-SP) packets won on cbox: a texel's shadow rays
    /// 2× faster, the gather's sorted rays 1.49× the fastest plain way on unsorted rays (Embree
    /// held to AVX2 there: 7.9 as 8-wide packets against 4.9 Mrays/s as a stream). With 8-wide
    /// ones (AVX2, EPYC; delight's own E_d and gather, `bench_irradiance --only ed-delight` and
    /// `--only gather-delight` with DELIGHT_EMBREE_PACKETS=1 and 0 in turn, and recover's
    /// report.json) they won where the scene's fine triangles cover little of it and lost where a
    /// fine mesh spreads over much of it (fine_share: the share of the surface area in triangles
    /// under kFineArea × the squared diagonal of the scene's bounds):
    ///   scene (fine share)           E_d           gather
    ///   cbox (0)                     +22 %         packets ~1.6× (`bench_irradiance`, both ways)
    ///   terrain, 300 triangles (0)   +2 %          +28 to +32 %
    ///   terrain, 2 500 (0)           +22 %         +7 to +30 %
    ///   room-lights, 67k (0.056)     0 to +25 %    +7 to +26 %
    ///   terrain, 25k (0.273)         −7 %          −1 to −20 %
    ///   terrain, 250k (0.273)        −11 to +8 %   0 to −28 %
    ///   terrain, 1M (0.273)          recover's direct stage 4.39 s as streams, 5.89 as packets
    /// (terrains: bench/scale.py's height field inside four walls). So: packets where Embree
    /// traces 16-wide packets natively or the fine share is under kFineShare, unless
    /// DELIGHT_EMBREE_PACKETS=0 or 1 says otherwise. A fixed rule of the geometry rather than a
    /// timing, so that one machine always traces a scene the same way.
    bool packets() const { return m_packets; }
    /// The share of the scene's surface area in fine triangles, those of less than kFineArea ×
    /// the squared diagonal of the scene's bounds.
    static double fine_share(const scene::Scene& scene);
    double fine_share() const { return m_fine_share; }
    /// Whether Embree traces 16-wide packets natively on this CPU (AVX-512).
    bool native_packets() const { return m_native16; }
    static constexpr double kFineArea = 1.0 / (128.0 * 128.0);
    /// Between room-lights' 0.056 (packets won) and the terrains' 0.273 (they lost), about their
    /// geometric mean.
    static constexpr double kFineShare = 0.125;

    /// Fills shading normal, uv and position of a hit from (shape, triangle, b1, b2).
    void complete(Hit& hit) const;
    /// The unit geometric normal a cheap hit record gives for this triangle of this shape.
    const Vec3f& face_normal(uint32_t shape, uint32_t triangle) const { return m_face_normals[shape][triangle]; }
    /// Only the position and the shading normal (ns = ng where the mesh has no smooth normals;
    /// ng must be set, as a cheap hit record has it): what a bounce needs, inline.
    void surface(Hit& hit) const {
        const scene::Mesh& mesh = m_scene.meshes[hit.shape];
        const auto& tri = mesh.triangles[hit.triangle];
        const float b0 = 1.0f - hit.b1 - hit.b2;
        hit.p = mesh.positions[tri[0]] * b0 + mesh.positions[tri[1]] * hit.b1 + mesh.positions[tri[2]] * hit.b2;
        hit.ns = hit.ng;
        if (!mesh.normals.empty() && !mesh.face_normals) {
            const Vec3f s = mesh.normals[tri[0]] * b0 + mesh.normals[tri[1]] * hit.b1 + mesh.normals[tri[2]] * hit.b2;
            const float sl = length(s);
            if (sl > 0.0f && std::isfinite(sl)) hit.ns = s / sl;
        }
    }
    /// Offset origin for a ray leaving surface point p with geometric normal ng towards `dir`.
    static Vec3f offset_origin(const Vec3f& p, const Vec3f& ng, const Vec3f& dir) {
        // Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection" (Ray Tracing
        // Gems, ch. 6): move p a fixed number of float ULPs along the normal on the side of `dir`, so
        // the offset scales with the rounding error of p whatever its magnitude; near the origin,
        // where ULPs are tiny, fall back to a small absolute offset. Inline: the light tracer and
        // the estimators call it once per ray.
        const Vec3f n = dot(ng, dir) < 0.0f ? -ng : ng;
        Vec3f out;
        for (int a = 0; a < 3; ++a) {
            const float pa = p[a], na = n[a];
            const int32_t of = int32_t(kOffsetIntScale * na);
            const int32_t bits = std::bit_cast<int32_t>(pa);
            const float pi = std::bit_cast<float>(bits + (pa < 0.0f ? -of : of));
            out[a] = std::abs(pa) < kOffsetNear ? pa + kOffsetFloatScale * na : pi;
        }
        return out;
    }
    /// The same rule eight lanes at a time, n already on the side the rays leave by (lane l
    /// equals offset_origin(p[l], n[l], n[l])).
    static void offset_origin8(const simd::v8f (&p)[3], const simd::v8f (&n)[3], simd::v8f (&out)[3]) {
        using namespace simd;
        for (int a = 0; a < 3; ++a) {
            const v8i of = to_int(kOffsetIntScale * n[a]);
            const v8i bits = reinterpret_cast<v8i>(p[a]);
            const v8f pi = reinterpret_cast<v8f>(bits + select(p[a] < 0.0f, -of, of));
            const v8f abs_p = reinterpret_cast<v8f>(bits & int32_t(0x7fffffff));
            out[a] = select(abs_p < kOffsetNear, p[a] + kOffsetFloatScale * n[a], pi);
        }
    }
    static constexpr float kOffsetNear = 1.0f / 32.0f;         ///< below this |p|, an absolute offset
    static constexpr float kOffsetFloatScale = 1.0f / 65536.0f;  ///< the absolute offset per unit normal
    static constexpr float kOffsetIntScale = 256.0f;             ///< ULPs per unit normal
    const scene::Scene& scene() const { return m_scene; }

private:
    bool packets_for(Order order) const {
        return order != Order::None && m_packets;
    }
    struct Impl;
    std::unique_ptr<Impl> m_impl;
    const scene::Scene& m_scene;
    bool m_packets = false;
    double m_fine_share = 0.0;
    bool m_native16 = false;
    const std::vector<Vec3f>* m_face_normals = nullptr;  // m_impl's, per shape, for inline face_normal()
};

}  // namespace delight::trace
