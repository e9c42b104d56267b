// Light tracing with texel accumulation (METHOD step 8a): photons leave the emitters in
// proportion to their power, every hit on a textured surface deposits its flux in the texel hit,
// and diffuse bounces carry it on with the current albedo.
#include "delight/light/light_tracer.h"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <span>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/task_arena.h>

#include "delight/core/error.h"
#include "delight/core/huge_pages.h"
#include "delight/core/parallel.h"
#include "delight/core/random.h"
#include "delight/core/simd.h"
#include "photon_emitter.h"
#include "sampling.h"

namespace delight::light {

namespace {

/// Photons per work item. A work item is the unit of determinism (its photons are traced in a
/// fixed order whatever thread runs it) and of the wavefront batches; 2^14 rays per batch keep
/// Embree's stream calls busy while the item's state (~2 MB) stays in L2/L3.
constexpr uint64_t kItemPhotons = uint64_t(1) << 14;

/// Fixed-point units given to the largest possible photon weight W_max (flux × N). All N photons'
/// first hits together carry at most W_max into any one texel, whatever N, so direct light uses at
/// most 2^56 of the 2^63 range; the other 2^7 are headroom for indirect light (repeated deposits of
/// one photon; Russian roulette's 1/q). Deposits saturate rather than wrap; for non-negative
/// values saturating addition is still associative, so the bytes stay thread-count independent.
/// Resolution: one photon's full flux is 2^56 / N units, 7·10^7 at N = 10^9.
constexpr double kFixedRange = 0x1p56;

inline int64_t add_saturating(int64_t a, int64_t b) {
    int64_t s;
    return __builtin_add_overflow(a, b, &s) ? INT64_MAX : s;
}

/// Rounds a deposit (in fixed-point units) to an integer; NaN and negatives deposit nothing.
inline int64_t to_fixed(float v) {
    if (!(v > 0.0f)) return 0;
    if (v >= 0x1p62f) return INT64_MAX;
    return int64_t(v + 0.5f);  // round half up; inline, unlike llrintf (a libm call)
}

/// Per-shape data the inner loop needs, resolved once.
struct ShapeInfo {
    const atlas::Atlas* atlas = nullptr;  // null: no texture, the path ends here
    const image::Image* albedo = nullptr;
    bool twosided = false;
    const Vec3f* side = nullptr;  // two-sided: the texels' shading normals, on the side each is recovered on (bake::choose_sides)
    uint64_t base = 0;  // first slot of its texels in the accumulator (6 int64 per texel)
    const scene::Mesh* mesh = nullptr;
    uint32_t first_tri = 0, tri_count = 0;  // its triangles' place in Context::tris (textured shapes only)
    float size = 0.0f;                      // its atlas's size
    bool smooth = false;                    // vertex normals interpolated (else ns = ng)
};

/// One triangle of a textured shape, flattened for the hit stage: the face normal (as
/// Tracer::face_normal), the atlas uv of its corners in texels (uv × size) and its vertices'
/// indices. One cache line, where the texel of a hit took three dependent reads.
struct alignas(64) TexTri {
    float ng[3];
    float u[3], v[3];
    uint32_t vertex[3];
};

/// Up to eight hits, lane by lane: the wavefront's rays i … i+7 in the order made, or the
/// one-by-one path's one hit in lane 0. What Embree's cheap record gives (shape ~0u: no hit),
/// and the ray's direction.
struct HitLanes {
    simd::v8u shape, tri;
    simd::v8f b1, b2, dx, dy, dz;
};

/// What texels8 finds of eight hits: the texel each deposits in (−1: the path ends there with
/// no deposit), the cosine with the geometric normal and the normal itself.
struct TexelLanes {
    simd::v8i texel;
    simd::v8f cos_g, ngx, ngy, ngz;
};

/// State of one light path between two hits.
struct PathState {
    Color base{0.f};        // the photon's flux in fixed-point units
    Color throughput{1.f};  // product of albedos (÷ roulette survival), relative to emission
    Pcg32 rng;
    int bounces = 0;        // diffuse bounces so far
};

/// Accumulates straight into a per-thread array of slots.
struct DirectSink {
    int64_t* acc;
    void add(uint64_t slot, const Color& v) const {
        for (int c = 0; c < 3; ++c) acc[slot + c] = add_saturating(acc[slot + c], to_fixed(v[c]));
    }
    /// A deposit's 3 values span 24 bytes, which cross a cache line at some texels: both lines.
    [[gnu::always_inline]] void prefetch(uint64_t slot) const {
        __builtin_prefetch(acc + slot, 1);
        __builtin_prefetch(acc + slot + 2, 1);
    }
};

/// One deposit kept for later (the low-memory path).
struct Record {
    uint64_t slot;
    int64_t v[3];
};
constexpr int kStripes = 64;  // slot ranges merged in parallel in the low-memory path

/// Appends deposits to per-stripe lists (the low-memory path).
struct RecordSink {
    std::vector<Record>* stripes;  // kStripes lists
    uint64_t stripe_slots;
    void add(uint64_t slot, const Color& v) const {
        Record r{slot, {to_fixed(v.x), to_fixed(v.y), to_fixed(v.z)}};
        stripes[std::min<uint64_t>(slot / stripe_slots, kStripes - 1)].push_back(r);
    }
    void prefetch(uint64_t) const {}
};

struct RaySorter;

/// The paths of a wave that bounce, waiting for their new rays (bounce8): the surface point,
/// the shading and geometric normals (both turned to the side the photon came from), the two
/// uniform numbers of the direction and the path's place in the wave. Lanes of eight.
struct Bounces {
    std::vector<float> px, py, pz, nx, ny, nz, gx, gy, gz, u1, u2;
    std::vector<uint32_t> index;
    std::size_t n = 0;

