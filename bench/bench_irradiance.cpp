// Throughput of the per-texel estimators (E_d by next-event estimation, the E_i gather) against
// plain Embree tracing of rays of the same kind, from the same texels, in the same run:
//   E_d:    shadow rays from every texel point to uniform points on the area lights (same tmax
//           rule), traced with Tracer::occluded one by one and as streams (16 rays, or a texel's
//           rays, coherent or not), and E_d's own rays, recorded, traced plain: the headline ratio
//           is against the fastest of all, a second one against its own rays only;
//   gather: cosine-distributed closest-hit rays from every texel point (Tracer::intersect with
//           the cheap hit record, as the gather uses it).
// Sample counts are fixed (min = max) so that both sides trace the same number of rays.
//   build/bench/bench_irradiance [--scene PATH] [--size S] [--samples N] [--repeat R] [--only ed|ed-delight|gather|gather-delight|smooth]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "delight/atlas/atlas.h"
#include "delight/core/parallel.h"
#include "delight/core/random.h"
#include "delight/core/simd.h"
#include "delight/core/sobol.h"
#include "delight/light/emitter_sampler.h"
#include "delight/light/irradiance.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"
#include "timing.h"

using namespace delight;


/// CPU seconds (all threads) of the run that median_time returned last (timing.h).
static double last_cpu = 0.0;
template <class F> static double median_time(int repeat, F&& f) {
    const bench::Times t = bench::median_times(repeat, f);
    last_cpu = t.cpu;
    return t.wall;
}

