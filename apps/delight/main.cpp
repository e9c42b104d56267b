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

#include "delight/core/error.h"
#include "delight/core/log.h"
#include "delight/core/parallel.h"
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
    } catch (const Error& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return e.exit_code();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "delight: internal error: %s\n", e.what());
        return 4;
    }
    return 0;
}
