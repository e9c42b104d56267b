// delight: the command line. Parses arguments with CLI11, calls the library, maps errors to exit
// codes (usage 1, input 2, I/O 3, solver 4).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <charconv>
#include <filesystem>
#include <new>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "delight/core/file_name.h"
#include "delight/core/error.h"
#include "delight/core/log.h"
#include "delight/core/parallel.h"
#include "delight/core/progress.h"
#include "delight/eval/evaluate.h"
#include "delight/image/image.h"
#include "delight/pipeline/recover.h"
#include "delight/render/render.h"
#include "delight/report/report.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"

namespace fs = std::filesystem;

/// --seed: a whole number from 0 to 2^64 − 1 (CLI11 alone read −1 as 2^64 − 1 and an overlong
/// number as something else, silently).
const CLI::Validator kSeed(
    [](std::string& v) -> std::string {
        uint64_t x = 0;
        const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
        if (v.empty() || v[0] == '-' || v[0] == '+' || r.ec != std::errc() || r.ptr != v.data() + v.size())
            return "a whole number from 0 to 18446744073709551615, got '" + v + "'";
        return {};
    },
    "UINT64");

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
        case scene::Emitter::Type::Directional: return "directional";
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
            case scene::Emitter::Type::Directional:
                what = fmt::format("irradiance {} along ({:.6g}, {:.6g}, {:.6g})", color_str(e.irradiance), e.direction.x, e.direction.y,
                                   e.direction.z);
                break;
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
    CLI::Option* spp_option = nullptr;  // to tell --spp given from the scene's default
};

bool has_exr_ext(const std::string& p) {
    std::string e = fs::path(p).extension().string();
    for (auto& ch : e) ch = char(std::tolower(ch));
    return e == ".exr";
}

/// A run's outputs: when the run fails, what it created is removed again (output::
/// remove_created: the files it wrote under new names, then the folders it made if left empty);
/// when it is interrupted the files already complete are kept, as the message says, and only
/// the folders it made that are empty go.
class RunOutput {
public:
    RunOutput() = default;
    ~RunOutput() {
        if (m_kept) return;
        if (interrupted()) output::remove_created_empty_folders();
        else output::remove_created();
    }
    void keep() const { m_kept = true; }
    RunOutput(const RunOutput&) = delete;
    RunOutput& operator=(const RunOutput&) = delete;

private:
    mutable bool m_kept = false;
};

/// CLI11 check: a path given must not be the empty string.
const CLI::Validator kNonEmptyPath(
    [](std::string& v) { return v.empty() ? std::string("an empty path") : std::string(); }, "PATH", "non-empty path");

