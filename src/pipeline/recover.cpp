#include "delight/pipeline/recover.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "delight/bake/captures.h"
#include "delight/core/error.h"
#include "delight/core/file_name.h"
#include "delight/core/parallel.h"
#include "delight/core/log.h"
#include "delight/core/progress.h"
#include "delight/export/mitsuba_xml.h"
#include "delight/export/obj.h"
#include "delight/image/image.h"
#include "delight/report/report.h"
#include "delight/trace/tracer.h"

namespace delight::pipeline {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

image::Image coverage_image(const bake::RadianceMap& m) {
    image::Image img(m.size, m.size, 1);
    for (std::size_t i = 0; i < m.state.size(); ++i) img.data()[i] = float(static_cast<uint8_t>(m.state[i]));
    return img;
}

nlohmann::json iteration_json(const solve::IterationStats& it) {
    return {{"iteration", it.iteration},       {"mean_rel_L_error", it.mean_rel_error}, {"max_rel_L_error", it.max_rel_error},
            {"rho_change", it.rho_change},      {"seconds", it.seconds},                 {"rays", it.rays}};
}

/// The scene, its images and the tracer: what every job starts from.
struct Inputs {
    scene::Scene scene;
    std::vector<bake::Capture> captures;
};

Inputs load_inputs(const RecoverOptions& o) {
    Inputs in;
    scene::LoadOptions lo;
    lo.defines = o.defines;
    in.scene = scene::load_scene(o.scene, lo);
    if (o.as_diffuse) {
        const std::vector<std::string> changed = in.scene.make_opaque_diffuse();
        if (!changed.empty())
            log::warn("--as-diffuse: {} shape(s) with a non-diffuse BSDF recovered as diffuse: {}{}", changed.size(),
                      fmt::join(changed.begin(), changed.begin() + std::ptrdiff_t(std::min<std::size_t>(changed.size(), 8)), ", "),
                      changed.size() > 8 ? ", …" : "");
    }
    in.scene.require_diffuse(o.as_diffuse ? " (transmitting BSDFs cannot be read as diffuse)"
                                          : " (--as-diffuse reads opaque ones as diffuse: conductors, plastics, principled…)");
    in.captures = bake::load_captures(in.scene, bake::CaptureOptions{o.images, o.image_overrides, o.max_memory_gb});
    for (const auto& m : in.scene.meshes)
        if (!m.has_id && m.emitter < 0) log::info("shape without id ({} from {}) is named '{}'", m.type, m.loc.str(), m.id);
    return in;
}

/// What the texture-space data of a shape holds per texel of its atlas, at most, in recover (its
/// atlas and texel map, the observed radiance, variance and counts, E_d, E_i, ρ, error and the
/// solver's buffers): measured as peak RSS against texture size on a two-shape scene (2 × 1024²:
/// 650 MB, 2 × 2048²: 1955 MB), ~207 bytes a texel; in bake (no solve) 395 and 846 MB, ~72.
constexpr double kRecoverBytesPerTexel = 200.0, kBakeBytesPerTexel = 75.0;

/// Refuses up front (exit 3) textures whose data cannot fit in the memory available (or allowed
/// by --max-memory, less the images'), rather than be killed halfway: `--texture-size 32768` on
/// two shapes would need ~430 GB and ran for minutes before that.
void check_texture_memory(const Inputs& in, const RecoverOptions& o, const std::vector<ShapeSummary>& sums, double texels,
                          double bytes_per_texel) {
    const double need = bytes_per_texel * texels;
    double have = bake::available_memory_bytes();  // now: the images are already held
    const bool budget = o.max_memory_gb > 0.0;
    if (budget) {
        double images = 0.0;
        for (const auto& c : in.captures) images += 17.0 * double(c.image.width()) * double(c.image.height());
        const double left = o.max_memory_gb * 1e9 - images;
        if (have <= 0.0 || left < have) have = std::max(left, 0.0);
    }
    if (!(have > 0.0) || need <= have) return;
    std::size_t largest = 0;
    for (std::size_t k = 1; k < sums.size(); ++k)
        if (sums[k].texture_size > sums[largest].texture_size) largest = k;
    auto gb = [](double bytes) { return bytes >= 1e8 ? fmt::format("{:.1f} GB", bytes * 1e-9) : fmt::format("{:.3g} MB", bytes * 1e-6); };
    throw Error(ErrorKind::IO, Location{in.scene.path},
                fmt::format("the textures of {} shape(s) ({:.3g} texels; the largest, '{}', {}²: {}) need about {} (~{:.0f} bytes a "
                            "texel) but {} {}: give a smaller --texture-size or --texture-range",
                            sums.size(), texels, sums[largest].id, sums[largest].texture_size, sums[largest].size_reason, gb(need),
                            bytes_per_texel, gb(have), budget ? "are allowed (--max-memory, less the images)" : "are available"));
}

/// Atlas, texel map and filled observed radiance of every shape (emitters too: the gather reads
/// their observed radiance, but they are not solved). `bytes_per_texel`: for the memory check.
std::vector<solve::ShapeData> bake_shapes(const Inputs& in, const trace::Tracer& tracer, const RecoverOptions& o,
                                          std::vector<ShapeSummary>* summaries, double* atlas_seconds, double bytes_per_texel) {
    const scene::Scene& sc = in.scene;
    std::vector<bake::PixelOwners> owners;
    if (o.bake.reject_mixed)
        for (const auto& cap : in.captures)
            owners.push_back(bake::pixel_owners(sc, tracer, cap.sensor, o.bake.crease_cos, o.bake.mixed_dilation));
    // Atlases and texel maps of all shapes at once (one shape per task: small meshes spend their
    // time in xatlas's packing tries), then the bakes one shape after the other (each parallel).
    std::vector<std::size_t> meshes;
    for (std::size_t i = 0; i < sc.meshes.size(); ++i)
        if (!sc.meshes[i].triangles.empty()) meshes.push_back(i);
    std::vector<solve::ShapeData> made(meshes.size());
    std::vector<ShapeSummary> sums(meshes.size());
    std::vector<atlas::AtlasOptions> aos(meshes.size(), o.atlas);
    auto ta = Clock::now();
    double texels = 0.0;
    for (std::size_t k = 0; k < meshes.size(); ++k) {
        const scene::Mesh& m = sc.meshes[meshes[k]];
        atlas::AtlasOptions& ao = aos[k];
        made[k].shape = meshes[k];
        made[k].solved = m.emitter < 0;
        sums[k].id = m.id;
        if (!made[k].solved) ao.texture_size = std::min(o.atlas.texture_size > 0 ? o.atlas.texture_size : 256, 256);
        ao.grow_when_crowded = true;  // adaptive sizes reach the views' texel density (atlas.h)
        sums[k].texture_size = atlas::choose_texture_size(m, sc.sensors, ao, &sums[k].size_reason);
        texels += double(sums[k].texture_size) * double(sums[k].texture_size);
    }
    check_texture_memory(in, o, sums, texels, bytes_per_texel);
    parallel_for(meshes.size(), 1, [&](std::size_t k0, std::size_t k1) {
        for (std::size_t k = k0; k < k1; ++k) {
            const scene::Mesh& m = sc.meshes[meshes[k]];
            solve::ShapeData& sd = made[k];
            ShapeSummary& sum = sums[k];
            const atlas::AtlasOptions& ao = aos[k];
            sd.atlas = atlas::build_atlas(m, sum.texture_size, ao);
            if (sd.atlas.size != sum.texture_size) {  // grown to fit the charts
                sum.texture_size = sd.atlas.size;
                sum.size_reason += "; " + sd.atlas.size_reason;
            }
            sd.texels = atlas::build_texel_map(m, sd.atlas, ao.padding);
        }
    });
    *atlas_seconds += since(ta);
    std::vector<solve::ShapeData> shapes;
    for (std::size_t k = 0; k < meshes.size(); ++k) {
        const std::size_t i = meshes[k];
        const scene::Mesh& m = sc.meshes[i];
        solve::ShapeData& sd = made[k];
        ShapeSummary& sum = sums[k];
        const atlas::AtlasOptions& ao = aos[k];
        bake::BakeStats st;
        if (const std::size_t turned = bake::choose_sides(sc, i, sd.texels, in.captures, owners))
            log::info("{}: two-sided; {} of its texels recovered on their back, which the cameras see more of", m.id, turned);
        ProgressScope scope("bake " + m.id, "rows");
        sd.observed = bake::bake_radiance(sc, tracer, i, sd.atlas, sd.texels, in.captures, owners, o.bake, &st);
        bake::fill_holes(sd.observed, sd.texels, o.bake, bake::next_to_emitter(sc, i), ao.padding);
        sum.texels = st.texels;
        sum.observed = st.observed;
        sum.holes = st.holes;
        if (sd.solved) {
            log::info("{}: texture {}² ({}), {} charts; {} texels, {} observed, {} holes{}; rejected samples: {} back-facing, "
                      "{} outside, {} occluded, {} mixed",
                      m.id, sum.texture_size, sum.size_reason, sd.atlas.chart_count, st.texels, st.observed, st.holes,
                      st.holes && o.bake.hole_fill == bake::HoleFill::Inpaint ? " (inpainted)" : "", st.backfacing, st.outside,
                      st.occluded, st.mixed);
            if (st.observed == 0) log::warn("{}: no camera sees it; its albedo is a guess", m.id);
            if (summaries) summaries->push_back(sum);
        }
        shapes.push_back(std::move(sd));
    }
    return shapes;
}

/// One warning naming the shapes whose images show much more light than the scene's lights can
/// put there (solve::ShapeData::far_above_max on more than kFarShare of their observed texels):
/// their albedo is clamped there, so it is wrong, and the cause is usually in the inputs.
void warn_far_above_max(const scene::Scene& sc, const std::vector<solve::ShapeData>& shapes, float albedo_max) {
    using solve::kFarShare;
    std::vector<std::string> named;
    std::size_t count = 0;
    for (const auto& sd : shapes) {
        if (!sd.solved || sd.observed_texels == 0) continue;
        const double share = double(sd.far_above_max) / double(sd.observed_texels);
        if (share <= kFarShare) continue;
        if (++count <= 5) named.push_back(fmt::format("{} ({:.0f} %)", sc.meshes[sd.shape].id, 100.0 * share));
    }
    // Seen but dark, and no light reaches them in the scene (a shadowed or closed-off surface,
    // or images of direct light only): nothing says what their albedo is.
    std::vector<std::string> dark;
    for (const auto& sd : shapes) {
        const std::size_t seen = sd.observed_texels + sd.unlit_texels;
        if (sd.solved && seen > 0 && double(sd.unlit_texels) > 0.5 * double(seen))
            dark.push_back(fmt::format("{} ({:.0f} %)", sc.meshes[sd.shape].id, 100.0 * double(sd.unlit_texels) / double(seen)));
    }
    if (!dark.empty())
        log::warn("{}{}: most of what the cameras saw of it receives no light in the scene and looks black, so its albedo there is "
                  "not known (filled from its lit texels, or 0 where none is lit)",
                  fmt::join(dark.begin(), dark.begin() + std::ptrdiff_t(std::min<std::size_t>(dark.size(), 5)), ", "),
                  dark.size() > 5 ? fmt::format(" and {} more shapes", dark.size() - 5) : "");
    if (count == 0) return;
    log::warn("{}{}: the images show more light than the scene's emitters can put there on that share of the observed texels "
              "(their albedo came out above {:g} and was clamped to --albedo-max {:g}, so it is wrong there): check the "
              "emitters' strength and units, the images' exposure, and whether something in the scene blocks the light",
              fmt::join(named, ", "), count > named.size() ? fmt::format(" and {} more shapes", count - named.size()) : "",
              double(solve::kFarAboveMax * albedo_max), double(albedo_max));
}

}  // namespace

