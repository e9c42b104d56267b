// Hemisphere gather of indirect irradiance from a radiance per shape (observed or modelled).
#include <algorithm>
#include <array>
#include <bit>
#include <atomic>
#include <chrono>
#include <cmath>
#include <span>

#include "delight/core/parallel.h"
#include "delight/core/simd.h"
#include "delight/light/irradiance.h"
#include "sampling.h"

namespace delight::light {

namespace {
/// Where a bilinear lookup of `map` at barycentrics (b1, b2) of atlas triangle `triangle` reads
/// (clamped at the map's edges), found before it reads (so that the reads can be prefetched).
struct Bilinear {
    const image::Image* map = nullptr;  // null: nothing to read (no map, triangle out of range)
    int x0 = 0, x1 = 0, y0 = 0, y1 = 0;
    float wx = 0, wy = 0;
};
inline Bilinear bilinear_at(const image::Image& map, const atlas::Atlas& at, uint32_t triangle, float b1, float b2) {
    Bilinear r;
    if (triangle >= at.triangles.size() || map.empty()) return r;
    const auto& t = at.triangles[triangle];
    const Vec2f uv = at.uvs[t[0]] * (1 - b1 - b2) + at.uvs[t[1]] * b1 + at.uvs[t[2]] * b2;
    const int w = map.width(), h = map.height();
    // No call for the floor: fx ≥ −0.5 after the clamp, so truncation of fx + 1 is it.
    const float fx = std::clamp(uv.x * float(w) - 0.5f, -0.5f, float(w) - 0.5f);
    const float fy = std::clamp(uv.y * float(h) - 0.5f, -0.5f, float(h) - 0.5f);
    const int xf = int(fx + 1.0f) - 1, yf = int(fy + 1.0f) - 1;
    r.map = &map;
    r.wx = fx - float(xf), r.wy = fy - float(yf);
    r.x0 = std::max(xf, 0), r.x1 = std::min(xf + 1, w - 1), r.y0 = std::max(yf, 0), r.y1 = std::min(yf + 1, h - 1);
    return r;
}
inline void prefetch(const Bilinear& b) {
    if (!b.map) return;
    const float* d = b.map->data().data();
    const std::size_t w = std::size_t(b.map->width()), c = std::size_t(b.map->channels());
    __builtin_prefetch(d + (std::size_t(b.y0) * w + std::size_t(b.x0)) * c);
    __builtin_prefetch(d + (std::size_t(b.y1) * w + std::size_t(b.x0)) * c);
}
inline Color read(const Bilinear& b) {
    if (!b.map) return Color{0.0f};
    const image::Image& m = *b.map;
    const float wx = b.wx, wy = b.wy;
    return (m.rgb(b.x0, b.y0) * (1 - wx) + m.rgb(b.x1, b.y0) * wx) * (1 - wy) + (m.rgb(b.x0, b.y1) * (1 - wx) + m.rgb(b.x1, b.y1) * wx) * wy;
}
}  // namespace

Color lookup_bilinear(const image::Image& map, const atlas::Atlas& at, uint32_t triangle, float b1, float b2) {
    return read(bilinear_at(map, at, triangle, b1, b2));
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
        if (m.emitter >= 0 && field.minus_emission) emission[s] = scene.emitters[std::size_t(m.emitter)].radiance;
    }
    // Per shape, what a hit on it reads.
    struct Source {
        const float* px = nullptr;  // its radiance map (null: the shape returns no light)
        const float* px_back = nullptr;  // a two-sided shape's map of its geometric back (null: px)
        int wi = 0, stride = 0;     // the map's width and channels
        float w = 0, h = 0;         // its size
        const std::array<uint32_t, 3>* tri = nullptr;  // its atlas
        const Vec2f* uv = nullptr;
        std::size_t ntri = 0;
        bool twosided = false, emits = false;
        Color emission{0.0f};  // subtracted from the front of an emitter
    };
    std::vector<Source> sources(scene.meshes.size());
    for (std::size_t s = 0; s < scene.meshes.size(); ++s) {
        Source& sr = sources[s];
        sr.twosided = twosided[s];
        sr.emits = scene.meshes[s].emitter >= 0 && field.minus_emission;
        sr.emission = emission[s];
        const image::Image* map = s < field.radiance.size() ? field.radiance[s] : nullptr;
        const atlas::Atlas* at = s < field.atlases.size() ? field.atlases[s] : nullptr;
        if (!map || !at || map->empty()) continue;
        sr.px = map->data().data();
        if (const image::Image* b = s < field.back.size() ? field.back[s] : nullptr;
            b && sr.twosided && b->width() == map->width() && b->height() == map->height() && b->channels() == map->channels())
            sr.px_back = b->data().data();
        sr.wi = map->width(), sr.stride = map->channels();
        sr.w = float(map->width()), sr.h = float(map->height());
        sr.tri = at->triangles.data(), sr.uv = at->uvs.data(), sr.ntri = at->triangles.size();
    }
    constexpr int R = detail::ReplicatePoints::R;
    const uint32_t per = detail::per_round(o.batch);
    const uint32_t max_per = uint32_t(std::max<int64_t>(per, (int64_t(o.max_samples) + R - 1) / R));
    const uint32_t min_per = uint32_t(std::clamp<int64_t>((int64_t(o.min_samples) + R - 1) / R, per, max_per));
    // A texel's part of a group of texels traced together: points [j0, j1) of each of its
    // replicates; its sums, rays, hits and Σ 1/distance come back here.
    struct Job {
        std::size_t i = 0;
        int x = 0, y = 0;
        uint32_t j0 = 0, j1 = 0;
        detail::ReplicateMeans bm;
        uint64_t rays = 0, hits = 0;
        double inv_dist = 0.0;
    };
    // Traces the jobs' points as one Embree call, then looks up their hits' radiance.
    //
    // The rays go to Embree in the order of their points' cells in the unit square (Morton
    // order, about 16 rays a cell), which the concentric map keeps together as narrow cones of
    // directions; the texels of a group are neighbours in one row of the atlas (a few hundred
    // rays in all), so a cell's rays leave from nearly one point in nearly one direction: packets
    // (where Tracer::packets says they pay) that Embree traces faster than the same rays in
    // sample order (`bench_irradiance --size 96`, cbox, Xeon Skylake-SP: 8.7 against 6.1 Mrays/s for the fastest plain way at 128 rays a
    // texel, 7.8 against 5.8 at 32; cbox's gather stage 10.9–11.3 → 7.8–8.0 s). The results do not
    // depend on the order but for the rounding of the float sums; which texels go together
    // depends only on their row, never on the thread.
    auto trace_group = [&](std::span<Job> jobs) {
        static_assert(R == 8, "one group of eight lanes a point");
        std::size_t n = 0;
        for (const Job& jb : jobs) n += std::size_t(jb.j1 - jb.j0) * R;
        for (Job& jb : jobs) jb.bm.per = jb.j1;
        if (n == 0) return;
        // log2 of the number of cells: n / 16 rounded down to a power of two (at most 2^10).
        const int bits = std::clamp(int(std::bit_width(n / 16)) - 1, 0, 10);
        const uint32_t bx = uint32_t(bits + 1) / 2, by = uint32_t(bits) / 2;
        thread_local std::vector<float> wx, wy, wz;
        thread_local std::vector<uint16_t> cell, slot;  // slot: job · R + replicate
        thread_local std::vector<uint8_t> below;
        thread_local std::vector<uint32_t> order;
        thread_local std::vector<std::array<Vec3f, 2>> origins;  // per job: above, below the surface
        for (auto* v : {&wx, &wy, &wz}) v->resize(n);
        cell.resize(n), slot.resize(n), below.resize(n), order.resize(n), origins.resize(jobs.size());
        // Spreads the low bits of x to the even bit positions.
        auto spread = [](simd::v8u x) {
            x = (x | (x << 4)) & 0x0F0F0F0Fu;
            x = (x | (x << 2)) & 0x33333333u;
            return (x | (x << 1)) & 0x55555555u;
        };
        std::size_t k = 0;
        for (std::size_t q = 0; q < jobs.size(); ++q) {
            Job& jb = jobs[q];
            const Vec3f p = texels.position[jb.i], ns = texels.normal[jb.i];
            const Vec3f ng = mesh.face_normal(std::size_t(texels.triangle[jb.i]));
            const Frame frame(ns);
            const uint64_t key = (uint64_t(shape) << 40) ^ uint64_t(jb.i) ^ 0x9e3779b97f4a7c15ULL;
            const detail::ReplicatePoints seq(sobol, o.seed, key);
            // Rays leave on the side of ng their direction is on: one of two offset origins. As
            // in Mitsuba 3, every direction above the shading plane counts, those below the
            // geometric plane leaving through the surface.
            origins[q] = {trace::Tracer::offset_origin(p, ng, ng), trace::Tracer::offset_origin(p, ng, -ng)};
            // Ray k of a point is replicate k mod R: the eight replicates of one point made together.
            const Sobol3::Scramble8 scr = Sobol3::join(seq.pack(0, 1, 2, 3), seq.pack(4, 5, 6, 7));
            for (uint32_t j = jb.j0; j < jb.j1; ++j, k += R) {
                using namespace simd;
                v8f u[2], lx, ly, lz;
                sobol.point8(v8u{} + j, scr, u, 2);
                detail::cosine_hemisphere8(u[0], u[1], &lx, &ly, &lz);
                const v8f dx = frame.s.x * lx + frame.t.x * ly + frame.n.x * lz;
                const v8f dy = frame.s.y * lx + frame.t.y * ly + frame.n.y * lz;
                const v8f dz = frame.s.z * lx + frame.t.z * ly + frame.n.z * lz;
                const v8i down = dx * ng.x + dy * ng.y + dz * ng.z <= 0.0f;
                // u < 1 and scaling by a power of two is exact: q < 2^b.
                const v8i qx = to_int(u[0] * float(1u << bx)), qy = to_int(u[1] * float(1u << by));
                const v8u c = spread(reinterpret_cast<v8u>(qx)) | (spread(reinterpret_cast<v8u>(qy)) << 1);
                for (std::size_t l = 0; l < 8; ++l) {
                    wx[k + l] = dx[l], wy[k + l] = dy[l], wz[k + l] = dz[l];
                    cell[k + l] = uint16_t(c[l]);
                    slot[k + l] = uint16_t(q * R + l);
                    below[k + l] = down[l] ? 1 : 0;
                }
            }
            jb.rays += uint64_t(jb.j1 - jb.j0) * R;
        }
        // Counting sort by cell (stable: within a cell, job and sample order).
        std::array<uint32_t, (1u << 10) + 1> start{};
        for (std::size_t r = 0; r < n; ++r) ++start[std::size_t(cell[r]) + 1];
        for (std::size_t c = 1; c <= (std::size_t(1) << bits); ++c) start[c] += start[c - 1];
        for (std::size_t r = 0; r < n; ++r) order[start[cell[r]]++] = uint32_t(r);
        // Every direction lies above the shading plane (by construction).
        thread_local trace::RayBatch batch(true);
        thread_local std::vector<uint16_t> sorted_slot;
        batch.clear();
        sorted_slot.resize(n);
        for (std::size_t s = 0; s < n; ++s) {
            const uint32_t r = order[s];
            const uint16_t sl = slot[r];
            batch.push(trace::TRay{origins[sl / R][below[r]], {wx[r], wy[r], wz[r]}, 0.0f, INFINITY});
            sorted_slot[s] = sl;
        }
        tracer.intersect(batch, trace::Order::Sorted);
        // The hits' radiance lookups in two passes: where each reads (four hits at a time;
        // prefetched), then the reads (the radiance maps are read at random texels). Sums per
        // job and replicate in float over at most kFlush rays, then into the double sums.
        struct Lookup {
            const float* p00;     // the bilinear footprint's first texel
            uint32_t dx, dy;      // offsets (floats) to its right and lower neighbours (0 at the map's edges)
            float wx, wy;
            const Color* emission;  // subtracted (the front of an emitter), or null
            uint16_t slot;
            uint16_t c1;  // offset of the green and (twice) blue channel: 1, or 0 for a grey map
        };
        thread_local std::vector<Lookup> lookups;
        thread_local std::vector<std::array<float, 3>> acc;
        constexpr std::size_t kFlush = 256 * R;  // rays
        for (std::size_t k0 = 0; k0 < n; k0 += kFlush) {
            const std::size_t k1 = std::min(n, k0 + kFlush);
            lookups.clear();
            for (std::size_t k = k0; k < k1; k += 4) {
                using namespace simd;
                const trace::RayBatch::Hits4 h = batch.hits4(k);
                const v4i hit = reinterpret_cast<v4i>(h.shape != ~0u);
                if (!any(hit)) continue;
                const v4f inv = 1.0f / max(h.t, v4f{} + 1e-12f);
                for (int l = 0; l < 4; ++l)
                    if (hit[l]) {
                        Job& jb = jobs[sorted_slot[k + std::size_t(l)] / R];
                        jb.inv_dist += double(inv[l]);
                        ++jb.hits;
                    }
                // Texel coordinates of the hits (lanes that read nothing keep 0).
                v4f ux{}, uy{};
                v4i reads{};
                const Source* src[4] = {};
                for (int l = 0; l < 4; ++l) {
                    if (!hit[l]) continue;
                    const Source& sr = sources[h.shape[l]];
                    if (!sr.px || (!h.front[l] && !sr.twosided) || h.triangle[l] >= sr.ntri) continue;
                    const auto& t = sr.tri[h.triangle[l]];
                    const float b1 = h.b1[l], b2 = h.b2[l], b0 = 1 - b1 - b2;
                    const Vec2f uv = sr.uv[t[0]] * b0 + sr.uv[t[1]] * b1 + sr.uv[t[2]] * b2;
                    ux[l] = uv.x * sr.w, uy[l] = uv.y * sr.h;
                    src[l] = &sr;
                    reads[l] = -1;
                }
                if (!any(reads)) continue;
                v4f w{}, hh{};
                for (int l = 0; l < 4; ++l)
                    if (src[l]) w[l] = src[l]->w, hh[l] = src[l]->h;
                // No call for the floor: fx ≥ −0.5 after the clamp, so truncation of fx + 1 is it.
                const v4f fx = min(max(ux - 0.5f, v4f{} - 0.5f), w - 0.5f), fy = min(max(uy - 0.5f, v4f{} - 0.5f), hh - 0.5f);
                const v4i xf = to_int(fx + 1.0f) - 1, yf = to_int(fy + 1.0f) - 1;
                const v4f wxs = fx - to_float(xf), wys = fy - to_float(yf);
                const v4i wm1 = to_int(w) - 1, hm1 = to_int(hh) - 1;
                const v4i x0 = select(xf < 0, v4i{}, xf), y0 = select(yf < 0, v4i{}, yf);
                const v4i x1 = select(xf + 1 > wm1, wm1, xf + 1), y1 = select(yf + 1 > hm1, hm1, yf + 1);
                for (int l = 0; l < 4; ++l) {
                    if (!reads[l]) continue;
                    const Source& sr = *src[l];
                    Lookup& lk = lookups.emplace_back();
                    lk.p00 = (!h.front[l] && sr.px_back ? sr.px_back : sr.px) +
                             (std::size_t(y0[l]) * std::size_t(sr.wi) + std::size_t(x0[l])) * sr.stride;
                    lk.dx = uint32_t(x1[l] - x0[l]) * uint32_t(sr.stride);
                    lk.dy = uint32_t(y1[l] - y0[l]) * uint32_t(sr.wi) * uint32_t(sr.stride);
                    lk.wx = wxs[l], lk.wy = wys[l];
                    lk.emission = h.front[l] && sr.emits ? &sr.emission : nullptr;
                    lk.slot = sorted_slot[k + std::size_t(l)];
                    lk.c1 = sr.stride >= 3 ? 1 : 0;
                    __builtin_prefetch(lk.p00);
                    __builtin_prefetch(lk.p00 + lk.dy);
                }
            }
            acc.assign(jobs.size() * R, {0.0f, 0.0f, 0.0f});
            for (const Lookup& lk : lookups) {
                const float *a = lk.p00, *b = a + lk.dx, *c = a + lk.dy, *d = c + lk.dx;
                const float wxs = lk.wx, wys = lk.wy;
                const std::size_t g = lk.c1, bl = 2 * g;
                Color L((a[0] * (1 - wxs) + b[0] * wxs) * (1 - wys) + (c[0] * (1 - wxs) + d[0] * wxs) * wys,
                        (a[g] * (1 - wxs) + b[g] * wxs) * (1 - wys) + (c[g] * (1 - wxs) + d[g] * wxs) * wys,
                        (a[bl] * (1 - wxs) + b[bl] * wxs) * (1 - wys) + (c[bl] * (1 - wxs) + d[bl] * wxs) * wys);
                if (lk.emission) L = vmax(L - *lk.emission, Color{0.0f});
                std::array<float, 3>& sm = acc[lk.slot];
                sm[0] += L.x, sm[1] += L.y, sm[2] += L.z;
            }
            for (std::size_t q = 0; q < jobs.size(); ++q)
                for (std::size_t r = 0; r < std::size_t(R); ++r) {
                    const std::array<float, 3>& sm = acc[q * R + r];
                    jobs[q].bm.sum[r] += Vec3d(sm[0], sm[1], sm[2]);
                }
        }
    };
    // Texels go together along a row (never across rows, so that the groups do not depend on
    // how the rows are split between threads) until a group holds kGroupRays rays or
    // kGroupTexels texels.
    constexpr std::size_t kGroupRays = 256, kGroupTexels = 32;
    auto for_rows = [&](auto&& row) {
        parallel_for(std::size_t(n), 1, [&](std::size_t y0, std::size_t y1) {
            for (std::size_t y = y0; y < y1; ++y) row(int(y));
        });
    };
    // Pass 1, a pilot per texel: `per` points of each replicate; what it says of the variance.
    struct Pilot {
        Color sum{0.0f};                ///< of the radiance over the pilot's points
        float var = 0.0f, mean = 0.0f;  ///< per-sample variance and mean of the luminance of E_i
        float inv_dist = 0.0f;
        uint32_t hits = 0, rays = 0;
    };
    std::vector<Pilot> pilot(texels.kind.size());  // 32 bytes a texel
    auto on_surface = [&](std::size_t i) {
        return texels.kind[i] == atlas::TexelKind::Inside || texels.kind[i] == atlas::TexelKind::Border;
    };
    for_rows([&](int y) {
        thread_local std::vector<Job> jobs;
        std::size_t group_rays = 0;
        auto flush = [&] {
            trace_group(jobs);
            for (const Job& jb : jobs) {
                const double se = jb.bm.std_error(kPi);
                Pilot& pl = pilot[jb.i];
                pl.sum = Color(jb.bm.estimate() * double(jb.bm.n()));
                pl.var = float(se * se * double(jb.bm.n()));
                pl.mean = float(jb.bm.mean_luminance(kPi));
                pl.inv_dist = float(jb.inv_dist);
                pl.hits = uint32_t(jb.hits);
                pl.rays = uint32_t(jb.rays);
            }
            jobs.clear();
            group_rays = 0;
        };
        for (int x = 0; x < n; ++x) {
            const std::size_t i = texels.index(x, y);
            if (!on_surface(i)) continue;
            Job& jb = jobs.emplace_back();
            jb.i = i, jb.x = x, jb.y = y, jb.j0 = 0, jb.j1 = min_per;
            group_rays += std::size_t(min_per) * R;
            if (group_rays >= kGroupRays || jobs.size() >= kGroupTexels) flush();
        }
        if (!jobs.empty()) flush();
    });
    // Pass 2: the sample count of texel i comes from its neighbours' pilots (5×5 texels, itself
    // left out), never from its own samples, so that stopping cannot favour some outcomes of the
    // estimate (stopping on a texel's own spread biased E_i low where a few bright directions
    // dominate and the target was loose). The pilot's points stay in the estimate.
    parallel_for(std::size_t(n), 1, [&](std::size_t ya, std::size_t yb) {
        detail::Counters::Tally tally;
        thread_local std::vector<Job> jobs;
        std::size_t group_rays = 0;
        auto finish = [&](const Job& jb) {
            const Pilot& pl = pilot[jb.i];
            const uint64_t rays = pl.rays + jb.rays, hits = pl.hits + jb.hits;
            const double inv_dist = double(pl.inv_dist) + jb.inv_dist;
            Vec3d more{0, 0, 0};
            for (const Vec3d& v : jb.bm.sum) more += v;
            const Vec3d sum = Vec3d(pl.sum) + more;
            out.set_rgb(jb.x, jb.y, Color(sum * (kPi / (double(jb.j1) * R))));
            if (hit_distance && hits) (*hit_distance)[jb.i] = float(double(hits) / inv_dist);
            tally.add(rays, rays, 1, jb.j1 >= max_per ? 1 : 0);
        };
        auto flush = [&] {
            trace_group(jobs);
            for (const Job& jb : jobs) finish(jb);
            jobs.clear();
            group_rays = 0;
        };
        for (std::size_t yy = ya; yy < yb; ++yy) {
            const int y = int(yy);
            for (int x = 0; x < n; ++x) {
                const std::size_t i = texels.index(x, y);
                if (!on_surface(i)) continue;
                const detail::NeighbourPilot np = detail::neighbour_pilot(
                    texels, x, y, [&](std::size_t j) { return pilot[j].var; }, [&](std::size_t j) { return pilot[j].mean; });
                const double ref = reference ? double(image::luminance(reference->rgb(x, y))) : 0.0;
                const double target = double(o.target_noise) * (noise_scale ? double((*noise_scale)[i]) : 1.0);
                const uint32_t need = detail::points_needed(np.var, target * (np.mean + ref), min_per, max_per);
                Job jb;
                jb.i = i, jb.x = x, jb.y = y, jb.j0 = min_per, jb.j1 = need;
                if (need <= min_per) {  // the pilot was enough
                    finish(jb);
                    continue;
                }
                jobs.push_back(jb);
                group_rays += std::size_t(need - min_per) * R;
                if (group_rays >= kGroupRays || jobs.size() >= kGroupTexels) flush();
            }
            if (!jobs.empty()) flush();
        }
        counters.add(tally);
    });
    counters.write(stats, t0);
    return out;
}

}  // namespace delight::light
