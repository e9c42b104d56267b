// Hemisphere gather of indirect irradiance from a radiance per shape (observed or modelled).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>

#include "delight/core/parallel.h"
#include "delight/light/irradiance.h"
#include "sampling.h"

namespace delight::light {

Color lookup_bilinear(const image::Image& map, const atlas::Atlas& at, uint32_t triangle, float b1, float b2) {
    if (triangle >= at.triangles.size() || map.empty()) return Color{0.0f};
    const auto& t = at.triangles[triangle];
    Vec2f uv = at.uvs[t[0]] * (1 - b1 - b2) + at.uvs[t[1]] * b1 + at.uvs[t[2]] * b2;
    const int w = map.width(), h = map.height();
    float fx = uv.x * float(w) - 0.5f, fy = uv.y * float(h) - 0.5f;
    float x0f = std::floor(fx), y0f = std::floor(fy);
    float wx = fx - x0f, wy = fy - y0f;
    int x0 = std::clamp(int(x0f), 0, w - 1), x1 = std::clamp(int(x0f) + 1, 0, w - 1);
    int y0 = std::clamp(int(y0f), 0, h - 1), y1 = std::clamp(int(y0f) + 1, 0, h - 1);
    return (map.rgb(x0, y0) * (1 - wx) + map.rgb(x1, y0) * wx) * (1 - wy) + (map.rgb(x0, y1) * (1 - wx) + map.rgb(x1, y1) * wx) * wy;
}

image::Image gather_indirect(const scene::Scene& scene, const trace::Tracer& tracer, const RadianceField& field,
                             std::size_t shape, const atlas::TexelMap& texels, const SamplingOptions& o,
                             const image::Image* reference, EstimatorStats* stats, const std::vector<float>* noise_scale,
                             std::vector<float>* hit_distance) {
    if (hit_distance) hit_distance->assign(texels.kind.size(), INFINITY);
    auto t0 = std::chrono::steady_clock::now();
    const scene::Mesh& mesh = scene.meshes[shape];
    const int n = texels.size;
    image::Image out(n, n, 3);
    detail::Counters counters;
    const Sobol3 sobol;
    // Per shape: one-sided?, emitted radiance to subtract.
    std::vector<uint8_t> twosided(scene.meshes.size(), 0);
    std::vector<Color> emission(scene.meshes.size(), Color{0.0f});
    for (std::size_t s = 0; s < scene.meshes.size(); ++s) {
        const auto& m = scene.meshes[s];
        twosided[s] = m.bsdf >= 0 && scene.bsdfs[std::size_t(m.bsdf)].twosided;
        if (m.emitter >= 0) emission[s] = scene.emitters[std::size_t(m.emitter)].radiance;
    }
    detail::for_surface_texels(texels, [&](int x, int y, std::size_t i) {
                uint64_t local_rays = 0, local_capped = 0;
                const Vec3f p = texels.position[i], ns = texels.normal[i];
                const Vec3f ng = mesh.face_normal(std::size_t(texels.triangle[i]));
                const Frame frame(ns);
                const uint64_t key = (uint64_t(shape) << 40) ^ uint64_t(i) ^ 0x9e3779b97f4a7c15ULL;
                detail::ReplicatePoints seq(sobol, o.seed, key);
                // Every ray leaves on the side of ng, so all share one offset origin.
                const Vec3f origin = trace::Tracer::offset_origin(p, ng, ng);
                double ref = reference ? double(image::luminance(reference->rgb(x, y))) : 0.0;
                const double target = double(o.target_noise) * (noise_scale ? double((*noise_scale)[i]) : 1.0);
                detail::ReplicateMeans bm;
                constexpr int R = detail::ReplicatePoints::R;
                const uint32_t per = detail::per_round(o.batch);
                double inv_dist = 0.0;
                uint64_t hits = 0;
                for (;;) {
                    for (int r = 0; r < R; ++r)
                        for (uint32_t j = uint32_t(bm.per); j < uint32_t(bm.per) + per; ++j) {
                            float u[2];
                            seq.point(r, j, u, 2);
                            float lx, ly, lz;
                            detail::cosine_hemisphere(u[0], u[1], &lx, &ly, &lz);
                            Vec3f d = frame.to_world({lx, ly, lz});
                            if (dot(d, ng) <= 0.0f) continue;  // below the surface: no light from there
                            trace::Hit hit = tracer.intersect({origin, d, 0.0f, INFINITY}, false);
                            ++local_rays;
                            if (!hit.valid) continue;
                            inv_dist += 1.0 / std::max(double(hit.t), 1e-12);
                            ++hits;
                            const std::size_t s = hit.shape;
                            bool front = dot(d, hit.ng) < 0.0f;
                            if (!front && !twosided[s]) continue;  // the back of a one-sided surface is black
                            const image::Image* map = s < field.radiance.size() ? field.radiance[s] : nullptr;
                            const atlas::Atlas* at = s < field.atlases.size() ? field.atlases[s] : nullptr;
                            if (!map || !at) continue;
                            Color L = lookup_bilinear(*map, *at, hit.triangle, hit.b1, hit.b2);
                            if (front && scene.meshes[s].emitter >= 0) L = vmax(L - emission[s], Color{0.0f});
                            bm.sum[std::size_t(r)] += Vec3d(L);
                        }
                    bm.per += per;
                    const uint64_t k = bm.n();
                    if (k >= uint64_t(o.max_samples)) { ++local_capped; break; }
                    if (k >= uint64_t(o.min_samples) && bm.std_error(kPi) <= target * (bm.mean_luminance(kPi) + ref)) break;
                }
                out.set_rgb(x, y, Color(bm.estimate() * kPi));
                if (hit_distance && hits) (*hit_distance)[i] = float(double(hits) / inv_dist);
                counters.add(local_rays, local_rays, 1, local_capped);
    });
    counters.write(stats, t0);
    return out;
}

}  // namespace delight::light