/// Refuses an output folder where an input would be overwritten: any file the scene was read from
/// (its XML files and includes, meshes, bitmaps of BSDFs and emitters) or an image lying in OUT or
/// in the folders recover writes into (--force or not).
void check_inputs_outside(const std::string& out, const Inputs& in) {
    const fs::path o = resolved_path(out);
    std::vector<std::string> files = {in.scene.path};
    files.insert(files.end(), in.scene.files.begin(), in.scene.files.end());  // includes, meshes, bitmaps
    for (const auto& c : in.captures) files.push_back(c.file);
    for (const std::string& f : files) {
        const fs::path dir = resolved_path(f).parent_path();
        for (const char* sub : {"", "textures", "maps", "meshes"})
            if (dir == (*sub ? o / sub : o))
                throw Error(ErrorKind::Usage,
                            fmt::format("output folder {} holds the input {}: writing there could overwrite it; choose another -o",
                                        out, f));
    }
}

/// With --force an output folder may hold files of an earlier run in the folders this run writes
/// into; they stay (nothing is deleted) but are named, since they are not part of this result.
void warn_stale(const fs::path& out, const std::set<std::string>& written) {
    std::vector<std::string> stale;
    std::error_code ec;
    for (const char* sub : {"textures", "maps", "meshes"})
        for (auto it = fs::directory_iterator(out / sub, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
            const std::string rel = std::string(sub) + "/" + it->path().filename().string();
            if (it->is_regular_file(ec) && !written.count(rel) && !rel.ends_with(".tmp")) stale.push_back(rel);
        }
    if (stale.empty()) return;
    std::sort(stale.begin(), stale.end());
    std::string names;
    for (std::size_t i = 0; i < std::min<std::size_t>(3, stale.size()); ++i) names += (i ? ", " : "") + stale[i];
    log::warn("{}: {} file(s) of an earlier run left as they were ({}{}); they are not part of this result", out.string(), stale.size(),
              names, stale.size() > 3 ? ", …" : "");
}

/// Moves the staged files into OUT (report.json and report.html last). The earlier evaluation
/// of OUT, if any, describes the textures just replaced: its evaluation.json is removed first
/// (evaluate writes it again). Then the files of an earlier run that this one did not replace
/// are named (--force).
void commit_outputs(output::Staging& staging, const std::string& out, bool force) {
    const fs::path dir(out);
    std::error_code ec;
    const bool evaluated = fs::exists(fs::symlink_status(dir / "evaluation.json", ec));
    const std::vector<std::string> moved = staging.commit({"scene.xml", "report.json", "report.html"},
                                                          evaluated ? std::vector<std::string>{"evaluation.json"} : std::vector<std::string>{});
    if (evaluated) {
        // evaluate's images (eval/, views/) stay, named: they show the textures replaced.
        std::size_t images = 0;
        for (const char* sub : {"eval", "views"})
            for (auto it = fs::directory_iterator(dir / sub, ec); !ec && it != fs::directory_iterator(); it.increment(ec))
                if (it->is_regular_file(ec)) ++images;
        ec.clear();
        log::warn("{}: evaluation.json of an earlier evaluate removed (it measured the textures now replaced){}; run delight "
                  "evaluate again", out, images ? fmt::format("; its {} image(s) in eval/ and views/ show the old textures until then", images) : "");
    }
    if (force) warn_stale(dir, std::set<std::string>(moved.begin(), moved.end()));
}

/// The albedo is the observed radiance over the known irradiance: a scene with no light (no
/// emitter, or each one dark) or with no shape to recover has none to give.
void require_light_and_shapes(const scene::Scene& sc) {
    bool lit = false;
    for (const scene::Emitter& e : sc.emitters) {
        const bool radiant = e.type == scene::Emitter::Type::Area || e.type == scene::Emitter::Type::Constant;
        const Color c = radiant ? e.radiance : e.type == scene::Emitter::Type::Directional ? e.irradiance : e.intensity;
        const bool has_area = e.type != scene::Emitter::Type::Area ||
                              (e.shape >= 0 && std::size_t(e.shape) < sc.meshes.size() && !sc.meshes[std::size_t(e.shape)].triangles.empty());
        if (max_component(c) > 0.0f && std::isfinite(max_component(c)) && has_area) lit = true;
    }
    if (!lit)
        throw Error(ErrorKind::Input, Location{sc.path},
                    sc.emitters.empty() ? "the scene has no emitter: recover needs the light sources that lit the images"
                                        : "every emitter of the scene is dark (zero radiance or intensity): recover needs the light "
                                          "sources that lit the images");
    bool any = false;
    for (const scene::Mesh& m : sc.meshes) any |= m.emitter < 0 && !m.triangles.empty();
    if (!any) throw Error(ErrorKind::Input, Location{sc.path}, "the scene has no shape to recover (every shape emits, or there is none)");
}

/// The images' path depth: --max-depth, else the scene integrator's max_depth. 0 or 1 shows no
/// light reflected by any surface. A finite depth cuts paths that a model of every bounce counts
/// (E_i gathered from the images' radiance has one segment more than the light reaching a texel
/// may have: 0.5 read as 0.17-0.39 at max_depth 2, cbox −1.7 % at 6), so the solvers are told.
int images_depth(const scene::Scene& sc, const RecoverOptions& o) {
    const bool given = o.max_depth != -2;
    const int depth = given ? o.max_depth : sc.integrator.max_depth;
    if (depth < -1) throw Error(ErrorKind::Usage, fmt::format("--max-depth must be -1 (unlimited) or at least 2, got {}", depth));
    if ((depth == 0 || depth == 1) && given)
        throw Error(ErrorKind::Usage, fmt::format("--max-depth {}: such images show no light reflected by a surface, so there is "
                                                  "no albedo to recover (-1: unlimited, or at least 2)", depth));
    if (depth == 0 || depth == 1)
        throw Error(ErrorKind::Input, Location{sc.path},
                    fmt::format("the scene's integrator has max_depth {}: its images show no light reflected by a surface, "
                                "so there is no albedo to recover (use -1, all bounces, or give --max-depth)", depth));
    if (depth >= 2) {
        if (o.solve.solver == solve::Solver::FixedPoint && o.solve.fixed_point_source == solve::IndirectSource::Gather)
            log::warn("{}: the images have paths of at most {} segments (max_depth); fixed-point with gathered E_i models every "
                      "bounce, so where light bounces more than {} time(s) its albedo comes out too low (the gather and "
                      "light-traced solvers model the depth)",
                      given ? "--max-depth" : sc.path, depth, depth - 2);
        else
            log::info("{}: the images have paths of at most {} segments (max_depth): E_i is that of at most {} bounce(s)",
                      given ? "--max-depth" : sc.path, depth, depth - 2);
    }
    return depth;
}

/// Makes OUT and its folders, checked; the lock it returns is held while the run writes.
output::FolderLock prepare_output(const std::string& out, bool force, const Inputs& in) {
    // The folder the path names once made: "A/missing/.." is A, which a check of the path as
    // written would call absent (its "missing" does not resolve).
    const fs::path where = resolved_path(out);
    if (fs::exists(where) && !fs::is_directory(where)) throw Error(ErrorKind::IO, Location{out}, "output exists and is not a folder");
    check_inputs_outside(out, in);
    if (fs::exists(where) && !fs::is_empty(where) && !force)
        throw Error(ErrorKind::Usage, fmt::format("output folder {} exists and is not empty; use --force to write into it", out));
    output::make_folders(out);
    output::FolderLock lock(out);  // before anything is written into it
    return lock;
}

RecoverResult recover(const RecoverOptions& o) {
    // Options that only the solver reads, checked before anything is loaded or written.
    if (!(o.solve.albedo_max > 0.0f) || !std::isfinite(o.solve.albedo_max))
        throw Error(ErrorKind::Usage, fmt::format("--albedo-max must be a positive number, got {}", o.solve.albedo_max));
    if (!(o.solve.indirect_smoothing >= 0.0f) || !std::isfinite(o.solve.indirect_smoothing))
        throw Error(ErrorKind::Usage, fmt::format("--indirect-smoothing must be 0 or a positive number of texels, got {}",
                                                  o.solve.indirect_smoothing));
    RecoverResult result;
    auto t_all = Clock::now();
    auto t0 = Clock::now();
    Inputs in = load_inputs(o);
    const scene::Scene& sc = in.scene;
    require_light_and_shapes(sc);
    solve::SolveOptions so = o.solve;
    so.max_depth = images_depth(sc, o);
    const output::FolderLock lock = prepare_output(o.out, o.force, in);
    result.timings["load"] = since(t0);

    t0 = Clock::now();
    trace::Tracer tracer(sc);
    result.timings["bvh"] = since(t0);
    log::debug("Embree: coherent ray batches as {} ({:.1f} % of the area in fine triangles{})", tracer.packets() ? "packets" : "streams",
               100.0 * tracer.fine_share(), tracer.native_packets() ? ", native 16-wide packets" : "");

    t0 = Clock::now();
    double atlas_seconds = 0;
    std::vector<solve::ShapeData> shapes = bake_shapes(in, tracer, o, &result.shapes, &atlas_seconds, kRecoverBytesPerTexel);
    result.timings["atlas"] = atlas_seconds;
    result.timings["bake"] = since(t0) - atlas_seconds;

    t0 = Clock::now();
    result.report = solve::solve(sc, tracer, shapes, so, [&](const solve::IterationStats& it) {
        log::info("{} iteration {}: L error mean {:.4f} max {:.4f}, albedo change {:.5f}, {:.2f} s, {:.3g} rays",
                  solve::solver_name(o.solve.solver), it.iteration, it.mean_rel_error, it.max_rel_error, it.rho_change,
                  it.seconds, double(it.rays));
    });
    result.timings["direct"] = result.report.direct_seconds;
    result.timings["solve"] = result.report.solve_seconds;
    warn_far_above_max(sc, shapes, o.solve.albedo_max);

    // Outputs: all written into a staging folder, then moved into OUT at once (a run that fails
    // or is interrupted while writing leaves OUT as it was).
    t0 = Clock::now();
    output::Staging staging(o.out);
    const fs::path out(staging.path());
    for (const char* sub : {"textures", "maps", "meshes"}) output::make_folders((out / sub).string());
    // One file per task (each written atomically; EXR compression dominates), so that one big
    // shape's seven images and mesh are written side by side too.
    std::vector<exporter::ExportedShape> exported(shapes.size());
    std::vector<std::function<void()>> tasks;
    for (std::size_t k = 0; k < shapes.size(); ++k) {
        const solve::ShapeData& sd = shapes[k];
        const scene::Mesh& m = sc.meshes[sd.shape];
        const std::string stem = file_stem(m.id);
        const std::string mesh_rel = "meshes/" + stem + ".obj";
        tasks.push_back([&out, &m, &sd, mesh_rel] { exporter::write_obj((out / mesh_rel).string(), m, sd.atlas); });
        exporter::ExportedShape es{sd.shape, mesh_rel, ""};
        if (sd.solved) {
            es.texture_file = "textures/" + stem + ".exr";
            auto put = [&](const image::Image* img, const std::string& rel) {
                tasks.push_back([&out, img, rel] { image::write(*img, (out / rel).string()); });
            };
            put(&sd.albedo, es.texture_file);
            put(&sd.albedo, "textures/" + stem + ".png");
            put(&sd.observed.radiance, "maps/" + stem + "_radiance.exr");
            put(&sd.direct, "maps/" + stem + "_direct.exr");
            put(&sd.indirect, "maps/" + stem + "_indirect.exr");
            put(&sd.error, "maps/" + stem + "_error.exr");
            const std::string cov = "maps/" + stem + "_coverage.exr";
            tasks.push_back([&out, &sd, cov] { image::write(coverage_image(sd.observed), (out / cov).string()); });
        }
        exported[k] = es;
    }
    parallel_for(tasks.size(), 1, [&](std::size_t t0_, std::size_t t1_) {
        for (std::size_t t = t0_; t < t1_; ++t) tasks[t]();
    });
    exporter::write_atomically((out / "scene.xml").string(), exporter::mitsuba_scene_xml(sc, exported));
    result.timings["write"] = since(t0);
    result.timings["total"] = since(t_all);

    nlohmann::json rep;
    rep["scene"] = fs::absolute(o.scene).string();
    rep["images"] = o.images.empty() ? std::string() : fs::absolute(o.images).string();
    rep["solver"] = solve::solver_name(o.solve.solver);
    rep["options"] = {{"iterations", o.solve.iterations}, {"tolerance", o.solve.tolerance}, {"photons", o.solve.photons},
                      {"seed", o.solve.seed},             {"texture_size", o.atlas.texture_size},
                      {"texture_range", {o.atlas.min_size, o.atlas.max_size}}, {"padding", o.atlas.padding},
                      {"reject_mixed", o.bake.reject_mixed},  {"noise_budget", o.solve.noise_budget},
                      {"irradiance_noise", o.solve.direct_sampling.target_noise},
                      {"indirect_smoothing", o.solve.indirect_smoothing}, {"albedo_max", o.solve.albedo_max}, {"direct_samples", o.solve.direct_sampling.max_samples},
                      {"gather_samples", o.solve.gather_sampling.max_samples}, {"max_depth", so.max_depth}};
    rep["captures"] = nlohmann::json::array();
    for (const auto& c : in.captures) rep["captures"].push_back({{"sensor", c.name}, {"file", fs::absolute(c.file).string()}, {"masked_pixels", c.masked}});
    rep["shapes"] = nlohmann::json::object();
    for (const auto& s : result.shapes)
        rep["shapes"][s.id] = {{"texture_size", s.texture_size}, {"size_reason", s.size_reason}, {"texels", s.texels},
                               {"observed", s.observed},         {"holes", s.holes}};
    for (const auto& sd : shapes)
        if (sd.solved && rep["shapes"].contains(sc.meshes[sd.shape].id)) {
            auto& j = rep["shapes"][sc.meshes[sd.shape].id];
            j["observation_noise"] = sd.observation_noise;  // median relative std error of L_obs (0: unknown)
            j["irradiance_noise_target"] = sd.target_noise;
            j["albedo_far_above_max"] = sd.far_above_max;  // observed texels whose ρ came out > kFarAboveMax × albedo_max (filled or clamped)
            j["unlit"] = sd.unlit_texels;                   // observed texels with no light in the scene and none seen
        }
    rep["iterations"] = nlohmann::json::array();
    for (const auto& it : result.report.iterations) rep["iterations"].push_back(iteration_json(it));
    rep["rays"] = result.report.rays + result.report.direct_rays;
    rep["direct_rays"] = result.report.direct_rays;
    rep["timings"] = result.timings;
    exporter::write_atomically((out / "report.json").string(), rep.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");

    // Last, so that whatever goes wrong here leaves every other output complete.
    try {
        report::ReportOptions ro;
        ro.shown_dir = o.out;
        report::write_report_html(staging.path(), ro);
        // A folder (or other non-file) where it must go costs the report, not the rest.
        std::error_code ec;
        const fs::path html = fs::path(o.out) / "report.html";
        const fs::file_status st = fs::symlink_status(html, ec);
        if (fs::exists(st) && !fs::is_regular_file(st)) {
            fs::remove(out / "report.html", ec);
            throw Error(ErrorKind::IO, Location{html.string()}, "is in the way (not a plain file)");
        }
    } catch (const std::exception& e) {
        result.report_error = e.what();
        log::warn("report.html not written ({}); the other outputs are complete", e.what());
    }
    commit_outputs(staging, o.out, o.force);
    return result;
}

std::vector<ShapeSummary> bake(const RecoverOptions& o) {
    Inputs in = load_inputs(o);
    const output::FolderLock lock = prepare_output(o.out, o.force, in);
    trace::Tracer tracer(in.scene);
    std::vector<ShapeSummary> summaries;
    double atlas_seconds = 0;
    std::vector<solve::ShapeData> shapes = bake_shapes(in, tracer, o, &summaries, &atlas_seconds, kBakeBytesPerTexel);
    output::Staging staging(o.out);
    const fs::path out(staging.path());
    for (const char* sub : {"maps", "meshes"}) output::make_folders((out / sub).string());
    auto put = [&](const image::Image& img, const std::string& rel) { image::write(img, (out / rel).string()); };
    for (std::size_t k = 0; k < shapes.size(); ++k) {
        const auto& sd = shapes[k];
        if (!sd.solved) continue;
        const std::string id = file_stem(in.scene.meshes[sd.shape].id);
        put(sd.observed.radiance, "maps/" + id + "_radiance.exr");
        put(sd.observed.variance, "maps/" + id + "_variance.exr");
        put(sd.observed.count, "maps/" + id + "_count.exr");
        put(coverage_image(sd.observed), "maps/" + id + "_coverage.exr");
        exporter::write_obj((out / "meshes" / (id + ".obj")).string(), in.scene.meshes[sd.shape], sd.atlas);
    }
    commit_outputs(staging, o.out, o.force);
    return summaries;
}

}  // namespace delight::pipeline
