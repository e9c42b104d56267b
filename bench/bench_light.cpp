// Light tracer throughput (rays/s, photons/s) against plain closest-hit tracing of the very same
// rays in the same run: the rays the light tracer traced are recorded in a separate run, in the
// order it made them (each wave before the light tracer sorts it for Embree), then traced again
// through Tracer::intersect, batched (streams; full or cheap hit records) and one at a time
// (cheap records); the ratio is against the fastest.
//   build/bench/bench_light [--photons N] [--size S] [--repeat R] [--cbox PATH] [--only-wavefront]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/task_arena.h>

#include "delight/atlas/atlas.h"
#include "delight/core/log.h"
#include "delight/core/parallel.h"
#include "delight/light/light_tracer.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"
#include "timing.h"

using namespace delight;


/// Quad p0, p0+e1, p0+e1+e2, p0+e2; normal e1 × e2.
static scene::Mesh quad(Vec3f p0, Vec3f e1, Vec3f e2, const std::string& id) {
    scene::Mesh m;
    m.id = id;
    m.type = "rectangle";
    m.positions = {p0, p0 + e1, p0 + e1 + e2, p0 + e2};
    m.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

/// A Cornell-like room [−1,1]³ with inward walls, a ceiling light and a tall block, when the
/// Mitsuba scene is not there.
static scene::Scene hand_built_cbox() {
    scene::Scene sc;
    scene::Bsdf b;
    sc.bsdfs.push_back(b);
    auto add = [&](scene::Mesh m) {
        m.bsdf = 0;
        sc.meshes.push_back(std::move(m));
    };
    add(quad({-1, -1, -1}, {2, 0, 0}, {0, 2, 0}, "floor"));
    add(quad({-1, -1, 1}, {0, 2, 0}, {2, 0, 0}, "ceiling"));
    add(quad({-1, 1, -1}, {2, 0, 0}, {0, 0, 2}, "back"));
    add(quad({-1, -1, -1}, {0, 2, 0}, {0, 0, 2}, "left"));
    add(quad({1, -1, -1}, {0, 0, 2}, {0, 2, 0}, "right"));
    // A block of 5 faces standing on the floor.
    add(quad({-0.6f, -0.2f, -1}, {0.5f, 0, 0}, {0, 0, 1.2f}, "block_front"));
    add(quad({-0.6f, 0.3f, -1}, {0, 0, 1.2f}, {0.5f, 0, 0}, "block_back"));
    add(quad({-0.6f, -0.2f, -1}, {0, 0, 1.2f}, {0, 0.5f, 0}, "block_left"));
    add(quad({-0.1f, -0.2f, -1}, {0, 0.5f, 0}, {0, 0, 1.2f}, "block_right"));
    add(quad({-0.6f, -0.2f, 0.2f}, {0.5f, 0, 0}, {0, 0.5f, 0}, "block_top"));
    scene::Mesh light = quad({-0.25f, -0.25f, 0.99f}, {0.5f, 0, 0}, {0, 0.5f, 0}, "light");
    std::swap(light.triangles[0][1], light.triangles[0][2]);  // face down
    std::swap(light.triangles[1][1], light.triangles[1][2]);
    sc.meshes.push_back(light);
    scene::Emitter e;
    e.type = scene::Emitter::Type::Area;
    e.radiance = Color{10.0f};
    e.shape = int(sc.meshes.size()) - 1;
    sc.emitters.push_back(e);
    sc.meshes.back().emitter = 0;
    return sc;
}

static double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

int main(int argc, char** argv) {
    log::set_level(std::getenv("DELIGHT_VERBOSE") ? log::Level::Verbose : log::Level::Quiet);
    uint64_t photons = 4'000'000;
    int size = 256, repeat = 3;
    bool only_wavefront = false;  // profiling: the wavefront light tracer alone
    std::string cbox = "../shared/data/mitsuba/cbox/cbox-rgb.xml";
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--photons") && i + 1 < argc) photons = std::strtoull(argv[++i], nullptr, 10);
        else if (!std::strcmp(argv[i], "--size") && i + 1 < argc) size = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--cbox") && i + 1 < argc) cbox = argv[++i];
        else if (!std::strcmp(argv[i], "--only-wavefront")) only_wavefront = true;
    }
    std::printf("command:");
    for (int i = 0; i < argc; ++i) std::printf(" %s", argv[i]);
    std::printf("\nmachine: nproc %u, TBB threads %d\n", std::thread::hardware_concurrency(),
                tbb::this_task_arena::max_concurrency());

    scene::Scene sc;
    if (std::filesystem::exists(cbox)) {
        sc = scene::load_scene(cbox);
        std::printf("scene: %s\n", cbox.c_str());
    } else {
        sc = hand_built_cbox();
        std::printf("scene: hand-built Cornell-like room (%s not found)\n", cbox.c_str());
    }
    std::printf("scene: %zu shapes, %zu triangles, %zu emitters\n", sc.meshes.size(), sc.triangle_count(), sc.emitters.size());
    trace::Tracer tracer(sc);

    // Every shape that does not emit gets a size² atlas and albedo 0.5.
    std::vector<std::unique_ptr<atlas::Atlas>> atlases;
    std::vector<std::unique_ptr<atlas::TexelMap>> maps;
    image::Image albedo(size, size, 3, 0.5f);
    std::vector<light::TexelTarget> targets(sc.meshes.size());
    for (std::size_t m = 0; m < sc.meshes.size(); ++m) {
        if (sc.meshes[m].emitter >= 0) continue;
        atlases.push_back(std::make_unique<atlas::Atlas>(atlas::build_atlas(sc.meshes[m], size, atlas::AtlasOptions{})));
        maps.push_back(std::make_unique<atlas::TexelMap>(atlas::build_texel_map(sc.meshes[m], *atlases.back(), 4)));
        targets[m] = {atlases.back().get(), maps.back().get(), &albedo};
    }

    light::LightTracerOptions o;
    o.photons = photons;
    {  // warm-up (thread pool, page faults of the accumulators)
        light::LightTracerOptions w = o;
        w.photons = std::min<uint64_t>(photons, 200'000);
        light::trace_light(sc, tracer, targets, w);
    }
    // The wavefront runs' time by phase (LightTracerResult::phases), as shares of their sum.
    light::LightTracerPhases phases;
    auto print_phases = [&] {
        const double t = phases.total();
        if (!(t > 0.0)) return;
        std::printf("wavefront time by phase (thread-seconds of all its runs): Embree %.1f %%, hit loop %.1f %%, starts and "
                    "first rays %.1f %%, bounces and compaction %.1f %%, sort %.1f %%\n",
                    100 * phases.trace / t, 100 * phases.hits / t, 100 * phases.start / t, 100 * phases.bounce / t,
                    100 * phases.sort / t);
    };
    if (only_wavefront) {  // profiling: the wavefront light tracer alone
        o.wavefront = true;
        std::vector<double> rs;
        light::LightTracerResult res;
        for (int r = 0; r < repeat; ++r) {
            res = light::trace_light(sc, tracer, targets, o);
            rs.push_back(double(res.rays) / res.seconds);
            phases += res.phases;
        }
        std::printf("light tracer wavefront: %llu photons, %llu rays: %.2f Mrays/s (median of %d)\n", (unsigned long long)photons,
                    (unsigned long long)res.rays, median(rs) * 1e-6, repeat);
        print_phases();
        return 0;
    }
    // The light tracer's rays, recorded in a separate run (recording costs time and memory).
    std::vector<trace::TRay> rays;
    {
        light::LightTracerOptions rec = o;
        rec.wavefront = true;
        rec.record_rays = &rays;
        light::trace_light(sc, tracer, targets, rec);
    }
    std::printf("recorded %zu rays (%.0f MB)\n", rays.size(), double(rays.size() * sizeof(trace::TRay)) / 1e6);

    // Plain closest hits of the same rays: same order, same work-item sized chunks, all threads;
    // and the light tracer both ways, every one once a round (bench::run_rounds).
    constexpr std::size_t kChunk = 1 << 14;
    const std::size_t chunks = (rays.size() + kChunk - 1) / kChunk;
    tbb::enumerable_thread_specific<std::vector<trace::Hit>> hits_tls([] { return std::vector<trace::Hit>(kChunk); });
    auto batched = [&](bool full) {
        return [&, full] {
            parallel_for(chunks, 1, [&](std::size_t b, std::size_t e) {
                std::vector<trace::Hit>& hits = hits_tls.local();
                for (std::size_t c = b; c < e; ++c) {
                    std::size_t lo = c * kChunk, n = std::min(kChunk, rays.size() - lo);
                    tracer.intersect(std::span<const trace::TRay>(rays.data() + lo, n), std::span<trace::Hit>(hits.data(), n), full);
                }
            });
            return double(rays.size());
        };
    };
    std::vector<uint32_t> sink(chunks, 0);  // keeps the single hits alive
    auto tracer_run = [&](bool wavefront) {
        return [&, wavefront] {
            light::LightTracerOptions w = o;
            w.wavefront = wavefront;
            const light::LightTracerResult res = light::trace_light(sc, tracer, targets, w);
            phases += res.phases;
            return double(res.rays);
        };
    };
    std::vector<bench::Variant> v{
        {"light tracer, wavefront", false, tracer_run(true), {}, {}},
        {"light tracer, one by one", false, tracer_run(false), {}, {}},
        {"plain streams, full hit records", true, batched(true), {}, {}},
        {"plain streams, cheap hit records", true, batched(false), {}, {}},
        {"plain one by one, cheap records", true, [&] {
             parallel_for(chunks, 1, [&](std::size_t b, std::size_t e) {
                 for (std::size_t c = b; c < e; ++c) {
                     std::size_t lo = c * kChunk, n = std::min(kChunk, rays.size() - lo);
                     uint32_t s = 0;
                     for (std::size_t i = 0; i < n; ++i) s += tracer.intersect(rays[lo + i], false).triangle;
                     sink[c] = s;
                 }
             });
             return double(rays.size());
         }, {}, {}},
    };
    bench::run_rounds(v, repeat);
    std::printf("Mrays/s, median of %d rounds (each runs every way once, the order rotated); the light tracer's own time "
                "includes its setup and the fixed-point to irradiance conversion; cheap records: shape, triangle, barycentrics, "
                "ng, as the light tracer takes them:\n", repeat);
    std::printf("%.2f rays per photon\n", double(v[0].rays[0]) / double(photons));
    bench::print_rates(v, "  ");
    const bench::Ratio wf = bench::ratio_per_round(v, v[0]), one = bench::ratio_per_round(v, v[1]);
    std::printf("ratio light tracer / fastest plain (mostly: %s): wavefront %.3f (rounds %.3f–%.3f), one by one %.3f; "
                "CPU-time ratios %.3f, %.3f\n",
                wf.best.c_str(), wf.wall, wf.wall_min, wf.wall_max, one.wall, wf.cpu, one.cpu);
    print_phases();
    return 0;
}