int cmd_render(const RenderArgs& a, const Common& c) {
    if (a.spp_option && a.spp_option->count() > 0 && a.spp < 1)
        throw Error(ErrorKind::Usage, fmt::format("--spp must be at least 1, got {}", a.spp));
    scene::Scene s = scene::load_scene(a.scene, load_options(c));
    if (s.sensors.empty()) throw Error(ErrorKind::Input, Location{s.path}, "the scene has no sensor to render");
    s.require_diffuse();
    std::vector<std::size_t> which;
    bool single_file = has_exr_ext(a.out);
    if (!a.sensor.empty()) which.push_back(s.find_sensor(a.sensor));
    else if (single_file) which.push_back(0);
    else for (std::size_t i = 0; i < s.sensors.size(); ++i) which.push_back(i);
    for (std::size_t idx : which) {  // before any output
        render::check_film_size(s.sensors[idx]);
        const int spp = a.spp > 0 ? a.spp : s.sensors[idx].sample_count;
        if (a.variance && spp < 2)
            throw Error(ErrorKind::Usage, fmt::format("--variance: sensor {} renders {} sample a pixel, and the variance of a one-sample "
                                                      "mean is unknown; give --spp 2 or more",
                                                      s.sensors[idx].id.empty() ? "#" + std::to_string(idx) : "'" + s.sensors[idx].id + "'", spp));
    }
    // Every file this run writes, before any is: none may be a file the scene was read from, and
    // no two sensors may write the same file (a sensor without an id is named by its index).
    auto out_of = [&](std::size_t idx) {
        const auto& se = s.sensors[idx];
        std::string name = se.id.empty() ? std::to_string(idx) : se.id;
        return single_file ? a.out : (fs::path(a.out) / (file_stem(name) + ".exr")).string();
    };
    auto variance_of = [](const std::string& out) {
        fs::path p(out);
        return (p.parent_path() / (p.stem().string() + "_variance.exr")).string();
    };
    {
        auto canon = [](const std::string& f) { return resolved_path(f); };
        std::vector<fs::path> inputs;
        for (const std::string& f : s.files) inputs.push_back(canon(f));
        std::map<fs::path, std::string> writers;  // output file → the sensor that writes it
        for (std::size_t idx : which) {
            const std::string who = s.sensors[idx].id.empty() ? "#" + std::to_string(idx) : "'" + s.sensors[idx].id + "'";
            std::vector<std::string> outs{out_of(idx)};
            if (a.variance) outs.push_back(variance_of(outs[0]));
            for (const std::string& f : outs) {
                const fs::path c = canon(f);
                for (std::size_t k = 0; k < inputs.size(); ++k)
                    if (c == inputs[k])
                        throw Error(ErrorKind::Usage, fmt::format("render would write {} over {}, which the scene reads; choose another -o",
                                                                  f, s.files[k]));
                auto [it, fresh] = writers.emplace(c, who);
                if (!fresh)
                    throw Error(ErrorKind::Usage, fmt::format("sensors {} and {} would both be written to {}; give them distinct ids",
                                                              it->second, who, f));
            }
        }
    }
    const RunOutput fresh;  // what this run creates is removed again if it fails
    if (!single_file) {
        output::make_folders(a.out);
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
        const std::string out = out_of(idx);
        ProgressScope scope("render " + s.sensors[idx].id, "rows");
        render::RenderResult r = render::render_view(s, tracer, idx, ro);
        image::write(r.mean, out);
        if (a.variance) image::write(r.variance, variance_of(out));
        log::info("sensor {}: {}x{} in {:.2f} s, {:.1f} Mrays/s -> {}", name, se.width(), se.height(), r.seconds,
                  r.seconds > 0 ? double(r.rays) / r.seconds * 1e-6 : 0.0, out);
    }
    fresh.keep();
    return 0;
}

/// Options shared by `bake` and `recover`.
struct JobArgs {
    pipeline::RecoverOptions o;
    std::vector<std::string> image_overrides;  // ID=FILE
    std::string texture_range, fusion = "mean", hole_fill = "inpaint", solver = "gather", fixed_point_source = "gather";
    bool no_mixed_rejection = false;
    double photons = 0.0;                   // --photons as given
    CLI::Option* photons_option = nullptr;  // set where the command has --photons
};