    void reserve(std::size_t m) {
        m = (m + 7) / 8 * 8;
        for (auto* v : {&px, &py, &pz, &nx, &ny, &nz, &gx, &gy, &gz, &u1, &u2}) v->resize(m);
        index.resize(m);
    }
    void push(const Vec3f& p, const Vec3f& ns, const Vec3f& ng, float a, float b, uint32_t i) {
        px[n] = p.x, py[n] = p.y, pz[n] = p.z;
        nx[n] = ns.x, ny[n] = ns.y, nz[n] = ns.z;
        gx[n] = ng.x, gy[n] = ng.y, gz[n] = ng.z;
        u1[n] = a, u2[n] = b;
        index[n] = i;
        ++n;
    }
    /// Fills the last lanes up to a multiple of eight with a harmless bounce (results unused).
    void pad() {
        for (std::size_t k = n; k % 8 != 0; ++k) {
            px[k] = py[k] = pz[k] = 0.0f;
            nx[k] = ny[k] = gx[k] = gy[k] = 0.0f;
            nz[k] = gz[k] = 1.0f;
            u1[k] = u2[k] = 0.5f;
            index[k] = 0;
        }
    }
};

/// Lanes j … j+7 of `b`: the cosine-distributed direction about the shading normal and the
/// offset origin (Tracer::offset_origin's rule) of each bounce, as new rays; ok[l] = 0 where a
/// tilted shading normal put the direction below the surface (that part of the lobe is lost, not
/// leaked). Eight at a time: this float work was about a third of the light tracer's own time
/// done one path at a time. The one-by-one path uses it too (one lane), so both give the same bytes.
void bounce8(const Bounces& b, std::size_t j, trace::TRay* out, int32_t* ok) {
    using namespace simd;
    const v8f p[3] = {load8(&b.px[j]), load8(&b.py[j]), load8(&b.pz[j])};
    const v8f nx = load8(&b.nx[j]), ny = load8(&b.ny[j]), nz = load8(&b.nz[j]);
    const v8f g[3] = {load8(&b.gx[j]), load8(&b.gy[j]), load8(&b.gz[j])};
    v8f lx, ly, lz;
    detail::cosine_hemisphere8(load8(&b.u1[j]), load8(&b.u2[j]), &lx, &ly, &lz);
    // Frame(ns) (the branchless basis of Frame), sign = copysign(1, nz).
    const v8i sign_bit = reinterpret_cast<v8i>(nz) & int32_t(0x80000000u);
    const v8f sign = reinterpret_cast<v8f>(reinterpret_cast<v8i>(v8f{} + 1.0f) | sign_bit);
    const v8f a = -1.0f / (sign + nz), bb = nx * ny * a;
    const v8f sx = 1.0f + sign * nx * nx * a, sy = sign * bb, sz = -sign * nx;
    const v8f tx = bb, ty = sign + ny * ny * a, tz = -ny;
    v8f w[3] = {sx * lx + tx * ly + nx * lz, sy * lx + ty * ly + ny * lz, sz * lx + tz * ly + nz * lz};
    const v8f len = simd::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    for (v8f& c : w) c = c / len;
    const v8i valid = (w[0] * g[0] + w[1] * g[1] + w[2] * g[2]) > 0.0f;
    // Offset origin: the direction is on the side of g wherever it counts (the valid lanes).
    v8f o[3];
    trace::Tracer::offset_origin8(p, g, o);
    for (int l = 0; l < 8; ++l) {
        trace::TRay& r = out[l];
        r.o = {o[0][l], o[1][l], o[2][l]};
        r.d = {w[0][l], w[1][l], w[2][l]};
        r.tmin = 0.0f;
        r.tmax = INFINITY;
        ok[l] = valid[l];
    }
}

/// Everything shared read-only by the workers.
struct Context {
    const trace::Tracer* tracer = nullptr;
    const PhotonEmitter* emitter = nullptr;
    const RaySorter* sorter = nullptr;
    std::vector<ShapeInfo> shapes;
    std::vector<TexTri> tris;  // the textured shapes' triangles (ShapeInfo::first_tri)
    uint64_t photons = 0;
    uint64_t seed_key = 0;
    float units_per_weight = 0;  // fixed-point units of one photon's weight: kFixedRange / (W_max · N)
    int max_bounces = -1, rr_bounces = 3;

