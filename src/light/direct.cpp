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

/// Enough samples: at most max_samples, at least min_samples, then until the standard error is
/// below target × max(E_d, floor); a texel in full shadow stops as soon as it is all zeros.
bool converged(const detail::BatchMeans& b, const SamplingOptions& o, double floor) {
    if (b.n >= uint64_t(o.max_samples)) return true;
    if (b.n < uint64_t(o.min_samples) || b.batches < 2) return false;
    Vec3d m = b.estimate();
    double y = 0.2126 * m.x + 0.7152 * m.y + 0.0722 * m.z;
    if (y <= 0.0 && floor <= 0.0) return b.m2 == 0.0;
    return b.std_error() <= o.target_noise * std::max(y, floor);
}

}  // namespace

image::Image direct_irradiance(const scene::Scene& scene, const trace::Tracer& tracer, const EmitterSampler& lights,
                               std::size_t shape, const atlas::TexelMap& texels, const SamplingOptions& o,
                               EstimatorStats* stats, const image::Image* floor) {
    auto t0 = std::chrono::steady_clock::now();
    const scene::Mesh& mesh = scene.meshes[shape];
    const int n = texels.size;
    image::Image out(n, n, 3);
    const bool has_lights = !lights.empty(), has_env = lights.has_environment();
    const Color env = lights.environment();
    detail::Counters counters;
    if (!has_lights && !has_env) return out;
    const Sobol3 sobol;
    detail::for_surface_texels(texels, [&](int x, int y, std::size_t i) {
                uint64_t local_rays = 0;
                const Vec3f p = texels.position[i], ns = texels.normal[i];
                const Vec3f ng = mesh.face_normal(std::size_t(texels.triangle[i]));
                const Frame frame(ns);
                const uint64_t key = (uint64_t(shape) << 40) ^ uint64_t(i);
                detail::TexelPoints seq_light(sobol, o.seed, key * 2 + 0), seq_env(sobol, o.seed, key * 2 + 1);
                detail::BatchMeans conv;
                thread_local EmitterSampler::Local local;
                thread_local std::vector<trace::TRay> rays;
                thread_local std::vector<Vec3d> contrib;
                thread_local std::vector<uint8_t> hit;
                rays.resize(std::size_t(2 * o.batch));
                contrib.resize(rays.size());
                hit.resize(rays.size());
                if (has_lights) lights.prepare(p, local);
                uint64_t k = 0;
                const double fl = floor ? double(image::luminance(floor->rgb(x, y))) : 0.0;
                for (uint64_t round = 0; !converged(conv, o, fl); ++round) {
                    seq_light.rotate(round);
                    seq_env.rotate(round);
                    Vec3d batch{0, 0, 0};
                    // Shadow rays of the batch first, traced together (they share the origin).
                    std::size_t nr = 0;
                    for (int b = 0; b < o.batch; ++b, ++k) {
                        float u[3];
                        if (has_lights) {
                            seq_light.point(uint32_t(b), u);
                            LightSample ls = lights.sample(local, u[0], u[1], u[2]);
                            float cos_s = dot(ns, ls.wi), cos_g = dot(ng, ls.wi);
                            if (ls.pdf > 0.0f && cos_s > 0.0f && cos_g > 0.0f) {
                                float tmax = ls.delta ? ls.dist * (1.0f - 1e-5f) : ls.dist * (1.0f - 1e-4f);
                                rays[nr] = {trace::Tracer::offset_origin(p, ng, ls.wi), ls.wi, 0.0f, tmax};
                                contrib[nr++] = Vec3d(ls.value) * double(cos_s / ls.pdf);
                            }
                        }
                        if (has_env) {
                            seq_env.point(uint32_t(b), u);
                            float lx, ly, lz;
                            detail::cosine_hemisphere(u[0], u[1], &lx, &ly, &lz);
                            Vec3f d = frame.to_world({lx, ly, lz});
                            if (dot(d, ng) > 0.0f) {
                                rays[nr] = {trace::Tracer::offset_origin(p, ng, d), d, 0.0f, INFINITY};
                                contrib[nr++] = Vec3d(env) * kPi;
                            }
                        }
                    }
                    if (nr) {
                        tracer.occluded(std::span<const trace::TRay>(rays.data(), nr), std::span<uint8_t>(hit.data(), nr), true);
                        local_rays += nr;
                        for (std::size_t r = 0; r < nr; ++r)
                            if (!hit[r]) batch += contrib[r];
                    }
                    conv.add(batch, o.batch);
                }
                out.set_rgb(x, y, Color(conv.estimate()));
                counters.add(local_rays, k, 1, k >= uint64_t(o.max_samples) ? 1 : 0);
    });
    counters.write(stats, t0);
    return out;
}

}  // namespace delight::light