int main(int argc, char** argv) {
    std::string path = "datasets/cbox/scene.xml";
    int size = 128, samples = 256, repeat = 3;
    std::string only;  // "ed" or "gather": time only that estimator and its baseline (for profiling)
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) path = argv[++i];
        else if (!std::strcmp(argv[i], "--size") && i + 1 < argc) size = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--samples") && i + 1 < argc) samples = std::max(16, std::atoi(argv[++i]) / 16 * 16);
        else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--only") && i + 1 < argc) only = argv[++i];
        else { std::fprintf(stderr, "unknown argument %s\n", argv[i]); return 1; }
    }
    std::printf("command:");
    for (int i = 0; i < argc; ++i) std::printf(" %s", argv[i]);
    std::printf("\nmachine: nproc %u\n", std::thread::hardware_concurrency());
    if (!std::filesystem::exists(path)) { std::fprintf(stderr, "%s not found (run from the repository root)\n", path.c_str()); return 1; }
    scene::Scene sc = scene::load_scene(path);
    trace::Tracer tracer(sc);
    light::EmitterSampler lights(sc);
    std::printf("scene: %s, %zu shapes, %zu triangles; textures %d², %d samples per texel, median of %d\n", path.c_str(),
                sc.meshes.size(), sc.triangle_count(), size, samples, repeat);

    // Atlases and texel maps of the non-emitters; a constant radiance field for the gather.
    std::vector<atlas::Atlas> atlases(sc.meshes.size());
    std::vector<atlas::TexelMap> maps(sc.meshes.size());
    std::vector<image::Image> radiance(sc.meshes.size());
    light::RadianceField field;
    field.radiance.assign(sc.meshes.size(), nullptr);
    field.atlases.assign(sc.meshes.size(), nullptr);
    std::vector<std::size_t> shapes;
    for (std::size_t s = 0; s < sc.meshes.size(); ++s) {
        atlases[s] = atlas::build_atlas(sc.meshes[s], size, atlas::AtlasOptions{});
        maps[s] = atlas::build_texel_map(sc.meshes[s], atlases[s], 4);
        radiance[s] = image::Image(size, size, 3);
        for (float& v : radiance[s].data()) v = 0.5f;
        field.radiance[s] = &radiance[s];
        field.atlases[s] = &atlases[s];
        if (sc.meshes[s].emitter < 0) shapes.push_back(s);
    }

    // Rounds of 32 samples, as recover's defaults (SolveOptions::direct_sampling and gather_sampling).
    light::SamplingOptions so{.batch = 32, .min_samples = samples, .max_samples = samples, .target_noise = 0.0f, .seed = 1};
    if (only == "smooth") {
        // The indirect smoothing alone (σ = 3 texels, the default), on a noisy field.
        std::vector<image::Image> noisy(sc.meshes.size());
        Pcg32 nr(3);
        for (std::size_t s : shapes) {
            noisy[s] = image::Image(size, size, 3);
            for (float& v : noisy[s].data()) v = 0.5f + 0.1f * nr.next_float();
        }
        double checksum = 0.0;
        double sm_t = median_time(repeat, [&] {
            checksum = 0.0;
            for (std::size_t s : shapes) {
                const image::Image sm = light::smooth_on_surface(noisy[s], maps[s], 3.0f);
                for (float v : sm.data()) checksum += double(v);
            }
        });
        double gain_t = median_time(repeat, [&] {
            for (std::size_t s : shapes) (void)light::smoothing_gain(maps[s], 3.0f);
        });
        std::printf("smoothing (sigma 3 texels) of %zu shapes at %d²: %.3f s (sum of the results %.9g); its gain map: %.3f s\n",
                    shapes.size(), size, sm_t, checksum, gain_t);
        return 0;
    }
    Pcg32 rng(5);
    // --- E_d as delight computes it.
    if (only.rfind("gather", 0) != 0) {  // "ed", "ed-delight" or all
    uint64_t ed_shared = 0;  // of delight's samples, those answered by a point or spot light's one ray (its last run)
    auto ed_delight = [&] {
        uint64_t n = 0;
        ed_shared = 0;
        for (std::size_t s : shapes) {
            light::EstimatorStats st;
            light::direct_irradiance(sc, tracer, lights, s, maps[s], so, &st);
            n += st.rays;
            ed_shared += st.shared;
        }
        return double(n);
    };
    if (only == "ed-delight") {  // profiling: delight's E_d alone
        uint64_t n = 0;
        double t = median_time(repeat, [&] { n = uint64_t(ed_delight()); });
        std::printf("E_d:    delight %.2f Mrays/s (%llu rays, %.2f s)\n", double(n) / t * 1e-6, (unsigned long long)n, t);
        return 0;
    }
    // --- Plain shadow rays of the same kind: texel point → uniform point on an area light triangle.
    std::vector<trace::TRay> shadow;
    std::vector<std::pair<Vec3f, Vec3f>> light_tris;  // (p0, e1), (e2, -) packed below
    std::vector<std::array<Vec3f, 3>> tris;
    for (const auto& m : sc.meshes)
        if (m.emitter >= 0)
            for (const auto& t : m.triangles) tris.push_back({m.positions[t[0]], m.positions[t[1]], m.positions[t[2]]});
    for (std::size_t s : shapes) {
        const atlas::TexelMap& tm = maps[s];
        for (std::size_t i = 0; i < tm.kind.size(); ++i) {
            if (tm.kind[i] != atlas::TexelKind::Inside && tm.kind[i] != atlas::TexelKind::Border) continue;
            Vec3f p = tm.position[i], n = sc.meshes[s].face_normal(std::size_t(tm.triangle[i]));
            for (int k = 0; k < samples && !tris.empty(); ++k) {
                const auto& t = tris[std::size_t(rng.next_float() * float(tris.size())) % tris.size()];
                float a = std::sqrt(rng.next_float()), b = rng.next_float();
                Vec3f q = t[0] + (t[1] - t[0]) * (a * (1 - b)) + (t[2] - t[0]) * (a * b);
                Vec3f d = q - p;
                float dist = length(d);
                d = d / dist;
                if (dot(d, n) <= 0.0f) continue;
                shadow.push_back({trace::Tracer::offset_origin(p, n, d), d, 0.0f, dist * (1.0f - 1e-4f)});
            }
        }
    }
    // --- What E_d spends besides tracing: its light samples alone, one at a time (Sobol point +
    // EmitterSampler::sample) and four at a time as E_d makes them (point4 + sample4).
    {
        const Sobol3 sobol;
        auto time_sampling = [&](bool four, double* checksum) {
            std::atomic<uint64_t> count{0};
            double t = median_time(repeat, [&] {
                count = 0;
                *checksum = 0.0;
                for (std::size_t s : shapes) {
                    const atlas::TexelMap& tm = maps[s];
                    std::vector<float> acc(std::size_t(tm.size), 0.0f);
                    parallel_for(std::size_t(tm.size), 1, [&](std::size_t y0, std::size_t y1) {
                        light::EmitterSampler::Local local;
                        uint64_t c = 0;
                        for (std::size_t y = y0; y < y1; ++y)
                            for (int x = 0; x < tm.size; ++x) {
                                std::size_t i = tm.index(x, int(y));
                                if (tm.kind[i] != atlas::TexelKind::Inside && tm.kind[i] != atlas::TexelKind::Border) continue;
                                lights.prepare(tm.position[i], local);
                                Sobol3::Scramble sc[4];
                                for (uint32_t l = 0; l < 4; ++l) sc[l] = Sobol3::scramble(uint32_t(i) * 4 + l);
                                if (!four) {
                                    for (int k = 0; k < samples; ++k) {
                                        float u[2];
                                        sobol.point(uint32_t(k / 4), sc[k % 4], u, 2);
                                        light::LightSample ls = lights.sample(local, 0.5f, u[0], u[1]);
                                        acc[y] += ls.pdf > 0.0f ? ls.value.x / ls.pdf * ls.wi.z : 0.0f;
                                    }
                                } else {
                                    const Sobol3::Scramble4 s4 = Sobol3::pack(sc[0], sc[1], sc[2], sc[3]);
                                    for (int k = 0; k < samples; k += 4) {
                                        simd::v4f u[2];
                                        sobol.point4(simd::v4u{} + uint32_t(k / 4), s4, u, 2);
                                        light::EmitterSampler::Sample4 ls;
                                        lights.sample4(local, simd::v4f{} + 0.5f, u[0], u[1], ls);
                                        const simd::v4f v = ls.vr / simd::select(ls.pdf > 0.0f, ls.pdf, simd::v4f{} + 1.0f) * ls.wz;
                                        acc[y] += simd::hsum(simd::select(ls.pdf > 0.0f, v, simd::v4f{}));
                                    }
                                }
                                c += uint64_t(samples);
                            }
                        count += c;
                    });
                    for (float a : acc) *checksum += a;
                }
            });
            return t / double(count) * 1e9 * double(std::thread::hardware_concurrency());
        };
        double sum1 = 0.0, sum4 = 0.0;
        const double one = time_sampling(false, &sum1), four = time_sampling(true, &sum4);
        std::printf("E_d sampling alone (prepare + Sobol point + light sample, no rays), ns per sample per thread: one at a time "
                    "%.1f, four at a time %.1f (checksums %.6g, %.6g)\n",
                    one, four, sum1, sum4);
    }
    // Delight's E_d and the plain ways, each once a round (bench::run_rounds). A set of shadow
    // rays in runs (run r: rays [start[r], start[r + 1])), each run traced as one stream.
    struct Runs {
        const std::vector<trace::TRay>* rays;
        std::vector<uint8_t>* occ;
        std::vector<std::size_t> start;
        std::size_t grain;  // runs a task: about 4096 rays
    };
    auto runs_of = [](const std::vector<trace::TRay>& rays, std::vector<uint8_t>& occ, std::vector<std::size_t> start) {
        const std::size_t n = std::max<std::size_t>(1, start.size() - 1);
        return Runs{&rays, &occ, std::move(start), std::max<std::size_t>(1, 4096 * n / std::max<std::size_t>(1, rays.size()))};
    };
    auto every = [](std::size_t n, std::size_t k) {  // runs of k (the last one shorter)
        std::vector<std::size_t> start;
        for (std::size_t lo = 0; lo < n; lo += k) start.push_back(lo);
        start.push_back(n);
        return start;
    };
    auto streams = [&](Runs set, bool coherent) {
        return [&tracer, set = std::move(set), coherent] {
            parallel_for(set.start.size() - 1, set.grain, [&](std::size_t a, std::size_t b) {
                for (std::size_t r = a; r < b; ++r) {
                    const std::size_t lo = set.start[r], m = set.start[r + 1] - lo;
                    tracer.occluded(std::span<const trace::TRay>(set.rays->data() + lo, m), std::span<uint8_t>(set.occ->data() + lo, m),
                                    coherent);
                }
            });
            return double(set.rays->size());
        };
    };
    // Runs written straight into Embree's records (Tracer::occluded(RayBatch&)), the rays written
    // into the batch inside the timing as the TRay streams convert theirs; flagged coherent as
    // E_d flags its batches (Tracer::packets decides).
    auto in_place = [&](Runs set) {
        return [&tracer, set = std::move(set)] {
            parallel_for(set.start.size() - 1, set.grain, [&](std::size_t a, std::size_t b) {
                thread_local trace::RayBatch batch;
                for (std::size_t r = a; r < b; ++r) {
                    const std::size_t lo = set.start[r], m = set.start[r + 1] - lo;
                    batch.clear();
                    for (std::size_t i = 0; i < m; ++i) batch.push((*set.rays)[lo + i]);
                    tracer.occluded(batch, trace::Order::OneOrigin);
                    for (std::size_t i = 0; i < m; ++i) (*set.occ)[lo + i] = batch.t(i) < 0.0f;
                }
            });
            return double(set.rays->size());
        };
    };
    std::vector<uint8_t> occ(shadow.size());
    const double n_shadow = double(shadow.size());
    const std::size_t k = std::size_t(samples);
    std::vector<bench::Variant> ed{
        {"delight", false, ed_delight, {}, {}},
        {"one by one", true, [&] {
             parallel_for(shadow.size(), 4096, [&](std::size_t a, std::size_t b) {
                 for (std::size_t i = a; i < b; ++i) occ[i] = tracer.occluded(shadow[i]);
             });
             return n_shadow;
         }, {}, {}},
        {"streams of 16, coherent", true, streams(runs_of(shadow, occ, every(shadow.size(), 16)), true), {}, {}},
        {"streams of a texel's rays, coherent", true, streams(runs_of(shadow, occ, every(shadow.size(), k)), true), {}, {}},
        {"streams of a texel's rays, incoherent", true, streams(runs_of(shadow, occ, every(shadow.size(), k)), false), {}, {}},
        {"in place (RayBatch)", true, in_place(runs_of(shadow, occ, every(shadow.size(), k))), {}, {}},
    };
    // --- E_d's own rays, recorded in a separate run (its active rays, each texel's trace call as
    // one run, in the order traced), traced plain the same two ways.
    std::vector<trace::TRay> own;
    std::vector<uint32_t> runs;
    {
        light::SamplingOptions rec = so;
        rec.record_rays = &own;
        rec.record_runs = &runs;
        for (std::size_t s : shapes) light::direct_irradiance(sc, tracer, lights, s, maps[s], rec, nullptr);
    }
    std::vector<std::size_t> run_start(runs.size() + 1, 0);
    for (std::size_t r = 0; r < runs.size(); ++r) run_start[r + 1] = run_start[r] + runs[r];
    std::vector<uint8_t> own_occ(own.size());
    std::printf("E_d:    recorded E_d's own %zu rays in %zu runs (%.1f a run)\n", own.size(), runs.size(),
                double(own.size()) / double(std::max<std::size_t>(1, runs.size())));
    ed.push_back({"E_d's own rays, a run a stream, coherent", true, streams(runs_of(own, own_occ, run_start), true), {}, {}});
    ed.push_back({"E_d's own rays, in place (RayBatch)", true, in_place(runs_of(own, own_occ, run_start)), {}, {}});
    {  // Whether Embree's packets and its incoherent streams answer alike (they are different kernels).
        streams(runs_of(shadow, occ, every(shadow.size(), k)), true)();
        const std::vector<uint8_t> coh = occ;
        streams(runs_of(shadow, occ, every(shadow.size(), k)), false)();
        std::size_t differ = 0;
        for (std::size_t i = 0; i < occ.size(); ++i) differ += occ[i] != coh[i];
        std::printf("E_d:    coherent (packets) and incoherent streams disagree on %zu of %zu shadow rays\n", differ, occ.size());
    }
    bench::run_rounds(ed, repeat);
    std::printf("E_d:    Mrays/s, median of %d rounds (each runs every way once, the order rotated):\n", repeat);
    bench::print_rates(ed);
    const bench::Ratio edr = bench::ratio_per_round(ed, ed[0]);
    std::printf("E_d:    ratio delight / fastest plain (mostly: %s; Embree packets %s): %.3f (rounds %.3f–%.3f); CPU-time ratio %.3f\n",
                edr.best.c_str(), tracer.packets() ? "on" : "off", edr.wall, edr.wall_min, edr.wall_max, edr.cpu);
    {  // Against E_d's own rays only (the two last ways): what Embree does with exactly its rays.
        const std::vector<bench::Variant> mine{ed[0], ed[ed.size() - 2], ed[ed.size() - 1]};
        const bench::Ratio r = bench::ratio_per_round(mine, ed[0]);
        std::printf("E_d:    ratio delight / its own rays traced plain (mostly: %s): %.3f (rounds %.3f–%.3f); CPU-time ratio %.3f\n",
                    r.best.c_str(), r.wall, r.wall_min, r.wall_max, r.cpu);
    }
    if (ed_shared > 0) {
        // A point or spot light's samples from one texel are all one ray, which delight traces
        // once: rays per second then undercount what it does. Per round: the time the fastest
        // plain way needs for one ray per sample that takes one (E_d's own rays plus the shared
        // samples), over delight's time for the whole estimate.
        const double naive = double(own.size() + ed_shared);
        std::vector<double> q;
        for (std::size_t r = 0; r < ed[0].t.size(); ++r) {
            double best = 0.0;
            for (const bench::Variant& v : ed)
                if (v.plain) best = std::max(best, v.rays[r] / v.t[r].wall);
            q.push_back(naive / best / ed[0].t[r].wall);
        }
        std::sort(q.begin(), q.end());
        std::printf("E_d:    %llu samples took a point or spot light's one ray a texel; ratio plain Embree tracing one ray per "
                    "sample (%.0f rays at the fastest plain way's rate) / delight's whole estimate, in time: %.3f (rounds "
                    "%.3f–%.3f)\n",
                    (unsigned long long)ed_shared, naive, q[q.size() / 2], q.front(), q.back());
    }
    }
    if (only == "ed") return 0;

    // --- Gather as delight computes it.
    auto g_delight = [&] {
        uint64_t n = 0;
        for (std::size_t s : shapes) {
            light::EstimatorStats st;
            light::gather_indirect(sc, tracer, field, s, maps[s], so, nullptr, &st);
            n += st.rays;
        }
        return double(n);
    };
    if (only == "gather-delight") {  // profiling: delight's gather alone
        uint64_t n = 0;
        double t = median_time(repeat, [&] { n = uint64_t(g_delight()); });
        std::printf("gather: delight %.2f Mrays/s (%llu rays, %.2f s)\n", double(n) / t * 1e-6, (unsigned long long)n, t);
        return 0;
    }
    // --- Plain closest-hit rays, cosine-distributed from the same texels.
    std::vector<trace::TRay> rays;
    for (std::size_t s : shapes) {
        const atlas::TexelMap& tm = maps[s];
        for (std::size_t i = 0; i < tm.kind.size(); ++i) {
            if (tm.kind[i] != atlas::TexelKind::Inside && tm.kind[i] != atlas::TexelKind::Border) continue;
            Vec3f p = tm.position[i], n = sc.meshes[s].face_normal(std::size_t(tm.triangle[i]));
            Frame f(n);
            for (int k = 0; k < samples; ++k) {
                float r = std::sqrt(rng.next_float()), phi = 2.0f * 3.14159265f * rng.next_float();
                Vec3f d = f.to_world({r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0f, 1 - r * r))});
                rays.push_back({trace::Tracer::offset_origin(p, n, d), d, 0.0f, INFINITY});
            }
        }
    }
    std::vector<trace::Hit> hits(rays.size());
    // The same rays with each texel's sorted by direction as delight's gather orders its own
    // (about 16 rays a cell of directions: n / 32 sectors of azimuth, each split in elevation at
    // cos²θ = ½), for the plain way that shows what delight's own work costs on top of Embree.
    std::vector<trace::TRay> sorted = rays;
    std::vector<std::size_t> sorted_start{0};
    {
        const int sectors = std::max(1, samples / 32);
        std::size_t off = 0;
        for (std::size_t s : shapes) {
            const atlas::TexelMap& tm = maps[s];
            for (std::size_t i = 0; i < tm.kind.size(); ++i) {
                if (tm.kind[i] != atlas::TexelKind::Inside && tm.kind[i] != atlas::TexelKind::Border) continue;
                const Frame f(sc.meshes[s].face_normal(std::size_t(tm.triangle[i])));
                auto cell = [&](const trace::TRay& r) {
                    const Vec3f l = f.to_local(r.d);
                    const float phi = std::atan2(l.y, l.x) + 3.14159265f;
                    return std::min(sectors - 1, int(phi / (2 * 3.14159265f) * float(sectors))) * 2 + (l.z * l.z > 0.5f ? 1 : 0);
                };
                std::stable_sort(sorted.begin() + std::ptrdiff_t(off), sorted.begin() + std::ptrdiff_t(off) + samples,
                                 [&](const trace::TRay& a, const trace::TRay& b) { return cell(a) < cell(b); });
                off += std::size_t(samples);
                sorted_start.push_back(off);
            }
        }
    }
    const double n_rays = double(rays.size());
    auto gstreams = [&](std::size_t k, bool coherent) {
        return [&, k, coherent] {
            parallel_for(rays.size() / k, std::max<std::size_t>(1, 1024 / k), [&](std::size_t a, std::size_t b) {
                for (std::size_t c = a; c < b; ++c)
                    tracer.intersect(std::span<const trace::TRay>(rays.data() + c * k, k), std::span<trace::Hit>(hits.data() + c * k, k),
                                     false, coherent);
            });
            return double(rays.size() / k * k);
        };
    };
    // Each texel's rays sorted by direction, one stream a texel.
    auto gsorted = [&](bool coherent) {
        return [&, coherent] {
            parallel_for(sorted_start.size() - 1, 8, [&](std::size_t a, std::size_t b) {
                for (std::size_t c = a; c < b; ++c) {
                    const std::size_t lo = sorted_start[c], m = sorted_start[c + 1] - lo;
                    tracer.intersect(std::span<const trace::TRay>(sorted.data() + lo, m), std::span<trace::Hit>(hits.data() + lo, m),
                                     false, coherent);
                }
            });
            return n_rays;
        };
    };
    std::vector<bench::Variant> g{
        {"delight", false, g_delight, {}, {}},
        {"one by one", true, [&] {
             parallel_for(rays.size(), 4096, [&](std::size_t a, std::size_t b) {
                 for (std::size_t i = a; i < b; ++i) hits[i] = tracer.intersect(rays[i], false);
             });
             return n_rays;
         }, {}, {}},
        {"streams of 256", true, gstreams(256, false), {}, {}},
        {"streams of 16, coherent", true, gstreams(16, true), {}, {}},
        {"streams of 256, coherent", true, gstreams(256, true), {}, {}},
        {"sorted by direction, coherent", true, gsorted(true), {}, {}, true},
        {"sorted by direction, incoherent", true, gsorted(false), {}, {}, true},
    };
    {
        gstreams(256, true)();
        const std::vector<trace::Hit> coh = hits;
        gstreams(256, false)();
        std::size_t differ = 0;
        for (std::size_t i = 0; i < rays.size() / 256 * 256; ++i)
            differ += hits[i].valid != coh[i].valid || hits[i].shape != coh[i].shape || hits[i].triangle != coh[i].triangle ||
                      hits[i].t != coh[i].t || hits[i].b1 != coh[i].b1 || hits[i].b2 != coh[i].b2;
        std::printf("gather: coherent (packets) and incoherent streams disagree on %zu of %zu hits (shape, triangle, t, b1, b2)\n",
                    differ, rays.size());
    }
    bench::run_rounds(g, repeat);
    std::printf("gather: Mrays/s of closest hits (cheap hit records), median of %d rounds:\n", repeat);
    bench::print_rates(g);
    const bench::Ratio gr = bench::ratio_per_round(g, g[0]), go = bench::ratio_per_round(g, g[0], true);
    std::printf("gather: ratio delight / fastest plain on rays in the order made (mostly: %s): %.3f (rounds %.3f–%.3f); CPU-time ratio %.3f\n",
                gr.best.c_str(), gr.wall, gr.wall_min, gr.wall_max, gr.cpu);
    std::printf("gather: ratio delight / fastest plain, rays sorted by direction allowed (mostly: %s): %.3f (rounds %.3f–%.3f); CPU-time ratio %.3f\n",
                go.best.c_str(), go.wall, go.wall_min, go.wall_max, go.cpu);
    return 0;
}
