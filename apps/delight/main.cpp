// delight: the command line. Parses arguments with CLI11, calls the library, maps errors to exit
// codes (usage 1, input 2, I/O 3, solver 4).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "delight/atlas/atlas.h"
#include "delight/bake/bake.h"
#include "delight/bake/captures.h"
#include "delight/core/error.h"
#include "delight/core/log.h"
#include "delight/core/parallel.h"
#include "delight/export/obj.h"
#include "delight/image/image.h"
#include "delight/render/render.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"

namespace fs = std::filesystem;
using namespace delight;

namespace {

struct Common {
    std::vector<std::string> defines;  // -D name=value
    int threads = 0;
    bool quiet = false, verbose = false;
};

void add_common(CLI::App* cmd, Common& c) {
    cmd->add_option("-D,--define", c.defines, "Override a <default> of the scene: -D name=value")->type_name("NAME=VALUE");
    cmd->add_option("--threads", c.threads, "Worker threads (0: all cores)");
    cmd->add_flag("-q,--quiet", c.quiet, "Only warnings and errors");
    cmd->add_flag("-v,--verbose", c.verbose, "More detail in the log");
}

scene::LoadOptions load_options(const Common& c) {
    scene::LoadOptions o;
    for (const std::string& d : c.defines) {
        auto eq = d.find('=');
        if (eq == std::string::npos || eq == 0)
            throw Error(ErrorKind::Usage, fmt::format("-D expects NAME=VALUE, got '{}'", d));
        o.defines[d.substr(0, eq)] = d.substr(eq + 1);
    }
    return o;
}

const char* emitter_type_name(scene::Emitter::Type t) {
    switch (t) {
        case scene::Emitter::Type::Area: return "area";
        case scene::Emitter::Type::Point: return "point";
        case scene::Emitter::Type::Spot: return "spot";
        case scene::Emitter::Type::Constant: return "constant";
    }
    return "?";
}

std::string color_str(const Color& c) { return fmt::format("({:.6g}, {:.6g}, {:.6g})", c.x, c.y, c.z); }

int cmd_info(const std::string& path, const Common& c) {
    scene::Scene s = scene::load_scene(path, load_options(c));
    fmt::print("scene {}\n", s.path);
    fmt::print("shapes: {} ({} triangles)\n", s.meshes.size(), s.triangle_count());
    for (const auto& m : s.meshes) {
        std::string bsdf = "none";
        if (m.bsdf >= 0) {
            const auto& b = s.bsdfs[std::size_t(m.bsdf)];
            std::string refl = b.reflectance.is_bitmap ? "bitmap " + fs::path(b.reflectance.filename).filename().string()
                                                       : color_str(b.reflectance.value);
            bsdf = b.is_diffuse() ? fmt::format("{}diffuse {}", b.twosided ? "twosided " : "", refl) : b.type;
            if (!b.id.empty()) bsdf += " [" + b.id + "]";
        }
        fmt::print("  {:<20} {:<9} {:>8} triangles  area {:<12.6g} bsdf {}{}\n", m.id, m.type, m.triangles.size(), m.area(),
                   bsdf, m.emitter >= 0 ? "  (area emitter)" : "");
    }
    fmt::print("emitters: {}\n", s.emitters.size());
    for (const auto& e : s.emitters) {
        std::string what;
        switch (e.type) {
            case scene::Emitter::Type::Area:
                what = fmt::format("radiance {} on shape {}", color_str(e.radiance), s.meshes[std::size_t(e.shape)].id);
                break;
            case scene::Emitter::Type::Point: {
                Vec3d p = e.position();
                what = fmt::format("intensity {} at ({:.6g}, {:.6g}, {:.6g})", color_str(e.intensity), p.x, p.y, p.z);
                break;
            }
            case scene::Emitter::Type::Spot: {
                Vec3d p = e.position();
                what = fmt::format("intensity {} at ({:.6g}, {:.6g}, {:.6g}), cutoff {:.4g}°, beam {:.4g}°{}",
                                   color_str(e.intensity), p.x, p.y, p.z, e.cutoff_angle, e.beam_width,
                                   e.texture ? ", textured" : "");
                break;
            }
            case scene::Emitter::Type::Constant: what = fmt::format("radiance {}", color_str(e.radiance)); break;
        }
        fmt::print("  {:<20} {:<9} {}\n", e.id.empty() ? "-" : e.id, emitter_type_name(e.type), what);
    }
    fmt::print("sensors: {}\n", s.sensors.size());
    for (std::size_t i = 0; i < s.sensors.size(); ++i) {
        const auto& se = s.sensors[i];
        const auto& f = se.camera.film();
        Vec3d p = se.camera.position();
        std::string crop = (f.crop_w != f.width || f.crop_h != f.height)
                               ? fmt::format(" (crop {}x{}+{}+{} of {}x{})", f.crop_w, f.crop_h, f.crop_x, f.crop_y, f.width, f.height)
                               : "";
        fmt::print("  {:<20} {}x{}{}  x_fov {:.4f}°  at ({:.6g}, {:.6g}, {:.6g})  spp {}\n",
                   se.id.empty() ? fmt::format("#{}", i) : se.id, se.width(), se.height(), crop, se.camera.x_fov_deg(), p.x,
                   p.y, p.z, se.sample_count);
    }
    fmt::print("integrator: {} (max_depth {})\n", s.integrator.type, s.integrator.max_depth);
    return 0;
}

struct RenderArgs {
    std::string scene, sensor, out;
    int spp = 0, max_depth = -2;
    uint64_t seed = 0;
    bool variance = false;
};

bool has_exr_ext(const std::string& p) {
    std::string e = fs::path(p).extension().string();
    for (auto& ch : e) ch = char(std::tolower(ch));
    return e == ".exr";
}

int cmd_render(const RenderArgs& a, const Common& c) {
    scene::Scene s = scene::load_scene(a.scene, load_options(c));
    if (s.sensors.empty()) throw Error(ErrorKind::Input, Location{s.path}, "the scene has no sensor to render");
    s.require_diffuse();
    std::vector<std::size_t> which;
    bool single_file = has_exr_ext(a.out);
    if (!a.sensor.empty()) which.push_back(s.find_sensor(a.sensor));
    else if (single_file) which.push_back(0);
    else for (std::size_t i = 0; i < s.sensors.size(); ++i) which.push_back(i);
    if (!single_file) {
        std::error_code ec;
        fs::create_directories(a.out, ec);
        if (ec) throw Error(ErrorKind::IO, Location{a.out}, "cannot create folder: " + ec.message());
    } else if (fs::path(a.out).has_parent_path() && !fs::exists(fs::path(a.out).parent_path())) {
        throw Error(ErrorKind::IO, Location{a.out}, "folder does not exist");
    }
    trace::Tracer tracer(s);
    render::RenderOptions ro;
    ro.spp = a.spp;
    ro.max_depth = a.max_depth;
    ro.seed = a.seed;
    for (std::size_t idx : which) {
        const auto& se = s.sensors[idx];
        std::string name = se.id.empty() ? std::to_string(idx) : se.id;
        std::string out = single_file ? a.out : (fs::path(a.out) / (name + ".exr")).string();
        render::RenderResult r = render::render_view(s, tracer, idx, ro);
        image::write(r.mean, out);
        if (a.variance) {
            fs::path p(out);
            image::write(r.variance, (p.parent_path() / (p.stem().string() + "_variance.exr")).string());
        }
        log::info("sensor {}: {}x{} in {:.2f} s, {:.1f} Mrays/s -> {}", name, se.width(), se.height(), r.seconds,
                  r.seconds > 0 ? double(r.rays) / r.seconds * 1e-6 : 0.0, out);
    }
    return 0;
}

struct BakeArgs {
    std::string scene, images, out;
    std::vector<std::string> image_overrides;  // ID=FILE
    atlas::AtlasOptions atlas;
    bake::BakeOptions bake;
    std::string texture_range, fusion = "mean", hole_fill = "inpaint";
    bool no_mixed_rejection = false, force = false;
};

/// Refuses to write into an existing, non-empty output folder unless --force.
void prepare_output(const std::string& out, bool force) {
    if (fs::exists(out) && !fs::is_directory(out)) throw Error(ErrorKind::IO, Location{out}, "output exists and is not a folder");
    if (fs::exists(out) && !fs::is_empty(out) && !force)
        throw Error(ErrorKind::Usage, fmt::format("output folder {} exists; use --force to write into it", out));
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw Error(ErrorKind::IO, Location{out}, "cannot create folder: " + ec.message());
}

void parse_bake_options(BakeArgs& a) {
    if (!a.texture_range.empty()) {
        auto colon = a.texture_range.find(':');
        try {
            if (colon == std::string::npos) throw std::invalid_argument("no colon");
            a.atlas.min_size = std::stoi(a.texture_range.substr(0, colon));
            a.atlas.max_size = std::stoi(a.texture_range.substr(colon + 1));
        } catch (const std::exception&) {
            throw Error(ErrorKind::Usage, fmt::format("--texture-range expects MIN:MAX, got '{}'", a.texture_range));
        }
        if (a.atlas.min_size < 8 || a.atlas.max_size < a.atlas.min_size)
            throw Error(ErrorKind::Usage, fmt::format("--texture-range {}: need 8 <= MIN <= MAX", a.texture_range));
    }
    if (a.fusion == "mean") a.bake.fusion = bake::Fusion::WeightedMean;
    else if (a.fusion == "median") a.bake.fusion = bake::Fusion::Median;
    else if (a.fusion == "trimmed") a.bake.fusion = bake::Fusion::TrimmedMean;
    else throw Error(ErrorKind::Usage, fmt::format("--fusion must be mean, median or trimmed, got '{}'", a.fusion));
    if (a.hole_fill == "inpaint") a.bake.hole_fill = bake::HoleFill::Inpaint;
    else if (a.hole_fill == "none") a.bake.hole_fill = bake::HoleFill::None;
    else throw Error(ErrorKind::Usage, fmt::format("--hole-fill must be inpaint or none, got '{}'", a.hole_fill));
    a.bake.reject_mixed = !a.no_mixed_rejection;
}

image::Image coverage_image(const bake::RadianceMap& m) {
    image::Image img(m.size, m.size, 1);
    for (std::size_t i = 0; i < m.state.size(); ++i) img.data()[i] = float(static_cast<uint8_t>(m.state[i]));
    return img;
}

int cmd_bake(BakeArgs& a, const Common& c) {
    parse_bake_options(a);
    scene::Scene s = scene::load_scene(a.scene, load_options(c));
    s.require_diffuse();
    bake::CaptureOptions co;
    co.dir = a.images;
    for (const std::string& kv : a.image_overrides) {
        auto eq = kv.find('=');
        if (eq == std::string::npos || eq == 0) throw Error(ErrorKind::Usage, fmt::format("--image expects ID=FILE, got '{}'", kv));
        co.overrides.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
    }
    std::vector<bake::Capture> captures = bake::load_captures(s, co);
    prepare_output(a.out, a.force);
    fs::create_directories(fs::path(a.out) / "maps");
    fs::create_directories(fs::path(a.out) / "meshes");
    trace::Tracer tracer(s);
    std::vector<bake::PixelOwners> owners;
    if (a.bake.reject_mixed)
        for (const auto& cap : captures) owners.push_back(bake::pixel_owners(s, tracer, cap.sensor, a.bake.crease_cos, a.bake.mixed_dilation));
    for (std::size_t i = 0; i < s.meshes.size(); ++i) {
        const scene::Mesh& m = s.meshes[i];
        if (m.emitter >= 0) continue;  // emitters are known, not recovered
        auto t0 = std::chrono::steady_clock::now();
        std::string why;
        int size = atlas::choose_texture_size(m, s.sensors, a.atlas, &why);
        atlas::Atlas at = atlas::build_atlas(m, size, a.atlas);
        atlas::TexelMap tm = atlas::build_texel_map(m, at, a.atlas.padding);
        auto t1 = std::chrono::steady_clock::now();
        bake::BakeStats st;
        bake::RadianceMap rm = bake::bake_radiance(s, tracer, i, at, tm, captures, owners, a.bake, &st);
        bake::fill_holes(rm, tm, a.bake, bake::next_to_emitter(s, i), a.atlas.padding);
        auto t2 = std::chrono::steady_clock::now();
        fs::path maps = fs::path(a.out) / "maps";
        image::write(rm.radiance, (maps / (m.id + "_radiance.exr")).string());
        image::write(rm.variance, (maps / (m.id + "_variance.exr")).string());
        image::write(rm.count, (maps / (m.id + "_count.exr")).string());
        image::write(coverage_image(rm), (maps / (m.id + "_coverage.exr")).string());
        exporter::write_obj((fs::path(a.out) / "meshes" / (m.id + ".obj")).string(), m, at);
        log::info("{}: texture {}² ({}), {} charts; {} texels, {} observed, {} holes{}; "
                  "rejected samples: {} back-facing, {} outside, {} occluded, {} mixed; atlas {:.2f} s, bake {:.2f} s",
                  m.id, size, why, at.chart_count, st.texels, st.observed, st.holes,
                  a.bake.hole_fill == bake::HoleFill::Inpaint && st.holes ? " (inpainted)" : "", st.backfacing, st.outside,
                  st.occluded, st.mixed, std::chrono::duration<double>(t1 - t0).count(),
                  std::chrono::duration<double>(t2 - t1).count());
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"delight: recover lighting-free albedo textures from HDR images of diffuse scenes"};
    app.set_version_flag("--version", std::string("delight ") + DELIGHT_VERSION);
    app.require_subcommand(1);
    app.footer("Examples:\n  delight info examples/cornell-box/scene.xml\n"
               "  delight render examples/cornell-box/scene.xml --spp 64 -o out/views\n"
               "Exit codes: 0 ok, 1 usage, 2 bad input, 3 I/O, 4 solver.");

    Common common;
    std::string info_scene;
    auto* info = app.add_subcommand("info", "Print what delight understood of a Mitsuba 3 scene");
    info->add_option("scene", info_scene, "Mitsuba 3 scene file")->required();
    add_common(info, common);
    info->footer("Example:\n  delight info scene.xml -D res=128");

    RenderArgs ra;
    auto* rend = app.add_subcommand("render", "Render views of a diffuse scene (Mitsuba 3's path integrator)");
    rend->add_option("scene", ra.scene, "Mitsuba 3 scene file")->required();
    rend->add_option("-o,--output", ra.out, "OUT.exr (one sensor) or a folder (one EXR per sensor)")->required();
    rend->add_option("--sensor", ra.sensor, "Sensor id or 0-based index (default: all, or 0 for a .exr output)");
    rend->add_option("--spp", ra.spp, "Samples per pixel (default: the scene's sampler)");
    rend->add_option("--max-depth", ra.max_depth, "Longest path, Mitsuba's meaning (default: the scene's integrator)");
    rend->add_option("--seed", ra.seed, "Random seed (same seed, same bytes)");
    rend->add_flag("--variance", ra.variance, "Also write <name>_variance.exr (variance of each pixel's mean)");
    add_common(rend, common);
    rend->footer("Examples:\n  delight render scene.xml -o view.exr --sensor 0 --spp 256\n"
                 "  delight render scene.xml -o views/ --spp 64 -D res=128");

    BakeArgs ba;
    auto* bk = app.add_subcommand("bake", "Bake the observed radiance of every shape into texture maps (METHOD steps 1-4)");
    bk->add_option("scene", ba.scene, "Mitsuba 3 scene file")->required();
    bk->add_option("--images", ba.images, "Folder with DIR/<sensor id>.<exr|hdr|pfm|png|jpg> (or <index>.<ext>)");
    bk->add_option("--image", ba.image_overrides, "Add or override one image: ID=FILE")->type_name("ID=FILE");
    bk->add_option("-o,--output", ba.out, "Output folder: maps/<shape>_{radiance,variance,count,coverage}.exr, meshes/<shape>.obj")->required();
    bk->add_option("--texture-size", ba.atlas.texture_size, "Fix every texture's side length (default: adaptive)");
    bk->add_option("--texture-range", ba.texture_range, "Clamp of the adaptive size, MIN:MAX (default 256:4096)");
    bk->add_option("--padding", ba.atlas.padding, "Texels between charts (default 4)");
    bk->add_flag("--keep-uvs", ba.atlas.keep_uvs, "Keep the shapes' own uvs when they do not overlap");
    bk->add_option("--max-chart-area", ba.atlas.max_chart_area, "xatlas: largest chart area, world units (0: no limit)");
    bk->add_option("--chart-max-cost", ba.atlas.max_cost, "xatlas: lower gives more, flatter charts (default 2)");
    bk->add_option("--chart-iterations", ba.atlas.max_iterations, "xatlas: chart growing iterations (default 1)");
    bk->add_flag("--pack-brute-force", ba.atlas.brute_force, "xatlas: slower, tighter packing");
    bk->add_option("--fusion", ba.fusion, "Combine cameras: mean (weighted), median, trimmed (default mean)");
    bk->add_flag("--no-mixed-rejection", ba.no_mixed_rejection, "Keep pixels that straddle an object edge");
    bk->add_option("--median-filter", ba.bake.median_radius, "The paper's median filter radius on shapes next to emitters (0: off)");
    bk->add_option("--hole-fill", ba.hole_fill, "Texels no camera saw: inpaint or none (default inpaint)");
    bk->add_flag("--force", ba.force, "Write into an existing output folder");
    add_common(bk, common);
    bk->footer("Example:\n  delight bake examples/cornell-box/scene.xml --images examples/cornell-box/views -o out/bake");

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 1;
    }
    log::set_level(common.quiet ? log::Level::Quiet : (common.verbose ? log::Level::Verbose : log::Level::Normal));
    try {
        ThreadLimit limit(common.threads);
        if (*info) return cmd_info(info_scene, common);
        if (*rend) return cmd_render(ra, common);
        if (*bk) return cmd_bake(ba, common);
    } catch (const Error& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return e.exit_code();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "delight: internal error: %s\n", e.what());
        return 4;
    }
    return 0;
}
