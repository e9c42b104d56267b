// Atlas and texel-map time on the Cornell box shapes and on generated meshes (up to 1M triangles),
// and bake time per million texels per camera.
//   build/bench/bench_atlas [--triangles N]... [--cbox PATH] [--part-triangles N] [--scene PATH [--size S]]
// --scene: only the shapes of that scene (e.g. bench/scale.py's terrains), at S² (default 1024).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "delight/atlas/atlas.h"
#include "delight/bake/bake.h"
#include "delight/core/log.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"

using namespace delight;
using Clock = std::chrono::steady_clock;

static double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

static int g_part_triangles = 0;  // --part-triangles: AtlasOptions::part_triangles (0: its default)

/// A wavy height field of about n triangles over [−1,1]², smooth normals.
static scene::Mesh wavy_grid(std::size_t n) {
    int k = std::max(2, int(std::sqrt(double(n) / 2.0)));
    scene::Mesh m;
    m.id = "grid";
    for (int j = 0; j <= k; ++j)
        for (int i = 0; i <= k; ++i) {
            float x = -1 + 2.0f * i / k, y = -1 + 2.0f * j / k;
            float z = 0.15f * std::sin(6 * x) * std::cos(5 * y);
            m.positions.push_back({x, y, z});
            Vec3f dzx{1, 0, 0.9f * std::cos(6 * x) * std::cos(5 * y)}, dzy{0, 1, -0.75f * std::sin(6 * x) * std::sin(5 * y)};
            m.normals.push_back(normalize(cross(dzx, dzy)));
        }
    for (int j = 0; j < k; ++j)
        for (int i = 0; i < k; ++i) {
            uint32_t a = uint32_t(j * (k + 1) + i), b = a + 1, c = a + uint32_t(k + 1), d = c + 1;
            m.triangles.push_back({a, b, d});
            m.triangles.push_back({a, d, c});
        }
    return m;
}

static void time_mesh(const scene::Mesh& m, int size) {
    auto t0 = Clock::now();
    atlas::AtlasOptions ao;
    if (g_part_triangles > 0) ao.part_triangles = g_part_triangles;
    atlas::Atlas at = atlas::build_atlas(m, size, ao);
    double t_atlas = seconds_since(t0);
    t0 = Clock::now();
    atlas::TexelMap tm = atlas::build_texel_map(m, at, 4);
    double t_map = seconds_since(t0);
    std::printf("%-12s %9zu triangles  %5d²  %6d charts  %3d packs  atlas %8.3f s  texel map %7.3f s  (%zu texels used)\n", m.id.c_str(),
                m.triangles.size(), size, at.chart_count, at.packs, t_atlas, t_map,
                tm.count(atlas::TexelKind::Inside) + tm.count(atlas::TexelKind::Border));
}

int main(int argc, char** argv) {
    log::set_level(std::getenv("DELIGHT_VERBOSE") ? log::Level::Verbose : log::Level::Quiet);
    std::vector<std::size_t> sizes;
    std::string cbox = "../shared/data/mitsuba/cbox/cbox-rgb.xml", scene_path;
    int scene_size = 1024;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--triangles") && i + 1 < argc) sizes.push_back(std::strtoull(argv[++i], nullptr, 10));
        else if (!std::strcmp(argv[i], "--cbox") && i + 1 < argc) cbox = argv[++i];
        else if (!std::strcmp(argv[i], "--part-triangles") && i + 1 < argc) g_part_triangles = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) scene_path = argv[++i];
        else if (!std::strcmp(argv[i], "--size") && i + 1 < argc) scene_size = std::atoi(argv[++i]);
        else { std::fprintf(stderr, "unknown argument %s\n", argv[i]); return 1; }
    }
    if (!scene_path.empty()) {
        const scene::Scene s = scene::load_scene(scene_path);
        for (const auto& m : s.meshes)
            if (m.emitter < 0) time_mesh(m, scene_size);
        return 0;
    }
    if (sizes.empty()) sizes = {10000, 100000, 1000000};
    if (std::filesystem::exists(cbox)) {
        scene::Scene s = scene::load_scene(cbox);
        auto t0 = Clock::now();
        for (const auto& m : s.meshes)
            if (m.emitter < 0) time_mesh(m, 256);
        std::printf("cbox: all shapes %.3f s\n", seconds_since(t0));
    }
    for (std::size_t n : sizes) time_mesh(wavy_grid(n), 2048);

    // Bake throughput: one 2048² texture, 8 cameras around it.
    scene::Scene sc;
    sc.meshes.push_back(wavy_grid(20000));
    scene::Bsdf b;
    sc.bsdfs.push_back(b);
    sc.meshes[0].bsdf = 0;
    for (int c = 0; c < 8; ++c) {
        scene::Sensor se;
        double a = 2 * kPi * c / 8;
        scene::FilmRect f{256, 256, 0, 0, 256, 256};
        se.camera = scene::PerspectiveCamera(Transform::look_at({1.5 * std::cos(a), 1.5 * std::sin(a), 2.0}, {0, 0, 0}, {0, 0, 1}),
                                             60, scene::FovAxis::X, f);
        sc.sensors.push_back(se);
    }
    trace::Tracer tracer(sc);
    std::vector<bake::Capture> caps;
    std::vector<bake::PixelOwners> owners;
    for (std::size_t c = 0; c < sc.sensors.size(); ++c) {
        bake::Capture cap;
        cap.sensor = c;
        cap.image = image::Image(256, 256, 3, 0.5f);
        cap.valid.assign(256 * 256, 1);
        caps.push_back(cap);
        owners.push_back(bake::pixel_owners(sc, tracer, c, 0.9f));
    }
    atlas::Atlas at = atlas::build_atlas(sc.meshes[0], 2048, atlas::AtlasOptions{});
    atlas::TexelMap tm = atlas::build_texel_map(sc.meshes[0], at, 4);
    auto t0 = Clock::now();
    bake::BakeStats st;
    bake::bake_radiance(sc, tracer, 0, at, tm, caps, owners, bake::BakeOptions{}, &st);
    double t = seconds_since(t0);
    std::printf("bake: %zu texels × %zu cameras in %.3f s = %.3f s per million texels per camera (%zu samples)\n", st.texels,
                caps.size(), t, t / (double(st.texels) * 1e-6 * double(caps.size())), st.samples);
    return 0;
}