void add_job_options(CLI::App* cmd, JobArgs& a, bool solving) {
    auto& o = a.o;
    cmd->add_option("scene", o.scene, "Mitsuba 3 scene file")->required()->check(kNonEmptyPath);
    cmd->add_option("--images", o.images, "Folder with <sensor id>.<exr|hdr|pfm|png|jpg> (or <index>.<ext>)");
    cmd->add_option("--image", a.image_overrides, "Add or override one image: ID=FILE")->type_name("ID=FILE");
    cmd->add_option("-o,--output", o.out, "Output folder")->required()->check(kNonEmptyPath);
    cmd->add_option("--max-memory", o.max_memory_gb, "Refuse to start when the images need more than this many GB (default: what is available)")
        ->check(CLI::Validator(
            [](std::string& v) {
                double x = 0.0;
                try { x = std::stod(v); } catch (const std::exception&) { return std::string("not a number: ") + v; }
                return x > 0.0 && std::isfinite(x) ? std::string() : "must be a positive number of GB, got " + v;
            },
            "GB"));
    cmd->add_flag("--force", o.force, "Write into an existing, non-empty output folder");
    cmd->add_option("--texture-size", o.atlas.texture_size, "Fix every texture's side length (default: adaptive, METHOD step 2)");
    cmd->add_option("--texture-range", a.texture_range, "Clamp of the adaptive size, MIN:MAX (default 256:4096)");
    cmd->add_option("--padding", o.atlas.padding, "Texels between charts (default 4)");
    cmd->add_flag("--keep-uvs", o.atlas.keep_uvs, "Keep the shapes' own uvs when they do not overlap");
    cmd->add_option("--max-chart-area", o.atlas.max_chart_area, "xatlas: largest chart area, world units (0: automatic)");
    cmd->add_option("--chart-max-cost", o.atlas.max_cost, "xatlas: lower gives more, flatter charts (default 2)");
    cmd->add_option("--chart-iterations", o.atlas.max_iterations, "xatlas: chart growing iterations (default 1)");
    cmd->add_flag("--pack-brute-force", o.atlas.brute_force, "xatlas: slower, tighter packing");
    cmd->add_option("--fusion", a.fusion, "Combine cameras: mean (weighted), median, trimmed (default mean)");
    cmd->add_flag("--no-mixed-rejection", a.no_mixed_rejection, "Keep pixels that straddle an object edge");
    cmd->add_option("--median-filter", o.bake.median_radius, "The paper's median filter radius on shapes next to emitters (0: off)");
    cmd->add_option("--hole-fill", a.hole_fill, "Texels no camera saw: inpaint or none (default inpaint)");
    if (!solving) return;
    cmd->add_option("--solver", a.solver, "gather (default), fixed-point or paper");
    cmd->add_flag("!--one-pass", o.solve.model_unseen,
                  "gather: one pass, the radiance of surfaces no camera saw inpainted (default: modelled, in a second pass)");
    cmd->add_option("--max-depth", o.max_depth,
                    "Longest light path in the images, in segments as Mitsuba's max_depth (-1: unlimited, as a photograph; "
                    "default: the scene integrator's)")
        ->check(CLI::Range(-1, 1 << 30));
    cmd->add_option("--iterations", o.solve.iterations, "paper / fixed-point: most iterations (default 5)");
    cmd->add_option("--tolerance", o.solve.tolerance, "Stop below this (paper: max relative L error; fixed-point: albedo change)");
    a.photons_option = cmd->add_option("--photons", a.photons, "Light paths per light-tracing pass (default 1e8)");
    cmd->add_option("--seed", o.solve.seed, "Random seed (same seed, same result at any thread count)")->check(kSeed);
    cmd->add_option("--alpha", o.solve.alpha0, "paper: first correction step alpha_0 (default 2)");
    cmd->add_flag("!--no-outlier-fences", o.solve.outlier_fences, "paper: do not exclude quartile outliers from the correction");
    cmd->add_option("--fixed-point-source", a.fixed_point_source, "fixed-point: E_i by gather (default) or trace");
    cmd->add_option("--gather-samples", o.solve.gather_sampling.max_samples, "Most gather rays per texel (default 1024)");
    cmd->add_option("--direct-samples", o.solve.direct_sampling.max_samples, "Most light samples per texel for E_d (default 1024)");
    cmd->add_option("--irradiance-noise", o.solve.direct_sampling.target_noise,
                    "Relative noise E_d and E_i are sampled to at least (default 0.003); see --noise-budget");
    cmd->add_option("--noise-budget", o.solve.noise_budget,
                    "Irradiance noise as a share of the observed radiance's own noise (default 0.25; 0: fixed --irradiance-noise)");
    cmd->add_option("--indirect-smoothing", o.solve.indirect_smoothing,
                    "Smooth gathered E_i over the surface, Gaussian sigma in texels (default 3; 0: off)");
    cmd->add_flag("--as-diffuse", o.as_diffuse,
                  "Recover shapes with opaque non-diffuse BSDFs (conductor, plastic, principled, …) as diffuse");
    cmd->add_option("--albedo-max", o.solve.albedo_max,
                    "Largest albedo written (default 1; larger keeps bright surfaces unbiased, e.g. 2)");
}