    /// Starts photon `index` (global): its own RNG stream, keyed by (seed, photon), so that
    /// batched and one-at-a-time tracing use the same numbers. A photon from an area emitter is
    /// pushed to `out` (at wave place `place`) for bounce8 to make its ray, as a bounce off the
    /// emitter (cosine about its normal; `emitted` then takes it), and true returned; any other's
    /// ray is set in `ray`.
    bool start(uint64_t index, PathState& st, Bounces& out, uint32_t place, trace::TRay& ray) const {
        st.rng = Pcg32(mix64(seed_key ^ mix64(index)), mix64(index + seed_key));
        PhotonEmitter::AreaStart area;
        Color weight;
        const bool from_area = emitter->sample(st.rng, area, ray, weight);
        st.base = weight * units_per_weight;
        st.throughput = Color{1.f};
        st.bounces = 0;
        if (from_area) out.push(area.p, area.n, area.n, area.u1, area.u2, place);
        return from_area;
    }
    /// An area photon's first ray, lane j of bounce8 over the starts: a direction that rounding
    /// put at or below the emitter's plane (the rim of the lobe) still leaves, its origin offset
    /// to the side it goes (bounce8 drops such directions for a bounce).
    static trace::TRay emitted(const Bounces& b, std::size_t j, const trace::TRay& r, int32_t ok) {
        if (ok) return r;
        trace::TRay out = r;
        out.o = trace::Tracer::offset_origin({b.px[j], b.py[j], b.pz[j]}, {b.gx[j], b.gy[j], b.gz[j]}, r.d);
        return out;
    }

    /// Accumulator slot of a deposit: 6 per texel, direct RGB then indirect RGB.
    static uint64_t slot(const ShapeInfo& si, long texel, bool indirect) { return (si.base + uint64_t(texel)) * 6 + (indirect ? 3 : 0); }

    /// The first half of the hit stage, eight hits at a time (lanes [0, lanes)): the texel that
    /// receives each one's flux (−1 where the path ends with no deposit: no hit, a shape with no
    /// texture, the back of a one-sided surface, an exactly grazing hit), and a prefetch of the
    /// accumulator lines (and albedo) each will touch: the deposits go to random texels of a
    /// buffer far larger than the caches, and their misses cost more than the rest of a hit's
    /// work. `indirect`: the paths have bounced (every path of a wave has, or none).
    template <class Sink>
    [[gnu::always_inline]] void texels8(const HitLanes& h, std::size_t lanes, bool indirect, const Sink& sink, TexelLanes& t) const {
        using namespace simd;
        static constexpr TexTri kNone{};
        v8f ng[3], u[3], v[3], size{};
        v8i twosided{}, has{};
        for (std::size_t l = 0; l < 8; ++l) {
            const TexTri* r = &kNone;
            if (l < lanes && h.shape[l] != ~0u) {
                const ShapeInfo& si = shapes[h.shape[l]];
                if (si.atlas && h.tri[l] < si.tri_count) {
                    r = &tris[si.first_tri + h.tri[l]];
                    size[l] = si.size;
                    twosided[l] = si.twosided ? -1 : 0;
                    has[l] = -1;
                }
            }
            for (int c = 0; c < 3; ++c) ng[c][l] = r->ng[c], u[c][l] = r->u[c], v[c][l] = r->v[c];
        }
        // Back of a one-sided surface: absorbed, as Mitsuba's one-sided diffuse is black there.
        // Exactly grazing hits carry no flux across the surface either.
        const v8f cos_g = -(h.dx * ng[0] + h.dy * ng[1] + h.dz * ng[2]);
        const v8f b0 = 1.0f - h.b1 - h.b2;
        const v8f uu = u[0] * b0 + u[1] * h.b1 + u[2] * h.b2, vv = v[0] * b0 + v[1] * h.b1 + v[2] * h.b2;
        const v8i x = to_int(uu), y = to_int(vv), n = to_int(size);  // NaN and out of range: INT_MIN
        const v8i in = has & ((cos_g > 0.0f) | (twosided & (cos_g < 0.0f))) & (x >= 0) & (y >= 0) & (x < n) & (y < n);
        t.texel = select(in, reinterpret_cast<v8i>(reinterpret_cast<v8u>(y) * reinterpret_cast<v8u>(n) + reinterpret_cast<v8u>(x)), v8i{} - 1);
        t.cos_g = cos_g;
        t.ngx = ng[0], t.ngy = ng[1], t.ngz = ng[2];
        for (unsigned m = mask_bits(in); m; m &= m - 1) {
            const int l = __builtin_ctz(m);
            const ShapeInfo& si = shapes[h.shape[l]];
            sink.prefetch(slot(si, t.texel[l], indirect));
            if (si.albedo) __builtin_prefetch(si.albedo->data().data() + std::size_t(t.texel[l]) * std::size_t(si.albedo->channels()));
        }
    }

