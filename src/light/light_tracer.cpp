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
#include "delight/core/parallel.h"
#include "delight/core/random.h"
#include "photon_emitter.h"
#include "sampling.h"

namespace delight::light {

namespace {

/// Photons per work item. A work item is the unit of determinism (its photons are traced in a
/// fixed order whatever thread runs it) and of the wavefront batches; 2^14 rays per batch keep
/// Embree's stream calls busy while the item's state (~2 MB) stays in L2/L3.
constexpr uint64_t kItemPhotons = uint64_t(1) << 14;

/// Hits ahead whose accumulator lines are prefetched in the wavefront loop.
constexpr std::size_t kPrefetch = 8;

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
    uint64_t base = 0;  // first slot of its texels in the accumulator (6 int64 per texel)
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
    [[gnu::always_inline]] void prefetch(uint64_t slot) const { __builtin_prefetch(acc + slot, 1); }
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

/// Everything shared read-only by the workers.
struct Context {
    const trace::Tracer* tracer = nullptr;
    const PhotonEmitter* emitter = nullptr;
    std::vector<ShapeInfo> shapes;
    uint64_t photons = 0;
    uint64_t seed_key = 0;
    float units_per_weight = 0;  // fixed-point units of one photon's weight: kFixedRange / (W_max · N)
    int max_bounces = -1, rr_bounces = 3;

    /// Starts photon `index` (global): its own RNG stream, keyed by (seed, photon), so that
    /// batched and one-at-a-time tracing use the same numbers.
    void start(uint64_t index, trace::TRay& ray, PathState& st) const {
        st.rng = Pcg32(mix64(seed_key ^ mix64(index)), mix64(index + seed_key));
        EmittedPhoton ph = emitter->sample(st.rng);
        ray = ph.ray;
        st.base = ph.weight * units_per_weight;
        st.throughput = Color{1.f};
        st.bounces = 0;
    }

    /// Texel that receives the flux of `hit` (ray: the ray that found it), or −1 when the path
    /// ends there without a deposit.
    long texel_hit(const trace::Hit& hit, const trace::TRay& ray) const {
        if (!hit.valid) return -1;
        const ShapeInfo& si = shapes[hit.shape];
        float cos_g = -dot(ray.d, hit.ng);
        // Back of a one-sided surface: absorbed, as Mitsuba's one-sided diffuse is black there.
        // Exactly grazing hits carry no flux across the surface either.
        if (!(cos_g > 0.0f) && !(si.twosided && cos_g < 0.0f)) return -1;
        if (!si.atlas) return -1;
        return texel_of(*si.atlas, hit.triangle, hit.b1, hit.b2);
    }
    /// Accumulator slot of a deposit: 6 per texel, direct RGB then indirect RGB.
    static uint64_t slot(const ShapeInfo& si, long texel, const PathState& st) {
        return (si.base + uint64_t(texel)) * 6 + (st.bounces > 0 ? 3 : 0);
    }
    /// The texel of a later hit (texel_hit), and a prefetch of the accumulator line (and albedo)
    /// it will touch: the deposits go to random texels of a buffer far larger than the caches,
    /// and their misses cost more than the rest of a hit's work. Forced inline: GCC 12 deems an
    /// out-of-line function whose only effect is a prefetch to be const and deletes its calls.
    template <class Sink> [[gnu::always_inline]] long prefetch(const trace::Hit& hit, const trace::TRay& ray, const PathState& st, const Sink& sink) const {
        const long texel = texel_hit(hit, ray);
        if (texel < 0) return texel;
        const ShapeInfo& si = shapes[hit.shape];
        sink.prefetch(slot(si, texel, st));
        if (si.albedo) __builtin_prefetch(si.albedo->data().data() + std::size_t(texel) * std::size_t(si.albedo->channels()));
        return texel;
    }