void finish_job_options(JobArgs& a, const Common& c) {
    auto& o = a.o;
    o.defines = load_options(c).defines;
    for (const std::string& kv : a.image_overrides) {
        auto eq = kv.find('=');
        if (eq == std::string::npos || eq == 0) throw Error(ErrorKind::Usage, fmt::format("--image expects ID=FILE, got '{}'", kv));
        if (eq + 1 == kv.size()) throw Error(ErrorKind::Usage, fmt::format("--image {}: no file after '='", kv));
        o.image_overrides.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
    }
    if (!a.texture_range.empty()) {
        auto colon = a.texture_range.find(':');
        try {
            if (colon == std::string::npos) throw std::invalid_argument("no colon");
            // Whole decimal integers: "32abc", "+16" or "1e3" are not sizes (std::stoi read "1e3" as 1).
            auto side = [](const std::string& t) {
                int v = 0;
                const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
                if (r.ec == std::errc::result_out_of_range) throw std::out_of_range(t);
                if (t.empty() || r.ec != std::errc() || r.ptr != t.data() + t.size()) throw std::invalid_argument(t);
                return v;
            };
            o.atlas.min_size = side(a.texture_range.substr(0, colon));
            o.atlas.max_size = side(a.texture_range.substr(colon + 1));
        } catch (const std::out_of_range&) {
            throw Error(ErrorKind::Usage, fmt::format("--texture-range {}: need 8 <= MIN <= MAX <= 32768", a.texture_range));
        } catch (const std::exception&) {
            throw Error(ErrorKind::Usage, fmt::format("--texture-range expects MIN:MAX, got '{}'", a.texture_range));
        }
        if (o.atlas.min_size < 8 || o.atlas.max_size < o.atlas.min_size || o.atlas.max_size > 32768)
            throw Error(ErrorKind::Usage, fmt::format("--texture-range {}: need 8 <= MIN <= MAX <= 32768", a.texture_range));
    }
    if (a.fusion == "mean") o.bake.fusion = bake::Fusion::WeightedMean;
    else if (a.fusion == "median") o.bake.fusion = bake::Fusion::Median;
    else if (a.fusion == "trimmed") o.bake.fusion = bake::Fusion::TrimmedMean;
    else throw Error(ErrorKind::Usage, fmt::format("--fusion must be mean, median or trimmed, got '{}'", a.fusion));
    if (a.hole_fill == "inpaint") o.bake.hole_fill = bake::HoleFill::Inpaint;
    else if (a.hole_fill == "none") o.bake.hole_fill = bake::HoleFill::None;
    else throw Error(ErrorKind::Usage, fmt::format("--hole-fill must be inpaint or none, got '{}'", a.hole_fill));
    o.bake.reject_mixed = !a.no_mixed_rejection;
    // Numbers out of range: one line naming the option, before anything is read or written.
    auto need = [](bool ok, const char* option, const char* what, auto value) {
        if (!ok) throw Error(ErrorKind::Usage, fmt::format("{} must be {}, got {}", option, what, value));
    };
    const int ts = o.atlas.texture_size;
    need(ts == 0 || (ts >= 8 && ts <= 32768), "--texture-size", "0 (adaptive) or from 8 to 32768", ts);
    need(o.atlas.padding >= 0 && o.atlas.padding <= 64, "--padding", "from 0 to 64 texels", o.atlas.padding);
    need(o.atlas.max_chart_area >= 0.0f && std::isfinite(o.atlas.max_chart_area), "--max-chart-area", "0 (automatic) or a positive finite area", o.atlas.max_chart_area);
    need(o.atlas.max_cost > 0.0f && std::isfinite(o.atlas.max_cost), "--chart-max-cost", "positive and finite", o.atlas.max_cost);
    need(o.atlas.max_iterations >= 1, "--chart-iterations", "at least 1", o.atlas.max_iterations);
    need(o.bake.median_radius >= 0 && o.bake.median_radius <= 64, "--median-filter", "0 (off) or a radius from 1 to 64 texels",
         o.bake.median_radius);
    need(o.solve.iterations >= 1, "--iterations", "at least 1", o.solve.iterations);
    need(o.solve.tolerance >= 0.0 && std::isfinite(o.solve.tolerance), "--tolerance", "0 or a positive finite number", o.solve.tolerance);
    need(o.solve.alpha0 > 0.0 && std::isfinite(o.solve.alpha0), "--alpha", "positive and finite", o.solve.alpha0);
    need(o.solve.gather_sampling.max_samples >= 1, "--gather-samples", "at least 1", o.solve.gather_sampling.max_samples);
    need(o.solve.direct_sampling.max_samples >= 1, "--direct-samples", "at least 1", o.solve.direct_sampling.max_samples);
    need(o.solve.noise_budget >= 0.0 && std::isfinite(o.solve.noise_budget), "--noise-budget", "0 (off) or a positive finite number", o.solve.noise_budget);
    if (a.photons_option && a.photons_option->count() > 0) {
        need(a.photons >= 1.0 && a.photons <= 1e15, "--photons", "a number of light paths from 1 to 1e15", a.photons);
        o.solve.photons = uint64_t(a.photons);
    }
    o.solve.solver = solve::parse_solver(a.solver);
    if (!(o.solve.direct_sampling.target_noise > 0.0f && o.solve.direct_sampling.target_noise < 1.0f))
        throw Error(ErrorKind::Usage, fmt::format("--irradiance-noise must lie in (0, 1), got {}", o.solve.direct_sampling.target_noise));
    o.solve.gather_sampling.target_noise = o.solve.direct_sampling.target_noise;
    if (a.fixed_point_source == "gather") o.solve.fixed_point_source = solve::IndirectSource::Gather;
    else if (a.fixed_point_source == "trace") o.solve.fixed_point_source = solve::IndirectSource::LightTrace;
    else throw Error(ErrorKind::Usage, fmt::format("--fixed-point-source must be gather or trace, got '{}'", a.fixed_point_source));
    if (o.images.empty() && o.image_overrides.empty()) throw Error(ErrorKind::Usage, "give the images with --images DIR or --image ID=FILE");
}