    /// The second half: what happens at each hit with a texel (texels8): the deposit, then
    /// absorption or a bounce. The path of lane l is states[l]; one that goes on is pushed to
    /// `out` (at wave place place0 + l) for bounce8 to give its ray; its RNG has drawn the
    /// direction's two numbers and, past rr_bounces, survived Russian roulette. The hit's
    /// position and shading normal are made only for those, eight lanes at a time.
    template <class Sink>
    [[gnu::always_inline]] void deposits8(const HitLanes& h, const TexelLanes& t, std::size_t lanes, PathState* states, const Sink& sink,
                                          Bounces& out, uint32_t place0) const {
        using namespace simd;
        v8f r1{}, r2{};
        unsigned go = 0;
        for (unsigned m = mask_bits(t.texel >= 0) & ((1u << lanes) - 1u); m; m &= m - 1) {
            const int l = __builtin_ctz(m);
            const ShapeInfo& si = shapes[h.shape[l]];
            const long texel = t.texel[l];
            PathState& st = states[l];
            // A two-sided texel counts the light arriving on the side it is recovered on; the path
            // goes on from either side.
            if (!si.side || h.dx[l] * si.side[texel].x + h.dy[l] * si.side[texel].y + h.dz[l] * si.side[texel].z < 0.0f)
                sink.add(slot(si, texel, st.bounces > 0), st.base * st.throughput);
            if (!si.albedo) continue;
            if (max_bounces >= 0 && st.bounces >= max_bounces) continue;
            st.throughput *= si.albedo->rgb_at(std::size_t(texel));  // texel = y · size + x
            if (!(max_component(st.throughput) > 0.0f)) continue;
            r1[l] = st.rng.next_float();
            r2[l] = st.rng.next_float();
            // Roulette before the direction is known: a path whose direction falls below the
            // surface ends there anyway, so the numbers drawn and the outcome are those of
            // roulette after it.
            if (st.bounces >= rr_bounces) {
                const float q = std::min(max_component(st.throughput), 0.95f);
                if (!(st.rng.next_float() < q)) continue;
                st.throughput = st.throughput / q;
            }
            go |= 1u << l;
        }
        if (!go) return;
        // The hit's position, and its shading normal where the mesh has vertex normals.
        v8f p[3][3] = {}, n[3][3] = {};  // lanes that stop: zeros, unused
        v8i smooth{};
        for (unsigned m = go; m; m &= m - 1) {
            const int l = __builtin_ctz(m);
            const ShapeInfo& si = shapes[h.shape[l]];
            const TexTri& r = tris[si.first_tri + h.tri[l]];
            for (int k = 0; k < 3; ++k) {
                const Vec3f& q = si.mesh->positions[r.vertex[k]];
                p[k][0][l] = q.x, p[k][1][l] = q.y, p[k][2][l] = q.z;
            }
            if (si.smooth) {
                smooth[l] = -1;
                for (int k = 0; k < 3; ++k) {
                    const Vec3f& q = si.mesh->normals[r.vertex[k]];
                    n[k][0][l] = q.x, n[k][1][l] = q.y, n[k][2][l] = q.z;
                }
            }
        }
        const v8f b0 = 1.0f - h.b1 - h.b2;
        v8f pos[3], s[3];
        for (int c = 0; c < 3; ++c) {
            pos[c] = p[0][c] * b0 + p[1][c] * h.b1 + p[2][c] * h.b2;
            s[c] = n[0][c] * b0 + n[1][c] * h.b1 + n[2][c] * h.b2;
        }
        const v8f sl = simd::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
        const v8i use = smooth & (sl > 0.0f) & (sl < INFINITY);
        // Reflect on the side the photon arrived from.
        const v8f flip = select(t.cos_g < 0.0f, v8f{} - 1.0f, v8f{} + 1.0f);
        const v8f len = select(use, sl, v8f{} + 1.0f);
        const v8f g[3] = {t.ngx * flip, t.ngy * flip, t.ngz * flip};
        v8f ns[3];
        for (int c = 0; c < 3; ++c) ns[c] = select(use, s[c] / len * flip, g[c]);
        for (unsigned m = go; m; m &= m - 1) {
            const int l = __builtin_ctz(m);
            out.push({pos[0][l], pos[1][l], pos[2][l]}, {ns[0][l], ns[1][l], ns[2][l]}, {g[0][l], g[1][l], g[2][l]}, r1[l], r2[l],
                     place0 + uint32_t(l));
        }
    }
};

/// Reused buffers of one worker thread (no allocation per work item).
struct Scratch {
    Bounces bounces;
    trace::RayBatch batch{true}, next_batch{true};  // a wave's rays as made, in Embree's records (and their hits)
    std::vector<PathState> states;
    std::vector<uint32_t> order, keys, counts;
    std::vector<trace::TRay> others;  // first rays of photons not from area emitters
    std::vector<uint8_t> from_area;
    LightTracerPhases phases;  // this thread's time by phase, over its work items
};

/// Adds the time since the last call to one phase (a steady clock read per call).
struct PhaseClock {
    std::chrono::steady_clock::time_point last = std::chrono::steady_clock::now();
    void to(double& phase) {
        const auto now = std::chrono::steady_clock::now();
        phase += std::chrono::duration<double>(now - last).count();
        last = now;
    }
};

/// Orders a wave of rays so that neighbours in the order leave nearby points in nearby
/// directions, which lets Embree trace them as packets (where Tracer::packets says they pay): a
/// counting sort on the top bits of a 6D Morton code of the origin (3 bits an axis, in the scene's bounds) and the unit direction (3
/// bits a component). About 16 rays a cell, at most 2^12 cells. The order changes nothing but
/// speed: each path keeps its own RNG and the deposits are integers, summed in any order to the
/// same bytes. (cbox, 12.4M light-tracer rays in waves of 16384: Embree ran them 1.5-2x faster
/// sorted, as packets, than as an incoherent stream in the order they were made.)
struct RaySorter {
    Vec3f lo{0.f}, scale{0.f};  // origin → [0, 8) an axis

