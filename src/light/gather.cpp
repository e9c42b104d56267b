// Hemisphere gather of indirect irradiance from a radiance per shape (observed or modelled).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>

#include "delight/core/parallel.h"
#include "delight/core/simd.h"
#include "delight/light/irradiance.h"
#include "sampling.h"

namespace delight::light {

namespace {
/// Bilinear lookup of `map` at barycentrics (b1, b2) of atlas triangle `triangle` (clamped at the
/// map's edges); no call for the floor (fx ≥ −0.5 after the clamp, so truncation of fx + 1 is it).
inline Color bilinear(const image::Image& map, const atlas::Atlas& at, uint32_t triangle, float b1, float b2) {
    if (triangle >= at.triangles.size() || map.empty()) return Color{0.0f};
    const auto& t = at.triangles[triangle];
    const Vec2f uv = at.uvs[t[0]] * (1 - b1 - b2) + at.uvs[t[1]] * b1 + at.uvs[t[2]] * b2;
    const int w = map.width(), h = map.height();
    const float fx = std::clamp(uv.x * float(w) - 0.5f, -0.5f, float(w) - 0.5f);
    const float fy = std::clamp(uv.y * float(h) - 0.5f, -0.5f, float(h) - 0.5f);
    const int xf = int(fx + 1.0f) - 1, yf = int(fy + 1.0f) - 1;
    const float wx = fx - float(xf), wy = fy - float(yf);
    const int x0 = std::max(xf, 0), x1 = std::min(xf + 1, w - 1), y0 = std::max(yf, 0), y1 = std::min(yf + 1, h - 1);
    return (map.rgb(x0, y0) * (1 - wx) + map.rgb(x1, y0) * wx) * (1 - wy) + (map.rgb(x0, y1) * (1 - wx) + map.rgb(x1, y1) * wx) * wy;
}
}  // namespace

Color lookup_bilinear(const image::Image& map, const atlas::Atlas& at, uint32_t triangle, float b1, float b2) {
    return bilinear(map, at, triangle, b1, b2);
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
    constexpr int R = detail::ReplicatePoints::R;
    const uint32_t per = detail::per_round(o.batch);
    const uint32_t max_per = uint32_t(std::max<int64_t>(per, (int64_t(o.max_samples) + R - 1) / R));
    const uint32_t min_per = uint32_t(std::clamp<int64_t>((int64_t(o.min_samples) + R - 1) / R, per, max_per));
    // Traces points [j0, j1) of every replicate of texel i into bm; counts rays and hit distances.
    auto trace_points = [&](std::size_t i, uint32_t j0, uint32_t j1, detail::ReplicateMeans& bm, uint64_t& rays,
                            double& inv_dist, uint64_t& hits) {
        const Vec3f p = texels.position[i], ns = texels.normal[i];
        const Vec3f ng = mesh.face_normal(std::size_t(texels.triangle[i]));
        const Frame frame(ns);
        const uint64_t key = (uint64_t(shape) << 40) ^ uint64_t(i) ^ 0x9e3779b97f4a7c15ULL;
        const detail::ReplicatePoints seq(sobol, o.seed, key);
        // Every ray leaves on the side of ng, so all share one offset origin.
        const Vec3f origin = trace::Tracer::offset_origin(p, ng, ng);
        // All of the texel's rays first, then one Embree stream for them (cheaper per ray than
        // one call each), then their radiance.
        thread_local std::vector<trace::TRay> rays_buf;
        thread_local std::vector<trace::Hit> hits_buf;
        thread_local std::vector<uint8_t> owner;
        rays_buf.clear();
        owner.clear();
        // Four replicates at a time: their point j, cosine-distributed, in the world.
        static_assert(R % 4 == 0);
        Sobol3::Scramble4 scr[R / 4];
        for (int g = 0; g < R / 4; ++g) scr[g] = seq.pack(4 * g, 4 * g + 1, 4 * g + 2, 4 * g + 3);
        for (uint32_t j = j0; j < j1; ++j)
            for (int g = 0; g < R / 4; ++g) {
                using namespace simd;
                v4f u[2], lx, ly, lz;
                sobol.point4(v4u{} + j, scr[g], u, 2);
                detail::cosine_hemisphere4(u[0], u[1], &lx, &ly, &lz);
                const v4f dx = frame.s.x * lx + frame.t.x * ly + frame.n.x * lz;
                const v4f dy = frame.s.y * lx + frame.t.y * ly + frame.n.y * lz;
                const v4f dz = frame.s.z * lx + frame.t.z * ly + frame.n.z * lz;
                const v4i above = dx * ng.x + dy * ng.y + dz * ng.z > 0.0f;  // below the surface: no light from there
                for (int l = 0; l < 4; ++l) {
                    if (!above[l]) continue;
                    rays_buf.push_back({origin, {dx[l], dy[l], dz[l]}, 0.0f, INFINITY});
                    owner.push_back(uint8_t(4 * g + l));
                }
            }
        hits_buf.resize(rays_buf.size());
        tracer.intersect(rays_buf, hits_buf, false);
        rays += rays_buf.size();
        for (std::size_t k = 0; k < rays_buf.size(); ++k) {
            const trace::Hit& hit = hits_buf[k];
            if (!hit.valid) continue;
            inv_dist += 1.0 / std::max(double(hit.t), 1e-12);
            ++hits;
            const std::size_t s = hit.shape;
            bool front = dot(rays_buf[k].d, hit.ng) < 0.0f;
            if (!front && !twosided[s]) continue;  // the back of a one-sided surface is black
            const image::Image* map = s < field.radiance.size() ? field.radiance[s] : nullptr;
            const atlas::Atlas* at = s < field.atlases.size() ? field.atlases[s] : nullptr;
            if (!map || !at) continue;
            Color L = bilinear(*map, *at, hit.triangle, hit.b1, hit.b2);
            if (front && scene.meshes[s].emitter >= 0) L = vmax(L - emission[s], Color{0.0f});
            bm.sum[owner[k]] += Vec3d(L);
        }
        bm.per = j1;
    };
    // Pass 1, a pilot per texel: `per` points of each replicate; what it says of the variance.
    struct Pilot {
        Color sum{0.0f};                ///< of the radiance over the pilot's points
        float var = 0.0f, mean = 0.0f;  ///< per-sample variance and mean of the luminance of E_i
        float inv_dist = 0.0f;
        uint32_t hits = 0, rays = 0;
    };
    std::vector<Pilot> pilot(texels.kind.size());  // 32 bytes a texel
    detail::for_surface_texels(texels, [&](int, int, std::size_t i) {
        detail::ReplicateMeans bm;
        uint64_t rays = 0, hits = 0;
        double inv_dist = 0.0;
        trace_points(i, 0, min_per, bm, rays, inv_dist, hits);
        double se = bm.std_error(kPi);
        Pilot& pl = pilot[i];
        pl.sum = Color(bm.estimate() * double(bm.n()));
        pl.var = float(se * se * double(bm.n()));
        pl.mean = float(bm.mean_luminance(kPi));
        pl.inv_dist = float(inv_dist);
        pl.hits = uint32_t(hits);
        pl.rays = uint32_t(rays);
    });
    // Pass 2: the sample count of texel i comes from its neighbours' pilots (5×5 texels, itself
    // left out), never from its own samples, so that stopping cannot favour some outcomes of the
    // estimate (stopping on a texel's own spread biased E_i low where a few bright directions
    // dominate and the target was loose). The pilot's points stay in the estimate.
    detail::for_surface_texels(texels, counters, [&](int x, int y, std::size_t i, detail::Counters::Tally& tally) {
        const Pilot& pl = pilot[i];
        const detail::NeighbourPilot np = detail::neighbour_pilot(
            texels, x, y, [&](std::size_t j) { return pilot[j].var; }, [&](std::size_t j) { return pilot[j].mean; });
        const double ref = reference ? double(image::luminance(reference->rgb(x, y))) : 0.0;
        const double target = double(o.target_noise) * (noise_scale ? double((*noise_scale)[i]) : 1.0);
        const uint32_t need = detail::points_needed(np.var, target * (np.mean + ref), min_per, max_per);
        uint64_t rays = pl.rays, hits = pl.hits;
        double inv_dist = pl.inv_dist;
        detail::ReplicateMeans more;
        if (need > min_per) trace_points(i, min_per, need, more, rays, inv_dist, hits);
        const Vec3d sum = Vec3d(pl.sum) + more.estimate() * double(more.n());
        out.set_rgb(x, y, Color(sum * (kPi / (double(need) * R))));
        if (hit_distance && hits) (*hit_distance)[i] = float(double(hits) / inv_dist);
        tally.add(rays, rays, 1, need >= max_per ? 1 : 0);
    });
    counters.write(stats, t0);
    return out;
}

}  // namespace delight::light