/// `evaluate`: options as given on the command line.
struct EvaluateArgs {
    eval::EvaluateOptions o;
    std::vector<std::string> regions;  // VIEW:x,y,w,h or VIEW:shape=ID
    bool no_render = false;
};

int cmd_evaluate(EvaluateArgs& a, const Common& c) {
    // The recovered scene.xml has its values written out: -D can only reach the truth scene.
    if (!c.defines.empty() && a.o.truth.empty())
        throw Error(ErrorKind::Usage, fmt::format("-D {} applies to the --truth scene, and none is given", c.defines[0]));
    a.o.defines = load_options(c).defines;
    a.o.render = !a.no_render;
    for (const std::string& r : a.regions) a.o.regions.push_back(eval::parse_region(r));
    eval::EvaluationResult r = eval::evaluate(a.o);
    std::fputs(eval::format_table(r).c_str(), stdout);
    // The report shows the evaluation too: write it again (evaluation.json is already complete).
    try {
        report::write_report_html(a.o.out);
    } catch (const std::exception& e) {
        log::warn("report.html not updated: {} (evaluation.json is complete)", e.what());
        return 3;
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
    rend->add_option("-o,--output", ra.out, "OUT.exr (one sensor) or a folder (one EXR per sensor)")->required()->check(kNonEmptyPath);
    rend->add_option("--sensor", ra.sensor, "Sensor id or 0-based index (default: all, or 0 for a .exr output)");
    ra.spp_option = rend->add_option("--spp", ra.spp, "Samples per pixel (default: the scene's sampler)");
    rend->add_option("--max-depth", ra.max_depth, "Longest path, Mitsuba's meaning (default: the scene's integrator)")
        ->check(CLI::Range(-1, 1 << 30));
    rend->add_option("--seed", ra.seed, "Random seed (same seed, same bytes)")->check(kSeed);
    rend->add_flag("--variance", ra.variance, "Also write <name>_variance.exr (variance of each pixel's mean)");
    add_common(rend, common);
    rend->footer("Examples:\n  delight render scene.xml -o view.exr --sensor 0 --spp 256\n"
                 "  delight render scene.xml -o views/ --spp 64 -D res=128");

    JobArgs ba;
    auto* bk = app.add_subcommand("bake", "Bake the observed radiance of every shape into texture maps (METHOD steps 1-4)");
    add_job_options(bk, ba, false);
    add_common(bk, common);
    bk->footer("Writes OUT/maps/<shape>_{radiance,variance,count,coverage}.exr and OUT/meshes/<shape>.obj.\n"
               "coverage: 1 observed, 2 hole filled, 3 gutter, 0 empty.\n"
               "Example:\n  delight bake examples/cornell-box/scene.xml --images examples/cornell-box/views -o out/bake");

    JobArgs rc;
    auto* rec = app.add_subcommand("recover", "Recover the albedo texture of every diffuse shape (the whole method)");
    add_job_options(rec, rc, true);
    add_common(rec, common);
    rec->footer("Writes OUT/textures/<shape>.{exr,png}, OUT/maps/<shape>_{radiance,direct,indirect,error,coverage}.exr,\n"
                "OUT/meshes/<shape>.obj, OUT/scene.xml (Mitsuba 3, textured), OUT/report.json and OUT/report.html.\n"
                "If only report.html fails, the rest is kept and the exit code is 3.\n"
                "Examples:\n  delight recover examples/cornell-box/scene.xml --images examples/cornell-box/views -o out/recovered\n"
                "  delight recover scene.xml --images views -o out --solver paper --photons 1e7 --iterations 5");
    EvaluateArgs ea;
    auto* ev = app.add_subcommand("evaluate", "Measure a recovered scene: albedo against the truth, re-renders against the inputs");
    ev->add_option("out", ea.o.out, "Output folder of `delight recover`")->required()->check(kNonEmptyPath);
    ev->add_option("--truth", ea.o.truth, "The scene with the true reflectances (same shape ids); without it no albedo part");
    ev->add_option("--images", ea.o.images, "Input image folder (default: the images OUT/report.json records)");
    ev->add_option("--spp", ea.o.spp, "Re-render samples per pixel (default 32)");
    ev->add_option("--seed", ea.o.seed, "Re-render random seed")->check(kSeed);
    ev->add_option("--region", ea.regions, "Region statistics: VIEW:x,y,w,h or VIEW:shape=ID (repeatable; default: per shape, "
                                           "its pixels in the view where it covers most)")->type_name("REGION");
    ev->add_flag("--views", ea.o.views, "Also write OUT/views/<view>_{albedo,shading}.exr and <view>_error.png");
    ev->add_flag("--no-render", ea.no_render, "Albedo part only (no re-render, no regions)");
    add_common(ev, common);
    ev->footer("Writes OUT/evaluation.json, OUT/eval/<view>_render.exr (and with --views OUT/views/...); prints a table.\n"
               "Error image scale: relative luminance error (render - input) / (input + eps), blue -10 % .. red +10 %.\n"
               "Example:\n  delight evaluate out/cbox --truth datasets/cbox/truth.xml --views");
    std::string report_out;
    auto* rpt = app.add_subcommand("report", "Write OUT/report.html again from what OUT holds (recover writes it too)");
    rpt->add_option("out", report_out, "Output folder of delight recover")->required()->check(kNonEmptyPath);
    add_common(rpt, common);
    rpt->footer("Reads OUT/report.json (required), OUT/evaluation.json, the maps, meshes and images; writes one self-contained\n"
                "HTML file (images embedded, no scripts, no network).\nExample:\n  delight report out/recovered");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
        std::fprintf(stderr, "%s (see --help)\n", e.what());  // one line, as every error
        return 1;
    }
    log::set_level(common.quiet ? log::Level::Quiet : (common.verbose ? log::Level::Verbose : log::Level::Normal));
    install_interrupt_handler();
    // Bars only on a terminal (DELIGHT_PROGRESS=1 forces them, =0 turns them off).
    const char* force = std::getenv("DELIGHT_PROGRESS");
    progress::enable(!common.quiet && (force ? std::string(force) == "1" : isatty(STDERR_FILENO) != 0));
    try {
        // Each worker holds its own buffers: a million of them exhausted memory and aborted.
        constexpr int kMaxThreads = 1024;
        if (common.threads < 0 || common.threads > kMaxThreads)
            throw Error(ErrorKind::Usage, fmt::format("--threads must be 0 (all cores) or from 1 to {}, got {}", kMaxThreads, common.threads));
        ThreadLimit limit(common.threads);
        if (*info) return cmd_info(info_scene, common);
        if (*rend) return cmd_render(ra, common);
        if (*bk) {
            finish_job_options(ba, common);
            const RunOutput fresh;
            pipeline::bake(ba.o);
            fresh.keep();
            return 0;
        }
        if (*rec) {
            finish_job_options(rc, common);
            const RunOutput fresh;
            pipeline::RecoverResult r = pipeline::recover(rc.o);
            fresh.keep();
            if (!r.report_error.empty()) {
                if (interrupted()) {  // Ctrl-C while the report was written: an interruption, not an I/O failure
                    std::fprintf(stderr, "delight: interrupted while writing %s/report.html (all other outputs are complete; "
                                         "`delight report %s` writes it)\n",
                                 rc.o.out.c_str(), rc.o.out.c_str());
                    return static_cast<int>(ErrorKind::Interrupted);
                }
                // Everything else was written; say so, and fail, since a promised output is missing.
                std::fprintf(stderr, "delight: %s/report.html not written: %s (all other outputs are complete; "
                                     "`delight report %s` retries)\n",
                             rc.o.out.c_str(), r.report_error.c_str(), rc.o.out.c_str());
                return static_cast<int>(ErrorKind::IO);
            }
            return 0;
        }
        if (*rpt) {
            if (!common.defines.empty())
                throw Error(ErrorKind::Usage, fmt::format("report reads no scene, so -D {} would change nothing", common.defines[0]));
            report::write_report_html(report_out);
            return 0;
        }
        if (*ev) return cmd_evaluate(ea, common);
    } catch (const Error& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return e.exit_code();
    } catch (const fs::filesystem_error& e) {
        // A folder or file the run could not look at (a symbolic link loop, a folder nobody may
        // search): an I/O failure, said in one line with the path.
        const std::string path = !e.path1().empty() ? e.path1().string() : e.path2().string();
        std::fprintf(stderr, "%s: %s\n", path.empty() ? "delight" : path.c_str(), e.code().message().c_str());
        return static_cast<int>(ErrorKind::IO);
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "delight: out of memory (try a smaller --texture-size or --texture-range, or fewer --threads)\n");
        return 4;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "delight: internal error: %s\n", e.what());
        return 4;
    }
    return 0;
}