    explicit RaySorter(const Bounds3& b) {
        if (!b.valid()) return;
        lo = b.lo;
        const Vec3f e = b.extent();
        for (int a = 0; a < 3; ++a) scale[a] = e[a] > 0.0f ? 8.0f / e[a] : 0.0f;
    }
    static uint32_t q3(float v) { return v >= 7.0f ? 7u : (v > 0.0f ? uint32_t(v) : 0u); }  // NaN → 0
    /// 18-bit key: at each of the 3 bit levels (most significant first) the bits of d.z, d.y,
    /// d.x, o.z, o.y, o.x.
    uint32_t key(const Vec3f& o, const Vec3f& d) const {
        static constexpr uint32_t kSpread[8] = {0, 1, 1u << 6, (1u << 6) | 1, 1u << 12, (1u << 12) | 1, (1u << 12) | (1u << 6), (1u << 12) | (1u << 6) | 1};
        uint32_t k = 0;
        for (int a = 0; a < 3; ++a) {
            k |= kSpread[q3((o[a] - lo[a]) * scale[a])] << a;
            k |= kSpread[q3((d[a] + 1.0f) * 4.0f)] << (3 + a);
        }
        return k;
    }
    /// key() of rays k … k+7 of `batch`, lane by lane (the same integers).
    simd::v8i key8(const trace::RayBatch& batch, std::size_t k) const {
        using namespace simd;
        v8f c[6];
        for (int l = 0; l < 8; ++l) {
            const Vec3f o = batch.origin(k + std::size_t(l)), d = batch.dir(k + std::size_t(l));
            for (int a = 0; a < 3; ++a) c[a][l] = (o[a] - lo[a]) * scale[a], c[3 + a][l] = (d[a] + 1.0f) * 4.0f;
        }
        v8i key{};
        for (int a = 0; a < 6; ++a) {
            // q3: 7 at or above 7, the integer part in (0, 7), 0 at or below 0 and for NaN.
            const v8i q = select(c[a] >= 7.0f, v8i{} + 7, select(c[a] > 0.0f, to_int(c[a]), v8i{}));
            const v8i spread = (q & 1) | ((q & 2) << 5) | ((q & 4) << 10);
            key |= spread << a;  // o.x, o.y, o.z, d.x, d.y, d.z at bits 0 … 5 of each level
        }
        return key;
    }
    /// sc.order[0, n): the places of the n rays of `batch` in sorted order (stable).
    void sort(const trace::RayBatch& batch, std::size_t n, Scratch& sc) const {
        int bits = 0;
        while (bits < 12 && (std::size_t(16) << (bits + 1)) <= n) ++bits;
        sc.order.resize(n);
        if (bits == 0) {
            for (std::size_t i = 0; i < n; ++i) sc.order[i] = uint32_t(i);
            return;
        }
        sc.keys.resize(n);
        sc.counts.assign((std::size_t(1) << bits) + 1, 0);
        std::size_t i = 0;
        for (; i + 8 <= n; i += 8) {
            const simd::v8i k8 = key8(batch, i) >> (18 - bits);
            for (int l = 0; l < 8; ++l) {
                sc.keys[i + std::size_t(l)] = uint32_t(k8[l]);
                ++sc.counts[std::size_t(k8[l]) + 1];
            }
        }
        for (; i < n; ++i) {
            const uint32_t k = key(batch.origin(i), batch.dir(i)) >> (18 - bits);
            sc.keys[i] = k;
            ++sc.counts[k + 1];
        }
        for (std::size_t c = 1; c < sc.counts.size(); ++c) sc.counts[c] += sc.counts[c - 1];
        for (std::size_t i = 0; i < n; ++i) sc.order[sc.counts[sc.keys[i]]++] = uint32_t(i);
    }
};

/// Traces the photons of work item `item`; returns the number of rays traced.
template <class Sink>
uint64_t trace_item(const Context& cx, uint64_t item, bool wavefront, Scratch& sc, const Sink& sink,
                    std::vector<trace::TRay>* record) {
    const uint64_t first = item * kItemPhotons;
    const std::size_t n = std::size_t(std::min(kItemPhotons, cx.photons - first));
    uint64_t rays = 0;
    if (!wavefront) {
        trace::TRay ray, next[8];
        PathState st;
        Bounces& b = sc.bounces;
        b.reserve(8);
        int32_t ok[8];
        for (std::size_t i = 0; i < n; ++i) {
            b.n = 0;
            if (cx.start(first + i, st, b, 0, ray)) {
                b.pad();
                bounce8(b, 0, next, ok);
                ray = Context::emitted(b, 0, next[0], ok[0]);
            }
            for (;;) {
                const trace::Hit hit = cx.tracer->intersect(ray, false);
                ++rays;
                if (record) record->push_back(ray);
                // The wavefront's hit stage with one lane: the same operations, the same bytes.
                HitLanes hl{};
                hl.shape[0] = hit.valid ? hit.shape : ~0u;
                hl.tri[0] = hit.triangle;
                hl.b1[0] = hit.b1, hl.b2[0] = hit.b2;
                hl.dx[0] = ray.d.x, hl.dy[0] = ray.d.y, hl.dz[0] = ray.d.z;
                TexelLanes tl;
                cx.texels8(hl, 1, st.bounces > 0, sink, tl);
                b.n = 0;
                cx.deposits8(hl, tl, 1, &st, sink, b, 0);
                if (b.n == 0) break;
                b.pad();
                bounce8(b, 0, next, ok);
                if (!ok[0]) break;
                ray = next[0];
                ++st.bounces;
            }
        }
        return rays;
    }
    // Wavefront: all live paths' next rays in one batch, stored as made and given to Embree in
    // sorted order (RaySorter: by pointer, nothing moves); then each hit's deposit in the order
    // made, the new rays of the paths that go on, and those paths compacted into the next wave.
    PhaseClock clock;
    trace::RayBatch* batch = &sc.batch;
    trace::RayBatch* next_batch = &sc.next_batch;
    batch->clear();
    sc.states.resize(n);
    sc.bounces.reserve(n);
    sc.others.resize(n);
    sc.from_area.resize(n);
    {
        // The photons' starts, then their first rays in photon order: area photons' eight at a
        // time by bounce8, the others' as drawn.
        Bounces& b = sc.bounces;
        b.n = 0;
        for (std::size_t i = 0; i < n; ++i) sc.from_area[i] = cx.start(first + i, sc.states[i], b, uint32_t(i), sc.others[i]);
        b.pad();
        trace::TRay next[8];
        int32_t ok[8];
        std::size_t j = 0;
        for (std::size_t i = 0; i < n; ++i) {
            if (!sc.from_area[i]) {
                batch->push(sc.others[i]);
                continue;
            }
            if (j % 8 == 0) bounce8(b, j, next, ok);
            batch->push(Context::emitted(b, j, next[j % 8], ok[j % 8]));
            ++j;
        }
    }
    clock.to(sc.phases.start);
    std::size_t active = n;
    for (int wave = 0; active > 0; ++wave) {
        const bool indirect = wave > 0;  // the paths of a wave have all bounced `wave` times
        const trace::RayBatch& b_ = *batch;
        if (record)
            for (std::size_t k = 0; k < active; ++k) record->push_back(b_.ray(k));
        cx.sorter->sort(b_, active, sc);
        clock.to(sc.phases.sort);
        cx.tracer->intersect(*batch, std::span<const uint32_t>(sc.order.data(), active), trace::Order::Sorted);
        clock.to(sc.phases.trace);
        rays += active;
        // The hits eight at a time in the order made: the texels of the next eight (and the
        // prefetch of their accumulator lines) before the deposits of these.
        auto lanes_at = [&](std::size_t i0, HitLanes& hl) {
            for (std::size_t l = 0; l < 8; ++l) {
                const std::size_t k = i0 + l;
                if (k >= active) {
                    hl.shape[l] = ~0u, hl.tri[l] = 0;
                    hl.b1[l] = hl.b2[l] = hl.dx[l] = hl.dy[l] = hl.dz[l] = 0.0f;
                    continue;
                }
                hl.shape[l] = b_.shape(k);  // ~0u where nothing was hit
                hl.tri[l] = b_.triangle(k);
                hl.b1[l] = b_.b1(k), hl.b2[l] = b_.b2(k);
                const Vec3f d = b_.dir(k);
                hl.dx[l] = d.x, hl.dy[l] = d.y, hl.dz[l] = d.z;
            }
        };
        Bounces& b = sc.bounces;
        b.n = 0;
        HitLanes hl[2];
        TexelLanes tl[2];
        lanes_at(0, hl[0]);
        cx.texels8(hl[0], std::min<std::size_t>(8, active), indirect, sink, tl[0]);
        for (std::size_t i0 = 0, cur = 0; i0 < active; i0 += 8, cur ^= 1) {
            if (i0 + 8 < active) {
                lanes_at(i0 + 8, hl[cur ^ 1]);
                cx.texels8(hl[cur ^ 1], std::min<std::size_t>(8, active - i0 - 8), indirect, sink, tl[cur ^ 1]);
            }
            cx.deposits8(hl[cur], tl[cur], std::min<std::size_t>(8, active - i0), &sc.states[i0], sink, b, uint32_t(i0));
        }
        b.pad();
        clock.to(sc.phases.hits);
        // The new rays eight at a time, straight into the next wave's batch; the states compacted
        // in place (bounce j's path is at place index[j] ≥ j ≥ live).
        next_batch->clear();
        std::size_t live = 0;
        for (std::size_t j = 0; j < b.n; j += 8) {
            trace::TRay next[8];
            int32_t ok[8];
            bounce8(b, j, next, ok);
            const std::size_t lanes = std::min<std::size_t>(8, b.n - j);
            for (std::size_t l = 0; l < lanes; ++l) {
                if (!ok[l]) continue;
                next_batch->push(next[l]);
                sc.states[live] = sc.states[b.index[j + l]];
                ++sc.states[live].bounces;
                ++live;
            }
        }
        std::swap(batch, next_batch);
        active = live;
        clock.to(sc.phases.bounce);
    }
    return rays;
}

}  // namespace

LightTracerResult trace_light(const scene::Scene& scene, const trace::Tracer& tracer, const std::vector<TexelTarget>& targets,
                              const LightTracerOptions& options) {
    auto t0 = std::chrono::steady_clock::now();
    if (targets.size() != scene.meshes.size())
        throw Error(ErrorKind::Usage,
                    fmt::format("trace_light: {} texel targets for {} shapes", targets.size(), scene.meshes.size()));
    if (options.max_bounces < -1)
        throw Error(ErrorKind::Usage, fmt::format("trace_light: max_bounces must be ≥ −1 (got {})", options.max_bounces));

    Context cx;
    cx.tracer = &tracer;
    cx.photons = options.photons;
    cx.seed_key = mix64(options.seed ^ 0x9e3779b97f4a7c15ULL);
    cx.max_bounces = options.max_bounces;
    cx.rr_bounces = std::max(0, options.rr_bounces);
    cx.shapes.resize(scene.meshes.size());
    uint64_t texels = 0;
    for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
        const TexelTarget& t = targets[m];
        ShapeInfo& si = cx.shapes[m];
        const scene::Mesh& mesh = scene.meshes[m];
        si.twosided = mesh.bsdf >= 0 && std::size_t(mesh.bsdf) < scene.bsdfs.size() && scene.bsdfs[std::size_t(mesh.bsdf)].twosided;
        if (!t.atlas) continue;
        const int size = t.atlas->size;
        if (size <= 0 || !t.texels || t.texels->size != size || t.texels->area.size() != std::size_t(size) * std::size_t(size))
            throw Error(ErrorKind::Usage, fmt::format("trace_light: shape '{}': texel map missing or not {}²", mesh.id, size));
        if (t.albedo && (t.albedo->width() != size || t.albedo->height() != size || t.albedo->channels() < 1))
            throw Error(ErrorKind::Usage, fmt::format("trace_light: shape '{}': albedo is {}×{}, the atlas {}²", mesh.id,
                                                      t.albedo->width(), t.albedo->height(), size));
        si.atlas = t.atlas;
        si.albedo = t.albedo;
        si.mesh = &mesh;
        si.size = float(size);
        si.smooth = !mesh.normals.empty() && !mesh.face_normals;
        si.first_tri = uint32_t(cx.tris.size());
        si.tri_count = uint32_t(std::min(t.atlas->triangles.size(), mesh.triangles.size()));
        for (uint32_t k = 0; k < si.tri_count; ++k) {
            TexTri r;
            const Vec3f& ng = tracer.face_normal(uint32_t(m), k);
            const auto& at = t.atlas->triangles[k];
            for (int c = 0; c < 3; ++c) {
                r.ng[c] = ng[c];
                r.u[c] = t.atlas->uvs[at[c]].x * si.size;
                r.v[c] = t.atlas->uvs[at[c]].y * si.size;
                r.vertex[c] = mesh.triangles[k][c];
            }
            cx.tris.push_back(r);
        }
        if (si.twosided && t.texels->sided) si.side = t.texels->normal.data();
        si.base = texels;
        texels += uint64_t(size) * uint64_t(size);
    }

