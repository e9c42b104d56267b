// Direct irradiance per texel by next-event estimation, with adaptive, low-discrepancy sampling.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <span>
#include <vector>

#include "delight/core/parallel.h"
#include "delight/light/irradiance.h"
#include "sampling.h"

namespace delight::light {

namespace {

/// Enough samples: at most max_samples, at least min_samples (both counting `spent`, the pilot's),
/// then until the standard error is below target × max(E_d, floor); a texel in full shadow stops
/// as soon as it is all zeros.
bool converged(const detail::ReplicateMeans& b, const SamplingOptions& o, double target, double floor, uint64_t spent) {
    if (b.n() + spent >= uint64_t(o.max_samples)) return true;
    if (b.n() + spent < uint64_t(o.min_samples) || b.per == 0) return false;
    double y = b.mean_luminance(), se = b.std_error();
    if (y <= 0.0 && floor <= 0.0) return se == 0.0;
    return se <= target * std::max(y, floor);
}

double lum(const Vec3d& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

/// Samples of the control variate's pilot (a net of Sobol points).
constexpr uint32_t kPilot = 8;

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
    detail::for_surface_texels(texels, counters, [&](int x, int y, std::size_t i, detail::Counters::Tally& tally) {
                uint64_t local_rays = 0;
                const Vec3f p = texels.position[i], ns = texels.normal[i];
                const Vec3f ng = mesh.face_normal(std::size_t(texels.triangle[i]));
                const Frame frame(ns);
                const uint64_t key = (uint64_t(shape) << 40) ^ uint64_t(i);
                detail::ReplicatePoints seq_light(sobol, o.seed, key * 2 + 0), seq_env(sobol, o.seed, key * 2 + 1);
                detail::ReplicateMeans conv;
                constexpr int R = detail::ReplicatePoints::R;
                const uint32_t per = detail::per_round(o.batch);
                thread_local EmitterSampler::Local local;
                thread_local std::vector<trace::TRay> rays;
                thread_local std::vector<Vec3d> contrib, analytic;
                thread_local std::vector<uint8_t> hit, owner;
                const std::size_t cap = std::size_t(2 * std::max<uint32_t>(per * R, kPilot));
                rays.resize(cap);
                contrib.resize(cap);
                analytic.resize(cap);
                hit.resize(cap);
                owner.resize(cap);
                if (has_lights) lights.prepare(p, local);
                // Every ray leaves on the side of ng (cos_g > 0), so all share one offset origin.
                const Vec3f origin = trace::Tracer::offset_origin(p, ng, ng);
                // Control variate: A, the unoccluded irradiance of the lights integrated in closed
                // form, and per sample g, its unoccluded integrand. The estimate per sample is
                // β·A + f·V − β·g, unbiased for any β chosen apart from the samples: a pilot (its
                // own points, not in the estimate) sets β to the visible share of g. Fully lit:
                // β = 1 and every sample is worth A exactly; in full shadow β = 0; penumbrae keep
                // their noise.
                Vec3d A{0, 0, 0};
                if (has_lights) A += Vec3d(lights.unoccluded(local, ns, ng));
                if (has_env) A += Vec3d(env) * (kPi * 0.5 * (1.0 + std::clamp(double(dot(ns, ng)), -1.0, 1.0)));
                const bool use_cv = lum(A) > 0.0;
                double beta = 0.0;
                uint64_t spent = 0;
                const double fl = floor ? double(image::luminance(floor->rgb(x, y))) : 0.0;
                // Rays of one round (pilot: replicate R's first kPilot points; then `per` more points
                // of every replicate), traced together as they share the origin.
                auto trace_round = [&](int r0, int r1, uint32_t i0, uint32_t count) {
                    std::size_t nr = 0;
                    for (int r = r0; r < r1; ++r)
                        for (uint32_t j = i0; j < i0 + count; ++j) {
                            float u[3];
                            if (has_lights) {
                                // One light: its point takes the first two (best stratified) dimensions.
                                if (one_light) seq_light.point(r, j, u + 1, 2);
                                else seq_light.point(r, j, u);
                                LightSample ls = lights.sample(local, one_light ? 0.5f : u[0], u[1], u[2]);
                                float cos_s = dot(ns, ls.wi), cos_g = dot(ng, ls.wi);
                                if (ls.pdf > 0.0f && cos_s > 0.0f && cos_g > 0.0f) {
                                    float tmax = ls.delta ? ls.dist * (1.0f - 1e-5f) : ls.dist * (1.0f - 1e-4f);
                                    rays[nr] = {origin, ls.wi, 0.0f, tmax};
                                    contrib[nr] = Vec3d(ls.value) * double(cos_s / ls.pdf);
                                    analytic[nr] = ls.analytic ? contrib[nr] : Vec3d{0, 0, 0};
                                    owner[nr++] = uint8_t(r - r0);
                                }
                            }
                            if (has_env) {
                                seq_env.point(r, j, u, 2);
                                float lx, ly, lz;
                                detail::cosine_hemisphere(u[0], u[1], &lx, &ly, &lz);
                                Vec3f d = frame.to_world({lx, ly, lz});
                                if (dot(d, ng) > 0.0f) {
                                    rays[nr] = {origin, d, 0.0f, INFINITY};
                                    contrib[nr] = analytic[nr] = Vec3d(env) * kPi;
                                    owner[nr++] = uint8_t(r - r0);
                                }
                            }
                        }
                    if (nr) {
                        tracer.occluded(std::span<const trace::TRay>(rays.data(), nr), std::span<uint8_t>(hit.data(), nr), true);
                        local_rays += nr;
                    }
                    return nr;
                };
                if (use_cv) {
                    std::size_t nr = trace_round(R, R + 1, 0, kPilot);
                    double seen = 0.0, all = 0.0;
                    for (std::size_t r = 0; r < nr; ++r) {
                        all += lum(analytic[r]);
                        if (!hit[r]) seen += lum(analytic[r]);
                    }
                    beta = all > 0.0 ? std::clamp(seen / all, 0.0, 1.0) : 0.0;
                    spent = kPilot;
                }
                const double target = double(o.target_noise) * (noise_scale ? double((*noise_scale)[i]) : 1.0);
                while (!converged(conv, o, target, fl, spent)) {
                    std::size_t nr = trace_round(0, R, uint32_t(conv.per), per);
                    for (std::size_t r = 0; r < nr; ++r) {
                        Vec3d v = hit[r] ? Vec3d{0, 0, 0} : contrib[r];
                        if (use_cv) v -= analytic[r] * beta;
                        conv.sum[owner[r]] += v;
                    }
                    if (use_cv)
                        for (Vec3d& v : conv.sum) v += A * (beta * double(per));
                    conv.per += per;
                }
                const uint64_t k = conv.n() + spent;
                out.set_rgb(x, y, Color(conv.estimate()));
                tally.add(local_rays, k, 1, k >= uint64_t(o.max_samples) ? 1 : 0);
    });
    counters.write(stats, t0);
    return out;
}

}  // namespace delight::light