    /// What happens at a hit whose texel_hit is `texel`: deposit, then absorb or bounce. Updates
    /// `ray` to the bounced ray and returns true when the path goes on.
    template <class Sink> bool interact(const trace::Hit& hit, long texel, trace::TRay& ray, PathState& st, const Sink& sink) const {
        if (texel < 0) return false;
        const ShapeInfo& si = shapes[hit.shape];
        const float cos_g = -dot(ray.d, hit.ng);
        sink.add(slot(si, texel, st), st.base * st.throughput);

        if (!si.albedo) return false;
        if (max_bounces >= 0 && st.bounces >= max_bounces) return false;
        st.throughput *= si.albedo->rgb_at(std::size_t(texel));  // texel = y · size + x
        if (!(max_component(st.throughput) > 0.0f)) return false;
        // The hit's position and shading normal, only for paths that go on (the tracer returns
        // cheap hit records: shape, triangle, barycentrics, ng).
        trace::Hit full = hit;
        tracer->surface(full);
        // Reflect on the side the photon arrived from.
        Vec3f ng = full.ng, ns = full.ns;
        if (cos_g < 0.0f) {
            ng = -ng;
            ns = -ns;
        }
        float u1 = st.rng.next_float(), u2 = st.rng.next_float();
        Vec3f local;
        detail::cosine_hemisphere(u1, u2, &local.x, &local.y, &local.z);
        Vec3f wi = normalize(Frame(ns).to_world(local));
        // A shading normal can tilt the lobe below the surface: that part is lost, not leaked.
        if (!(dot(wi, ng) > 0.0f)) return false;
        if (st.bounces >= rr_bounces) {
            float q = std::min(max_component(st.throughput), 0.95f);
            if (!(st.rng.next_float() < q)) return false;
            st.throughput = st.throughput / q;
        }
        ++st.bounces;
        ray.o = trace::Tracer::offset_origin(full.p, ng, wi);
        ray.d = wi;
        ray.tmin = 0.0f;
        ray.tmax = INFINITY;
        return true;
    }
};

/// Reused buffers of one worker thread (no allocation per work item).
struct Scratch {
    std::vector<trace::TRay> rays;
    std::vector<trace::Hit> hits;
    std::vector<PathState> states;
};

/// Traces the photons of work item `item`; returns the number of rays traced.
template <class Sink>
uint64_t trace_item(const Context& cx, uint64_t item, bool wavefront, Scratch& sc, const Sink& sink,
                    std::vector<trace::TRay>* record) {
    const uint64_t first = item * kItemPhotons;
    const std::size_t n = std::size_t(std::min(kItemPhotons, cx.photons - first));
    uint64_t rays = 0;
    if (!wavefront) {
        trace::TRay ray;
        PathState st;
        for (std::size_t i = 0; i < n; ++i) {
            cx.start(first + i, ray, st);
            for (;;) {
                trace::Hit hit = cx.tracer->intersect(ray, false);
                ++rays;
                if (record) record->push_back(ray);
                if (!cx.interact(hit, cx.texel_hit(hit, ray), ray, st, sink)) break;
            }
        }
        return rays;
    }
    // Wavefront: all live paths' next rays in one batch, then their hits, then compaction.
    sc.rays.resize(n);
    sc.hits.resize(n);
    sc.states.resize(n);
    for (std::size_t i = 0; i < n; ++i) cx.start(first + i, sc.rays[i], sc.states[i]);
    std::size_t active = n;
    while (active > 0) {
        cx.tracer->intersect(std::span<const trace::TRay>(sc.rays.data(), active), std::span<trace::Hit>(sc.hits.data(), active), false);
        rays += active;
        if (record) record->insert(record->end(), sc.rays.begin(), sc.rays.begin() + std::ptrdiff_t(active));
        std::size_t live = 0;
        // Each hit's texel found once, kPrefetch hits ahead (with the prefetch), in a ring.
        long ahead[kPrefetch];
        for (std::size_t i = 0; i < std::min(kPrefetch, active); ++i) ahead[i] = cx.prefetch(sc.hits[i], sc.rays[i], sc.states[i], sink);
        for (std::size_t i = 0; i < active; ++i) {
            const long texel = ahead[i % kPrefetch];
            if (i + kPrefetch < active)
                ahead[i % kPrefetch] = cx.prefetch(sc.hits[i + kPrefetch], sc.rays[i + kPrefetch], sc.states[i + kPrefetch], sink);
            if (!cx.interact(sc.hits[i], texel, sc.rays[i], sc.states[i], sink)) continue;
            if (live != i) {
                sc.rays[live] = sc.rays[i];
                sc.states[live] = sc.states[i];
            }
            ++live;
        }
        active = live;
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
        si.base = texels;
        texels += uint64_t(size) * uint64_t(size);
    }

    LightTracerResult result;
    result.direct.resize(scene.meshes.size());
    result.indirect.resize(scene.meshes.size());
    result.photons = options.photons;
    PhotonEmitter emitter(scene);
    cx.emitter = &emitter;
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
    std::vector<int64_t> total(slots, 0);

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
        tbb::enumerable_thread_specific<std::vector<int64_t>> acc([&] { return std::vector<int64_t>(slots, 0); });
        parallel_for(items, 1, [&](std::size_t b, std::size_t e) {
            Scratch& sc = scratch.local();
            DirectSink sink{acc.local().data()};
            for (std::size_t it = b; it < e; ++it)
                item_rays[it] = trace_item(cx, it, options.wavefront, sc, sink, options.record_rays ? &item_record[it] : nullptr);
        });
        parallel_for(slots, 1 << 16, [&](std::size_t b, std::size_t e) {
            for (const std::vector<int64_t>& a : acc)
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