    LightTracerResult result;
    result.direct.resize(scene.meshes.size());
    result.indirect.resize(scene.meshes.size());
    result.photons = options.photons;
    PhotonEmitter emitter(scene);
    cx.emitter = &emitter;
    const RaySorter sorter(scene.bounds());
    cx.sorter = &sorter;
    const uint64_t slots = texels * 6;
    if (emitter.empty() || options.photons == 0 || texels == 0 || !(emitter.max_weight() > 0.0)) {
        for (std::size_t m = 0; m < scene.meshes.size(); ++m)
            if (cx.shapes[m].atlas) {
                int s = cx.shapes[m].atlas->size;
                result.direct[m] = image::Image(s, s, 3, 0.0f);
                result.indirect[m] = image::Image(s, s, 3, 0.0f);
            }
        result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return result;
    }
    const double units_per_flux = kFixedRange / emitter.max_weight();  // flux = weight / N
    cx.units_per_weight = float(units_per_flux / double(options.photons));

    const uint64_t items = (options.photons + kItemPhotons - 1) / kItemPhotons;
    std::vector<uint64_t> item_rays(items, 0);
    std::vector<std::vector<trace::TRay>> item_record(options.record_rays ? items : 0);
    tbb::enumerable_thread_specific<Scratch> scratch;
    std::vector<int64_t, HugePageAllocator<int64_t>> total(slots, 0);  // huge pages: the binned path adds into it at random within a stripe

