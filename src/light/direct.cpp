// Direct irradiance per texel by next-event estimation, with adaptive, low-discrepancy sampling.
#include <algorithm>
#include <array>
#include <chrono>
#include <mutex>
#include <cmath>
#include <span>
#include <vector>

#include "delight/core/parallel.h"
#include "delight/core/simd.h"
#include "delight/light/irradiance.h"
#include "sampling.h"

namespace delight::light {

namespace {

double lum(const Vec3d& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

/// Samples of the control variate's pilot (a net of Sobol points).
constexpr uint32_t kPilot = 8;

/// What pass 1 leaves of a texel for pass 2.
struct Pilot {
    Vec3d sum{0, 0, 0};             ///< of the estimator's samples over the pilot's points
    Color A{0.0f};                  ///< the lights' unoccluded irradiance (the control variate's mean)
    float beta = 0.0f;              ///< the control variate's coefficient
    float var = 0.0f, mean = 0.0f;  ///< per-sample variance and mean of the luminance
    uint32_t rays = 0;
    uint32_t shared = 0;            ///< of its samples, those that took a point or spot light's one ray
    bool dark = false;              ///< no light reaches the texel's hemisphere: E_d = 0, no samples
};

}  // namespace

image::Image direct_irradiance(const scene::Scene& scene, const trace::Tracer& tracer, const EmitterSampler& lights,
                               std::size_t shape, const atlas::TexelMap& texels, const SamplingOptions& o,
                               EstimatorStats* stats, const image::Image* floor, const std::vector<float>* noise_scale) {
    auto t0 = std::chrono::steady_clock::now();
    const scene::Mesh& mesh = scene.meshes[shape];
    const int n = texels.size;
    image::Image out(n, n, 3);
    const bool has_lights = !lights.empty(), has_env = lights.has_environment(), one_light = lights.size() == 1;
    const Color env = lights.environment();
    detail::Counters counters;
    if (!has_lights && !has_env) return out;
    const Sobol3 sobol;
    constexpr int R = detail::ReplicatePoints::R;
    const uint32_t max_per = uint32_t(std::max<int64_t>(1, (int64_t(o.max_samples) + R - 1) / R));
    const uint32_t min_per = uint32_t(std::clamp<int64_t>((int64_t(o.min_samples) + R - 1) / R, 1, max_per));

    // A texel's point, normals, frame, the ray origins its samples share (on either side of the
    // surface), and its point sets (keyed by shape and texel) for the lights and the environment.
    struct Texel {
        Vec3f p, ns, ng;
        Frame frame;
        Vec3f origin, origin_below;
        detail::ReplicatePoints seq_light, seq_env;
        Texel(const Sobol3& sobol, uint64_t seed, uint64_t key, bool lights, bool env)
            : seq_light(sobol, seed, key * 2 + 0, lights), seq_env(sobol, seed, key * 2 + 1, env) {}
    };
    // Benchmarks: a batch's active rays (before it is traced: tracing overwrites tfar), as one run.
    std::mutex record_mutex;
    auto record = [&](const trace::RayBatch& batch) {
        std::lock_guard<std::mutex> lock(record_mutex);
        const std::size_t before = o.record_rays->size();
        for (std::size_t k = 0; k < batch.size(); ++k) {
            trace::TRay r = batch.ray(k);
            if (!(r.tmax >= r.tmin)) continue;  // inactive (tfar −1)
            o.record_rays->push_back(r);
        }
        if (o.record_runs) o.record_runs->push_back(uint32_t(o.record_rays->size() - before));
    };
    auto texel = [&](std::size_t i) {
        Texel t(sobol, o.seed, (uint64_t(shape) << 40) ^ uint64_t(i), has_lights, has_env);
        t.p = texels.position[i];
        t.ns = texels.normal[i];
        t.ng = mesh.face_normal(std::size_t(texels.triangle[i]));
        t.frame = Frame(t.ns);
        t.origin = trace::Tracer::offset_origin(t.p, t.ng, t.ng);
        t.origin_below = trace::Tracer::offset_origin(t.p, t.ng, -t.ng);
        return t;
    };
    // Sums over a texel's samples, per replicate (slot R: the pilot's own sequence): of f·V (the
    // estimator), of g (the part of f that `unoccluded` integrates: the control variate) and of
    // g·V (the pilot's visible share of it).
    struct Sums {
        std::array<Vec3d, R + 1> fv{}, g{}, gv{};
        uint32_t shared = 0;  // samples answered by a point or spot light's one ray (EstimatorStats::shared)
    };
    // Traces points [j0, j1) of every replicate of texel tx, and first (with_pilot) the pilot's
    // kPilot points (replicate R), as one Embree stream written in place (rays leave p on the
    // side of ng their direction is on, so they share one of two origins: as in Mitsuba 3, the
    // shading normal alone decides whether a direction counts, and one below the geometric
    // plane leaves through the surface; flagged coherent, so traced as Embree packets where
    // Tracer::packets says they pay: with AVX-512 always, with AVX2 unless fine triangles cover
    // much of the scene; its comment has the measurements), and adds the samples
    // into `sums`. Samples are made eight at a time (the eight replicates of one point index, or
    // the pilot's eight points) and keep their lanes: only lanes with a ray go into the stream
    // (packed; lanes that carry nothing, below the horizon or no light, weigh 0), and each
    // group's answers are read back into its lanes. Each replicate sees its points in order.
    auto trace_points = [&](const Texel& tx, const EmitterSampler::Local& local, bool with_pilot, uint32_t j0, uint32_t j1,
                            Sums& sums) {
        using namespace simd;
        const detail::ReplicatePoints &seq_light = tx.seq_light, &seq_env = tx.seq_env;
        // One group of eight lanes: its values f (RGB), which lanes are integrated in closed form
        // (their g = f), and whose they are (0: replicates 0–7, 1: the pilot).
        struct Group {
            v8f fr, fg, fb;
            v8i analytic;
            v8i seen;         // lanes of point and spot lights whose one ray got through (no ray of their own)
            uint32_t first;   // its rays' place in the batch (only its active lanes are there)
            uint16_t active;  // its lanes with a ray, as bits
            uint16_t slot;
        };
        static_assert(R == 8 && kPilot == 8, "a group's eight lanes are the eight replicates, or the pilot's eight points");
        thread_local trace::RayBatch batch;
        thread_local std::vector<Group> groups;
        std::size_t rays = 0;  // active lanes
        batch.clear();
        groups.clear();
        // The scramblings of the two slots' lanes, for the lights and the environment.
        Sobol3::Scramble8 scr_light[2], scr_env[2];
        if (has_lights) {
            scr_light[0] = Sobol3::join(seq_light.pack(0, 1, 2, 3), seq_light.pack(4, 5, 6, 7));
            scr_light[1] = Sobol3::join(seq_light.pack(R, R, R, R), seq_light.pack(R, R, R, R));
        }
        if (has_env) {
            scr_env[0] = Sobol3::join(seq_env.pack(0, 1, 2, 3), seq_env.pack(4, 5, 6, 7));
            scr_env[1] = Sobol3::join(seq_env.pack(R, R, R, R), seq_env.pack(R, R, R, R));
        }
        // A point or spot light's samples from this texel are all one and the same ray (its
        // direction and distance depend on the texel alone; `prepare` made the sample): traced
        // once here, its answer shared by every lane that takes that light, which then needs no
        // ray of its own. The ray is the one those lanes would have traced (the same float
        // operations, eight lanes wide), so the estimate does not change, only the ray count.
        // The cosines of eight directions with the shading and the geometric normal (one
        // function for the lanes and for the point and spot lights' rays: the same operations).
        auto cosines = [&](v8f wx, v8f wy, v8f wz, v8f* cos_s, v8f* cos_g) {
            *cos_s = tx.ns.x * wx + tx.ns.y * wy + tx.ns.z * wz;
            *cos_g = tx.ng.x * wx + tx.ng.y * wy + tx.ng.z * wz;
        };
        thread_local std::vector<int32_t> delta_seen;  // per light: −1 where its ray got through
        delta_seen.assign(lights.size(), 0);
        if (has_lights && lights.has_delta())
            for (std::size_t k = 0; k < lights.size(); ++k) {
                const LightSample& s = local.delta[k];
                if (!s.delta || !(s.pdf > 0.0f)) continue;
                const v8f dist = v8f{} + s.dist;
                v8f cos_s, cos_g;
                cosines(v8f{} + s.wi.x, v8f{} + s.wi.y, v8f{} + s.wi.z, &cos_s, &cos_g);
                if (!(cos_s[0] > 0.0f)) continue;  // below the shading hemisphere: no lane uses it
                trace::TRay r;
                r.o = cos_g[0] <= 0.0f ? tx.origin_below : tx.origin;
                r.d = s.wi;
                r.tmin = 0.0f;
                r.tmax = (dist * (1.0f - 1e-5f))[0];
                delta_seen[k] = tracer.occluded(r) ? 0 : -1;
                ++rays;
            }
        // One group: lane l is point idx[l] of the slot's lane l.
        auto group = [&](v8u idx, int slot) {
            if (has_lights) {
                v8f u[3];
                // One light: its point takes the first two (best stratified) dimensions.
                if (one_light) {
                    sobol.point8(idx, scr_light[slot], u + 1, 2);
                    u[0] = v8f{} + 0.5f;
                } else {
                    sobol.point8(idx, scr_light[slot], u, 3);
                }
                EmitterSampler::Sample8 ls;
                lights.sample8(local, u[0], u[1], u[2], ls);
                v8f cos_s, cos_g;
                cosines(ls.wx, ls.wy, ls.wz, &cos_s, &cos_g);
                const v8i ok = (ls.pdf > 0.0f) & (cos_s > 0.0f);
                if (any(ok)) {
                    const v8f tmax = select(ls.delta, ls.dist * (1.0f - 1e-5f), ls.dist * (1.0f - 1e-4f));
                    const v8f w = cos_s / select(ok, ls.pdf, v8f{} + 1.0f);
                    // Only the lanes with a ray of their own go to Embree (not those of point
                    // and spot lights: their answer is delta_seen's); those below the geometric
                    // plane leave from the other side.
                    const v8i own = ok & ~ls.delta;
                    v8i seen{};
                    if (const uint32_t shared = mask_bits(ok & ls.delta)) {
                        for (int l = 0; l < 8; ++l) seen[l] = (shared >> l) & 1u ? delta_seen[std::size_t(ls.light[l])] : 0;
                        sums.shared += uint32_t(__builtin_popcount(shared));
                    }
                    const uint32_t first = uint32_t(batch.size());
                    rays += batch.push8_packed(tx.origin, tx.origin_below, ls.wx, ls.wy, ls.wz, tmax, own, cos_g <= 0.0f);
                    // Unused lanes weigh exactly 0 (whatever their other fields hold).
                    groups.push_back({select(ok, ls.vr * w, v8f{}), select(ok, ls.vg * w, v8f{}), select(ok, ls.vb * w, v8f{}),
                                      ls.analytic, seen, first, uint16_t(mask_bits(own)), uint16_t(slot)});
                }
            }
            if (has_env) {
                v8f u[2], lx, ly, lz;
                sobol.point8(idx, scr_env[slot], u, 2);
                detail::cosine_hemisphere8(u[0], u[1], &lx, &ly, &lz);
                const Frame& fr = tx.frame;
                const v8f dx = fr.s.x * lx + fr.t.x * ly + fr.n.x * lz, dy = fr.s.y * lx + fr.t.y * ly + fr.n.y * lz,
                          dz = fr.s.z * lx + fr.t.z * ly + fr.n.z * lz;
                // Every direction counts (above the shading plane by construction).
                const v8i live = lz >= 0.0f;
                const uint32_t first = uint32_t(batch.size());
                rays += batch.push8_packed(tx.origin, tx.origin_below, dx, dy, dz, v8f{} + INFINITY, live,
                                           dx * tx.ng.x + dy * tx.ng.y + dz * tx.ng.z <= 0.0f);
                const v8f pi_env = select(live, v8f{} + 1.0f, v8f{}) * float(kPi);
                groups.push_back({pi_env * env.x, pi_env * env.y, pi_env * env.z, v8i{} - 1, v8i{}, first,
                                  uint16_t(mask_bits(live)), uint16_t(slot)});
            }
        };
        if (with_pilot) group(v8u{0, 1, 2, 3, 4, 5, 6, 7}, 1);
        for (uint32_t j = j0; j < j1; ++j) group(v8u{} + j, 0);
        if (rays == 0) return rays;
        if (o.record_rays) record(batch);
        tracer.occluded(batch, trace::Order::OneOrigin);  // one texel's rays towards the lights: coherent
        // Per slot and lane in float over at most kFlush groups at a time (rounding stays at
        // the 1e-5 level), then into the double sums.
        constexpr std::size_t kFlush = 128;
        for (std::size_t k0 = 0; k0 < groups.size(); k0 += kFlush) {
            v8f acc[2][3][3] = {};  // [slot][f·V, g, g·V][channel]
            for (std::size_t k = k0; k < std::min(groups.size(), k0 + kFlush); ++k) {
                const Group& gr = groups[k];
                const v8i vis = batch.visible8_packed(gr.first, gr.active) | gr.seen;
                const v8f f[3] = {gr.fr, gr.fg, gr.fb};
                v8f(&a)[3][3] = acc[gr.slot];
                for (int c = 0; c < 3; ++c) {
                    const v8f g = select(gr.analytic, f[c], v8f{});
                    a[0][c] += select(vis, f[c], v8f{});
                    a[1][c] += g;
                    a[2][c] += select(vis, g, v8f{});
                }
            }
            for (int slot = 0; slot < 2; ++slot)
                for (int l = 0; l < 8; ++l) {
                    const std::size_t r = slot == 1 ? std::size_t(R) : std::size_t(l);
                    sums.fv[r] += Vec3d(acc[slot][0][0][l], acc[slot][0][1][l], acc[slot][0][2][l]);
                    sums.g[r] += Vec3d(acc[slot][1][0][l], acc[slot][1][1][l], acc[slot][1][2][l]);
                    sums.gv[r] += Vec3d(acc[slot][2][0][l], acc[slot][2][1][l], acc[slot][2][2][l]);
                }
        }
        return rays;
    };

    // Pass 1, per texel: the control variate's mean A (closed form) and coefficient β (from its
    // own pilot of kPilot points, not in the estimate), and min_per points of every replicate, in
    // one stream: each replicate's sums of f·V and of g are kept apart until β is known.
    std::vector<Pilot> pilot(texels.kind.size());
    detail::for_surface_texels(texels, [&](int, int, std::size_t i) {
        const Texel tx = texel(i);
        thread_local EmitterSampler::Local local;
        if (has_lights) lights.prepare(tx.p, local);
        // Control variate: A, the unoccluded irradiance of the lights integrated in closed form,
        // and per sample g, its unoccluded integrand. The estimate per sample is β·A + f·V − β·g,
        // unbiased for any β chosen apart from the samples: the pilot sets β to the visible share
        // of g. Fully lit: β = 1 and every sample is worth A exactly; in full shadow β = 0;
        // penumbrae keep their noise.
        Vec3d A{0, 0, 0};
        if (has_lights) A += Vec3d(lights.unoccluded(local, tx.ns));
        if (has_env) A += Vec3d(env) * kPi;
        Pilot& pl = pilot[i];
        // Every light integrated in closed form and none of it above the texel's shading hemisphere
        // (facing away from the lights, or behind them): every sample would be worth 0.
        if (lights.all_analytic() && !has_env && !(max_component(A) > 0.0)) {
            pl.dark = true;
            return;
        }
        Sums sums;
        pl.rays += uint32_t(trace_points(tx, local, lum(A) > 0.0, 0, min_per, sums));
        pl.shared = sums.shared;
        const double all = lum(sums.g[R]), seen = lum(sums.gv[R]);  // the pilot's total and visible luminance of g
        const double beta = all > 0.0 ? std::clamp(seen / all, 0.0, 1.0) : 0.0;
        detail::ReplicateMeans bm;
        for (std::size_t r = 0; r < std::size_t(R); ++r) bm.sum[r] = sums.fv[r] - sums.g[r] * beta + A * (beta * double(min_per));
        bm.per = min_per;
        const double se = bm.std_error();
        pl.sum = bm.estimate() * double(bm.n());
        pl.A = Color(A);
        pl.beta = float(beta);
        pl.var = float(se * se * double(bm.n()));
        pl.mean = float(bm.mean_luminance());
    });

    // Pass 2: the point count of texel i from its neighbours' pilots (5×5 texels, itself left
    // out), never from its own samples, so that stopping cannot favour some outcomes of the
    // estimate; the pilot's points stay in the estimate. Stopping on a texel's own spread biased
    // E_d where few samples get through (`Irradiance.DirectIsUnbiasedThroughAGrille`: 0.885, now
    // 0.995) and in penumbrae (+0.22 ± 0.07 % at a 5 % target over 40 seeds, now −0.03 ± 0.07 %).
    // Where every neighbour's pilot was exact (fully lit: each sample worth A; full shadow) the
    // texel keeps the minimum.
    detail::for_surface_texels(texels, counters, [&](int x, int y, std::size_t i, detail::Counters::Tally& tally) {
        const Pilot& pl = pilot[i];
        if (pl.dark) {  // E_d = 0 (out is zero already)
            tally.add(0, 0, 1, 0);
            return;
        }
        const detail::NeighbourPilot np = detail::neighbour_pilot(
            texels, x, y, [&](std::size_t j) { return pilot[j].var; }, [&](std::size_t j) { return pilot[j].mean; });
        const double fl = floor ? double(image::luminance(floor->rgb(x, y))) : 0.0;
        const double target = double(o.target_noise) * (noise_scale ? double((*noise_scale)[i]) : 1.0);
        const uint32_t need = detail::points_needed(np.var, target * std::max(np.mean, fl), min_per, max_per);
        uint64_t rays = pl.rays, shared = pl.shared;
        Vec3d sum = pl.sum;
        if (need > min_per) {
            const Texel tx = texel(i);
            thread_local EmitterSampler::Local local;
            if (has_lights) lights.prepare(tx.p, local);
            const double beta = pl.beta;
            Sums more;
            rays += trace_points(tx, local, false, min_per, need, more);
            shared += more.shared;
            for (std::size_t r = 0; r < std::size_t(R); ++r) sum += more.fv[r] - more.g[r] * beta;
            sum += Vec3d(pl.A) * (beta * double(need - min_per) * R);
        }
        const uint64_t k = uint64_t(need) * R + (lum(Vec3d(pl.A)) > 0.0 ? kPilot : 0);
        out.set_rgb(x, y, Color(sum / (double(need) * R)));
        tally.add(rays, k, 1, need >= max_per ? 1 : 0, shared);
    });
    counters.write(stats, t0);
    return out;
}

}  // namespace delight::light