    const std::size_t threads = std::size_t(std::max(1, tbb::this_task_arena::max_concurrency()));
    // Per-thread accumulators while each is small enough that its random deposits mostly hit the
    // caches; beyond kBinnedFrom the binned path below is faster (it writes each deposit twice, but
    // in order): bench_light, 10M photons, wavefront, cbox: 256² textures (22 MB a thread) 6.52 vs
    // 6.32 Mrays/s binned; 1024² (350 MB) 5.50 vs 5.84; 2M photons 5.73 vs 5.96 at 512², 4.11 vs
    // 5.01 at 1024² (there the zeroing and merging of the big arrays weigh more).
    constexpr double kBinnedFrom = 64.0 * (1 << 20);
    const bool per_thread = double(slots) * 8.0 * double(threads) <= double(options.memory_budget) && double(slots) * 8.0 <= kBinnedFrom;
    if (per_thread) {
        // Per-thread accumulators, merged once: cheapest when they fit.
        using Acc = std::vector<int64_t, HugePageAllocator<int64_t>>;
        tbb::enumerable_thread_specific<Acc> acc([&] { return Acc(slots, 0); });
        parallel_for(items, 1, [&](std::size_t b, std::size_t e) {
            Scratch& sc = scratch.local();
            DirectSink sink{acc.local().data()};
            for (std::size_t it = b; it < e; ++it)
                item_rays[it] = trace_item(cx, it, options.wavefront, sc, sink, options.record_rays ? &item_record[it] : nullptr);
        });
        parallel_for(slots, 1 << 16, [&](std::size_t b, std::size_t e) {
            for (const Acc& a : acc)
                for (std::size_t i = b; i < e; ++i) total[i] = add_saturating(total[i], a[i]);
        });
    } else {
        // Binned path (also the low-memory one: no accumulator per thread, texels × 48 bytes
        // each): each work item of a chunk lists its deposits by slot stripe, and the stripes are
        // then added into the one accumulator in parallel. Same integers, same bytes; every
        // deposit goes through memory twice, but in order, where the per-thread path's random
        // deposits into big arrays wait on memory.
        const uint64_t chunk = std::max<uint64_t>(1, 4 * threads);
        const uint64_t stripe_slots = std::max<uint64_t>(1, (slots + kStripes - 1) / kStripes);
        std::vector<std::vector<Record>> lists(std::size_t(chunk) * kStripes);
        for (uint64_t c0 = 0; c0 < items; c0 += chunk) {
            const uint64_t c1 = std::min(items, c0 + chunk);
            for (auto& l : lists) l.clear();
            parallel_for(std::size_t(c1 - c0), 1, [&](std::size_t b, std::size_t e) {
                Scratch& sc = scratch.local();
                for (std::size_t k = b; k < e; ++k) {
                    RecordSink sink{&lists[k * kStripes], stripe_slots};
                    uint64_t it = c0 + k;
                    item_rays[it] = trace_item(cx, it, options.wavefront, sc, sink, options.record_rays ? &item_record[it] : nullptr);
                }
            });
            parallel_for(kStripes, 1, [&](std::size_t b, std::size_t e) {
                for (std::size_t s = b; s < e; ++s)
                    for (uint64_t k = 0; k < c1 - c0; ++k)
                        for (const Record& r : lists[std::size_t(k) * kStripes + s])
                            for (int c = 0; c < 3; ++c) total[r.slot + c] = add_saturating(total[r.slot + c], r.v[c]);
            });
        }
    }
    for (uint64_t r : item_rays) result.rays += r;
    for (const Scratch& sc : scratch) result.phases += sc.phases;
    if (options.record_rays) {
        options.record_rays->clear();
        options.record_rays->reserve(result.rays);
        for (const auto& v : item_record) options.record_rays->insert(options.record_rays->end(), v.begin(), v.end());
    }

    // Fixed point → irradiance: flux / texel area (0 where the texel covers no surface).
    for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
        const ShapeInfo& si = cx.shapes[m];
        if (!si.atlas) continue;
        const int size = si.atlas->size;
        const std::vector<float>& area = targets[m].texels->area;
        image::Image& d = result.direct[m] = image::Image(size, size, 3, 0.0f);
        image::Image& ind = result.indirect[m] = image::Image(size, size, 3, 0.0f);
        parallel_for(std::size_t(size) * std::size_t(size), 4096, [&](std::size_t b, std::size_t e) {
            for (std::size_t t = b; t < e; ++t) {
                if (!(area[t] > 0.0f)) continue;
                const int64_t* s = &total[(si.base + t) * 6];
                double k = 1.0 / (units_per_flux * double(area[t]));
                int x = int(t % std::size_t(size)), y = int(t / std::size_t(size));
                for (int c = 0; c < 3; ++c) {
                    d.at(x, y, c) = float(double(s[c]) * k);
                    ind.at(x, y, c) = float(double(s[3 + c]) * k);
                }
            }
        });
    }
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return result;
}

}  // namespace delight::light
