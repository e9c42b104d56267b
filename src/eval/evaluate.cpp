// `evaluate`: checks everything first, then the albedo part, the re-renders, the regions, the
// per-view images, and OUT/evaluation.json last.
#include "delight/eval/evaluate.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "delight/bake/captures.h"
#include "delight/core/error.h"
#include "delight/core/file_name.h"
#include "delight/core/log.h"
#include "delight/core/parallel.h"
#include "delight/core/progress.h"
#include "delight/export/obj.h"
#include "delight/image/colour.h"
#include "delight/render/render.h"

namespace delight::eval {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

const char* kChannelNames[4] = {"r", "g", "b", "luminance"};

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json stats_json(const ErrorStats& s) {
    json j;
    j["count"] = s.count;
    j["skipped"] = s.skipped;
    for (auto [name, v] : {std::pair{"mean", s.mean}, {"median", s.median}, {"p95", s.p95}, {"max", s.max}, {"bias", s.bias},
                           {"mean_recovered", s.mean_recovered}, {"mean_true", s.mean_true}, {"ratio_bias", s.ratio_bias}})
        j[name] = s.count ? num(v) : json(nullptr);
    return j;
}

json group_json(const AlbedoGroup& g) {
    json j;
    j["texels"] = g.texels;
    std::size_t skipped = 0;
    for (int c = 0; c < 3; ++c) skipped += g.channel[c].skipped;
    j["skipped"] = skipped;
    // Summary = mean over R, G, B of the per-channel statistic (channels with values only).
    for (const char* key : {"mean", "median", "p95", "max", "bias", "ratio_bias"}) {
        double sum = 0;
        int used = 0;
        for (int c = 0; c < 3; ++c) {
            const ErrorStats& s = g.channel[c];
            if (!s.count) continue;
            std::string k = key;
            sum += k == "mean" ? s.mean : k == "median" ? s.median : k == "p95" ? s.p95 : k == "max" ? s.max
                 : k == "bias" ? s.bias : s.ratio_bias;
            ++used;
        }
        j[key] = used ? num(sum / used) : json(nullptr);
    }
    json pc;
    for (int c = 0; c < 4; ++c) pc[kChannelNames[c]] = stats_json(g.channel[c]);
    j["per_channel"] = pc;
    return j;
}

json view_json(const ViewResult& v) {
    return {{"file", v.file},
            {"render", v.render_file},
            {"pixels", v.pixels},
            {"excluded", v.excluded},
            {"mean_rel_error", num(v.mean_rel_error)},
            {"bias", num(v.bias)},
            {"bias_rgb", {num(v.bias_rgb.x), num(v.bias_rgb.y), num(v.bias_rgb.z)}},
            {"psnr", num(v.psnr)},
            {"peak", num(v.peak)},
            {"mse", num(v.mse)},
            {"noise_rel_error", num(v.noise_rel_error)},
            {"psnr_noise", num(v.psnr_noise)},
            {"noise_mse_share", num(v.noise_mse_share)},
            {"epsilon", num(v.epsilon)},
            {"block_rel_error", num(v.block_rel_error)},
            {"block_noise_rel_error", num(v.block_noise_rel_error)},
            {"blocks", v.blocks}};
}

json pixel_stats_json(const PixelStats& s) {
    return {{"mean_luminance", num(s.mean_luminance)},
            {"std_luminance", num(s.std_luminance)},
            {"mean_rgb", {num(s.mean_rgb.x), num(s.mean_rgb.y), num(s.mean_rgb.z)}},
            {"xy", {num(s.xy.x), num(s.xy.y)}}};
}

json region_json(const RegionResult& r) {
    json j;
    j["view"] = r.region.view;
    j["default"] = r.region.is_default;
    if (r.region.kind == Region::Kind::Rect) {
        j["kind"] = "rect";
        j["rect"] = {r.region.x, r.region.y, r.region.w, r.region.h};
    } else {
        j["kind"] = "shape";
        j["shape"] = r.region.shape;
    }
    j["pixels"] = r.original.pixels;
    j["original"] = pixel_stats_json(r.original);
    j["rerendered"] = pixel_stats_json(r.rerendered);
    j["rel_mean_luminance"] = num(r.rel_mean_luminance);
    j["dx"] = num(r.dx);
    j["dy"] = num(r.dy);
    return j;
}

json read_report(const fs::path& path) {
    if (!fs::is_regular_file(path))
        throw Error(ErrorKind::Input, Location{path.string()}, "missing: not an output folder of `delight recover`");
    std::ifstream f(path);
    if (!f) throw Error(ErrorKind::IO, Location{path.string()}, "cannot read file");
    json j;
    try {
        j = json::parse(f);
    } catch (const json::exception& e) {
        // nlohmann quotes the bytes it last read: bytes of invalid UTF-8 went raw to the terminal.
        std::string why = e.what();
        std::string shown;
        for (unsigned char c : why) shown += c < 0x20 || c >= 0x7f ? fmt::format("\\x{:02X}", c) : std::string(1, char(c));
        throw Error(ErrorKind::Input, Location{path.string()}, fmt::format("not valid JSON ({})", shown));
    }
    if (!j.is_object()) throw Error(ErrorKind::Input, Location{path.string()}, "not a report of `delight recover` (not a JSON object)");
    return j;
}

/// The captures: --images DIR, else exactly the files `recover` used (report.json "captures",
/// paths as recorded, i.e. relative to the folder recover ran in), else report.json "images".
std::vector<bake::Capture> load_images(const scene::Scene& rec, const EvaluateOptions& o, const json& report,
                                       const fs::path& report_path, std::string* images_used) {
    bake::CaptureOptions co;
    if (!o.images.empty()) {
        co.dir = o.images;
        *images_used = o.images;
        return bake::load_captures(rec, co);
    }
    if (report.contains("captures") && report["captures"].is_array() && !report["captures"].empty()) {
        std::set<std::string> seen;
        for (const auto& c : report["captures"]) {
            if (!c.contains("sensor") || !c.contains("file") || !c["sensor"].is_string() || !c["file"].is_string())
                throw Error(ErrorKind::Input, Location{report_path.string()}, "\"captures\" entries need \"sensor\" and \"file\"");
            std::string sensor = c["sensor"], file = c["file"];
            if (!fs::is_regular_file(file))
                throw Error(ErrorKind::Input, Location{file},
                            fmt::format("image recorded in {} not found (paths are relative to where recover ran; give --images DIR)",
                                        report_path.string()));
            bool known = false;
            for (std::size_t i = 0; i < rec.sensors.size(); ++i)
                known |= (rec.sensors[i].id.empty() ? std::to_string(i) : rec.sensors[i].id) == sensor;
            if (!known)
                throw Error(ErrorKind::Input, Location{report_path.string()},
                            fmt::format("capture of sensor '{}' but the recovered scene has no such sensor", sensor));
            if (!seen.insert(sensor).second)
                throw Error(ErrorKind::Input, Location{report_path.string()},
                            fmt::format("\"captures\" lists sensor '{}' twice (edited by hand?); give --images DIR", sensor));
            co.overrides.emplace_back(sensor, file);
        }
        *images_used = report.value("images", std::string());
        return bake::load_captures(rec, co);
    }
    std::string dir = report.value("images", std::string());
    if (dir.empty())
        throw Error(ErrorKind::Input, Location{report_path.string()}, "records no images; give --images DIR");
    co.dir = dir;
    *images_used = dir;
    return bake::load_captures(rec, co);
}

bool is_solved(const scene::Mesh& m) { return m.emitter < 0 && !m.triangles.empty(); }

std::size_t find_shape(const scene::Scene& s, const std::string& id) {
    for (std::size_t i = 0; i < s.meshes.size(); ++i)
        if (s.meshes[i].id == id) return i;
    return s.meshes.size();
}

const scene::Texture* reflectance_of(const scene::Scene& s, const scene::Mesh& m) {
    if (m.emitter >= 0 || m.bsdf < 0 || std::size_t(m.bsdf) >= s.bsdfs.size()) return nullptr;
    return &s.bsdfs[std::size_t(m.bsdf)].reflectance;
}

/// The recovered albedo as camera `sensor` sees it: 4 × 4 stratified primary rays per pixel (a box
/// filter over the pixel), each the reflectance at its hit (0 for emitters and misses). `centre`
/// gets the shape of each pixel centre's hit (−2: none).
image::Image albedo_view(const scene::Scene& sc, const trace::Tracer& tracer, std::size_t sensor, std::vector<int32_t>* centre) {
    const scene::PerspectiveCamera& cam = sc.sensors[sensor].camera;
    const int w = sc.sensors[sensor].width(), h = sc.sensors[sensor].height();
    constexpr int kSub = 4;
    image::Image img(w, h, 3);
    centre->assign(std::size_t(w) * h, -2);
    parallel_for(std::size_t(h), 1, [&](std::size_t y0, std::size_t y1) {
        const int per_pixel = kSub * kSub + 1;
        std::vector<trace::TRay> rays(std::size_t(w) * per_pixel);
        std::vector<trace::Hit> hits(rays.size());
        for (std::size_t y = y0; y < y1; ++y) {
            for (int x = 0; x < w; ++x)
                for (int k = 0; k < per_pixel; ++k) {
                    Vec2d p = k == kSub * kSub ? Vec2d{x + 0.5, y + 0.5}
                                               : Vec2d{x + (k % kSub + 0.5) / kSub, y + (k / kSub + 0.5) / kSub};
                    scene::Ray r = cam.ray(p);
                    rays[std::size_t(x) * per_pixel + k] = {Vec3f(r.o), Vec3f(r.d), float(r.tmin),
                                                            std::isfinite(r.tmax) ? float(r.tmax) : INFINITY};
                }
            tracer.intersect(rays, hits);
            for (int x = 0; x < w; ++x) {
                Color sum{0.0f};
                for (int k = 0; k < kSub * kSub; ++k) {
                    const trace::Hit& hit = hits[std::size_t(x) * per_pixel + k];
                    if (!hit.valid) continue;
                    if (const scene::Texture* t = reflectance_of(sc, sc.meshes[hit.shape])) sum += t->eval(hit.uv);
                }
                img.set_rgb(x, int(y), sum / float(kSub * kSub));
                const trace::Hit& c = hits[std::size_t(x) * per_pixel + kSub * kSub];
                (*centre)[y * std::size_t(w) + x] = c.valid ? int32_t(c.shape) : -2;
            }
        }
    });
    return img;
}

fs::path sub_file(const fs::path& out, const char* sub, const std::string& name) { return out / sub / name; }

void make_dir(const fs::path& p) {
    std::error_code ec;
    fs::create_directories(p, ec);
    if (ec) throw Error(ErrorKind::IO, Location{p.string()}, "cannot create folder: " + ec.message());
}

}  // namespace

namespace {
EvaluationResult evaluate_unchecked(const EvaluateOptions& o) {
    const auto t_start = Clock::now();
    EvaluationResult res;
    const fs::path out(o.out);
    if (!fs::is_directory(out))
        throw Error(ErrorKind::Input, Location{o.out}, "not a folder (expected the output folder of `delight recover`)");
    const output::FolderLock lock(o.out);  // one run at a time writes into OUT
    const fs::path report_path = out / "report.json", scene_path = out / "scene.xml";
    const json report = read_report(report_path);
    if (!fs::is_regular_file(scene_path))
        throw Error(ErrorKind::Input, Location{scene_path.string()}, "missing: not an output folder of `delight recover`");
    if (o.spp < 1) throw Error(ErrorKind::Usage, fmt::format("--spp must be >= 1, got {}", o.spp));
    int padding = 4;
    if (report.contains("options") && report["options"].contains("padding") && report["options"]["padding"].is_number_integer())
        padding = report["options"]["padding"];

    const scene::Scene rec = scene::load_scene(scene_path.string());
    rec.require_diffuse();

    // ---- Checks and inputs, before anything is written.
    std::unique_ptr<scene::Scene> truth;
    std::vector<std::size_t> solved, compared;  // compared: the solved shapes the truth has an albedo for
    std::vector<image::Image> coverage;
    for (std::size_t i = 0; i < rec.meshes.size(); ++i)
        if (is_solved(rec.meshes[i])) solved.push_back(i);
    // Shapes recover wrote that scene.xml no longer has (edited by hand?) are not evaluated: say so.
    if (report.contains("shapes") && report["shapes"].is_object()) {
        std::vector<std::string> gone;
        for (const auto& [id, v] : report["shapes"].items())
            if (find_shape(rec, id) == rec.meshes.size()) gone.push_back("'" + id + "'");
        if (!gone.empty())
            log::warn("{}: {} shape(s) of report.json are not in {} and are not evaluated: {}", o.out, gone.size(),
                      scene_path.string(), fmt::join(gone.begin(), gone.begin() + std::ptrdiff_t(std::min<std::size_t>(gone.size(), 8)), ", "));
    }
    if (!o.truth.empty()) {
        scene::LoadOptions lo;
        lo.defines = o.defines;
        truth = std::make_unique<scene::Scene>(scene::load_scene(o.truth, lo));
        for (std::size_t i : solved) {
            const std::string& id = rec.meshes[i].id;
            const std::size_t t = find_shape(*truth, id);
            if (t == truth->meshes.size())
                throw Error(ErrorKind::Input, Location{truth->path},
                            fmt::format("the truth has no shape '{}' (a shape of {})", id, scene_path.string()));
            // A truth shape with no diffuse albedo (a metal, glass…) or one that emits has nothing
            // to compare a recovered albedo with: left out, and said, rather than counted.
            const scene::Mesh& tm = truth->meshes[t];
            const scene::Bsdf* tb = tm.bsdf >= 0 && std::size_t(tm.bsdf) < truth->bsdfs.size() ? &truth->bsdfs[std::size_t(tm.bsdf)] : nullptr;
            if (tb && !tb->is_diffuse()) {
                log::warn("{}: the truth's shape '{}' has a '{}' BSDF, no diffuse albedo: its albedo is not evaluated", tm.loc.str(), id, tb->type);
                continue;
            }
            if (tm.emitter >= 0) {
                log::warn("{}: the truth's shape '{}' is an emitter, the recovered one is not: its albedo is not evaluated", tm.loc.str(), id);
                continue;
            }
            fs::path cov = out / "maps" / (file_stem(id) + "_coverage.exr");
            if (!fs::is_regular_file(cov))
                throw Error(ErrorKind::Input, Location{cov.string()}, fmt::format("missing: the coverage map of shape '{}'", id));
            image::Image c = image::read(cov.string());
            for (int y = 0; y < c.height(); ++y)
                for (int x = 0; x < c.width(); ++x) {
                    const float v = c.at(x, y, 0);
                    if (!(v == 0.0f || v == 1.0f || v == 2.0f || v == 3.0f))
                        throw Error(ErrorKind::Input, Location{cov.string()},
                                    fmt::format("texel ({}, {}) holds {}, not a coverage state (0 empty, 1 observed, 2 filled, 3 gutter)", x, y, v));
                }
            coverage.push_back(std::move(c));
            compared.push_back(i);
        }
    }

    const bool need_images = o.render || o.views;
    std::vector<bake::Capture> caps;
    std::string images_used;
    if (need_images) caps = load_images(rec, o, report, report_path, &images_used);

    std::unique_ptr<trace::Tracer> tracer;
    std::vector<PixelShapes> owners;  // per capture
    if (need_images) {
        tracer = std::make_unique<trace::Tracer>(rec);
        for (const auto& c : caps) owners.push_back(pixel_shapes(rec, *tracer, c.sensor));
    }

    // Regions: resolve and check them now.
    std::vector<Region> regions;
    std::vector<std::size_t> region_cap;
    std::vector<std::vector<uint8_t>> region_mask;
    if (!o.render && !o.regions.empty()) log::warn("--region is ignored with --no-render");
    if (o.render) {
        regions = o.regions;
        if (regions.empty()) {
            // Per solved shape, the view where it covers most pixels.
            for (std::size_t s : solved) {
                std::size_t best = 0, best_count = 0;
                for (std::size_t c = 0; c < caps.size(); ++c) {
                    std::size_t count = 0;
                    for (int32_t id : owners[c].shape) count += id == int32_t(s);
                    if (count > best_count) { best = c; best_count = count; }
                }
                if (!best_count) continue;
                Region r;
                r.view = caps[best].name;
                r.kind = Region::Kind::Shape;
                r.shape = rec.meshes[s].id;
                r.is_default = true;
                regions.push_back(r);
            }
        }
        for (const Region& r : regions) {
            std::size_t sensor = rec.find_sensor(r.view);
            std::size_t ci = caps.size();
            for (std::size_t c = 0; c < caps.size(); ++c)
                if (caps[c].sensor == sensor) ci = c;
            if (ci == caps.size())
                throw Error(ErrorKind::Input, fmt::format("--region {}: view '{}' has no input image", r.view, r.view));
            const bake::Capture& cap = caps[ci];
            const int w = cap.image.width(), h = cap.image.height();
            std::vector<uint8_t> mask(std::size_t(w) * h, 0);
            if (r.kind == Region::Kind::Rect) {
                if (r.x < 0 || r.y < 0 || r.w <= 0 || r.h <= 0 || int64_t(r.x) + r.w > w || int64_t(r.y) + r.h > h)
                    throw Error(ErrorKind::Input, Location{cap.file},
                                fmt::format("--region {}:{},{},{},{} lies outside the {}x{} image", r.view, r.x, r.y, r.w, r.h, w, h));
                for (int y = r.y; y < r.y + r.h; ++y)
                    for (int x = r.x; x < r.x + r.w; ++x) mask[std::size_t(y) * w + x] = 1;
            } else {
                std::size_t s = find_shape(rec, r.shape);
                if (s == rec.meshes.size())
                    throw Error(ErrorKind::Input, Location{scene_path.string()},
                                fmt::format("--region {}:shape={}: no shape '{}'", r.view, r.shape, r.shape));
                std::size_t count = 0;
                for (std::size_t i = 0; i < mask.size(); ++i)
                    if (owners[ci].shape[i] == int32_t(s)) mask[i] = 1, ++count;
                if (!count)
                    throw Error(ErrorKind::Input, fmt::format("--region {}:shape={}: the shape covers no whole pixel of that view",
                                                              r.view, r.shape));
            }
            for (std::size_t i = 0; i < mask.size(); ++i) mask[i] &= cap.valid[i];
            region_cap.push_back(ci);
            region_mask.push_back(std::move(mask));
        }
    }

    // ---- Albedo against the truth.
    if (truth) {
        std::array<AlbedoAccumulators, 3> pooled;  // (a truth tracer is built inside only for meshes that differ)
        for (std::size_t k = 0; k < compared.size(); ++k) {
            res.shapes.push_back(compare_albedo(rec, compared[k], coverage[k], padding, *truth, nullptr, &pooled));
            const ShapeAlbedo& sa = res.shapes.back();
            if (sa.unmatched)
                log::warn("{}: {} texel(s) have no point on the truth shape within reach; not counted", sa.id, sa.unmatched);
        }
        res.all_observed = pooled[0].group();
        res.all_filled = pooled[1].group();
        res.all_unfilled = pooled[2].group();
    }

    // Folders first (a views path that is a file failed only after every re-render was replaced),
    // and the previous evaluation.json removed before the first file it describes is replaced: a
    // run that fails half way leaves no evaluation.json that describes other renders.
    if (o.render) make_dir(out / "eval");
    if (o.views) make_dir(out / "views");
    bool stale_removed = false;
    auto before_write = [&] {
        if (stale_removed) return;
        std::error_code ec;
        fs::remove(out / "evaluation.json", ec);
        if (ec) throw Error(ErrorKind::IO, Location{(out / "evaluation.json").string()}, "cannot remove the previous evaluation: " + ec.message());
        stale_removed = true;
    };

    // ---- Re-renders.
    std::vector<image::Image> renders(caps.size());
    if (o.render) {
        render::RenderOptions ro;
        ro.spp = o.spp;
        ro.seed = o.seed;
        double sum_i = 0, sum_r = 0;
        for (std::size_t c = 0; c < caps.size(); ++c) {
            const bake::Capture& cap = caps[c];
            ProgressScope scope("re-render " + cap.name, "rows");
            render::RenderResult rr = render::render_view(rec, *tracer, cap.sensor, ro);
            std::string rel = "eval/" + file_stem(cap.name) + "_render.exr";
            before_write();
            image::write(rr.mean, (out / rel).string());
            std::vector<uint8_t> used(cap.valid.size());
            std::size_t excluded = 0;
            for (std::size_t i = 0; i < used.size(); ++i) {
                used[i] = cap.valid[i] && !owners[c].emitter[i];
                excluded += cap.valid[i] && !used[i];
            }
            // One sample a pixel says nothing of the render's noise: unknown (n/a), not zero.
            ViewResult v = compare_view(cap.image, rr.mean, o.spp > 1 ? rr.variance : image::Image(), used);
            v.excluded = excluded;
            v.id = cap.name;
            v.file = cap.file;
            v.render_file = rel;
            sum_i += v.sum_input;
            sum_r += v.sum_render;
            log::info("{}: re-rendered at {} spp in {:.1f} s: mean rel error {:.4f} (render noise {}), bias {:+.4f}, PSNR {:.2f} dB",
                      v.id, o.spp, rr.seconds, v.mean_rel_error,
                      std::isfinite(v.noise_rel_error) ? fmt::format("{:.4f}", v.noise_rel_error) : std::string("unknown at 1 spp"),
                      v.bias, v.psnr);
            res.views.push_back(v);
            renders[c] = std::move(rr.mean);
        }
        if (!res.views.empty()) {
            ViewResult& s = res.summary;
            for (const ViewResult& v : res.views) {
                s.pixels += v.pixels;
                s.mean_rel_error += v.mean_rel_error;
                s.psnr += v.psnr;
                s.noise_rel_error += v.noise_rel_error;
                s.psnr_noise += v.psnr_noise;
                s.block_rel_error += v.block_rel_error;
                s.block_noise_rel_error += v.block_noise_rel_error;
                s.blocks += v.blocks;
                s.excluded += v.excluded;
            }
            double n = double(res.views.size());
            s.mean_rel_error /= n;
            s.psnr /= n;
            s.noise_rel_error /= n;
            s.psnr_noise /= n;
            s.block_rel_error /= n;
            s.block_noise_rel_error /= n;
            s.bias = sum_i > 0 ? sum_r / sum_i - 1.0 : 0.0;
        }
        for (std::size_t k = 0; k < regions.size(); ++k) {
            RegionResult rr;
            rr.region = regions[k];
            std::size_t c = region_cap[k];
            rr.original = pixel_stats(caps[c].image, region_mask[k]);
            rr.rerendered = pixel_stats(renders[c], region_mask[k]);
            rr.rel_mean_luminance = rr.original.mean_luminance > 0 ? rr.rerendered.mean_luminance / rr.original.mean_luminance - 1.0 : 0.0;
            rr.dx = rr.rerendered.xy.x - rr.original.xy.x;
            rr.dy = rr.rerendered.xy.y - rr.original.xy.y;
            res.regions.push_back(rr);
        }
    }

    // ---- Per-view images.
    if (o.views) {
        before_write();
        for (std::size_t c = 0; c < caps.size(); ++c) {
            const bake::Capture& cap = caps[c];
            std::vector<int32_t> centre;
            image::Image alb = albedo_view(rec, *tracer, cap.sensor, &centre);
            const int w = alb.width(), h = alb.height();
            image::Image shading(w, h, 3);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    int32_t s = centre[std::size_t(y) * w + x];
                    Color in = cap.image.rgb(x, y), a = alb.rgb(x, y), sh{0.0f};
                    if (s >= 0 && rec.meshes[std::size_t(s)].emitter >= 0) {
                        sh = in;  // emitters: their input radiance
                    } else if (s >= 0) {
                        for (int k = 0; k < 3; ++k) sh[k] = a[k] > 1e-6f ? in[k] / a[k] : 0.0f;
                    }
                    shading.set_rgb(x, y, sh);
                }
            image::write(alb, sub_file(out, "views", file_stem(cap.name) + "_albedo.exr").string());
            image::write(shading, sub_file(out, "views", file_stem(cap.name) + "_shading.exr").string());
            if (o.render) {
                double eps = res.views[c].epsilon;
                image::write(error_image(cap.image, renders[c], cap.valid, eps, 0.10),
                             sub_file(out, "views", file_stem(cap.name) + "_error.png").string());
            }
        }
    }

    // ---- evaluation.json.
    res.seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
    json j;
    j["version"] = 1;
    j["out"] = o.out;
    j["truth"] = o.truth.empty() ? json(nullptr) : json(o.truth);
    j["images"] = need_images ? json(images_used) : json(nullptr);
    j["spp"] = o.spp;
    j["seed"] = o.seed;
    if (truth) {
        j["albedo"] = {{"observed", group_json(*res.all_observed)},
                       {"filled", group_json(*res.all_filled)},
                       {"unfilled", group_json(*res.all_unfilled)}};
        json shapes = json::object();
        for (const ShapeAlbedo& s : res.shapes)
            shapes[s.id] = {{"albedo",
                             {{"observed", group_json(s.observed)},
                              {"filled", group_json(s.filled)},
                              {"unfilled", group_json(s.unfilled)},
                              {"match", s.match},
                              {"unmatched", s.unmatched},
                              {"texture_size", s.texture_size}}}};
        j["shapes"] = shapes;
    }
    if (o.render) {
        const ViewResult& s = res.summary;
        j["rerender"] = {{"views", res.views.size()},
                         {"mean_rel_error", num(s.mean_rel_error)},
                         {"bias", num(s.bias)},
                         {"psnr", num(s.psnr)},
                         {"noise_rel_error", num(s.noise_rel_error)},
                         {"psnr_noise", num(s.psnr_noise)},
                         {"block_rel_error", num(s.block_rel_error)},
                         {"block_noise_rel_error", num(s.block_noise_rel_error)},
                         {"epsilon_share", 0.01}};
        json views = json::object();
        for (const ViewResult& v : res.views) views[v.id] = view_json(v);
        j["views"] = views;
        j["regions"] = json::array();
        for (const RegionResult& r : res.regions) j["regions"].push_back(region_json(r));
    }
    j["seconds"] = res.seconds;
    res.json = j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    exporter::write_atomically((out / "evaluation.json").string(), res.json);
    return res;
}
}  // namespace

EvaluationResult evaluate(const EvaluateOptions& o) {
    // report.json is read field by field; a field of an unexpected type is the file's fault.
    try {
        return evaluate_unchecked(o);
    } catch (const json::exception& e) {
        throw Error(ErrorKind::Input, Location{(fs::path(o.out) / "report.json").string()},
                    fmt::format("not a report of `delight recover` ({})", e.what()));
    }
}

namespace {

std::string pct(double v) { return std::isfinite(v) ? fmt::format("{:7.3f}%", 100.0 * v) : std::string("     n/a"); }
std::string spct(double v) { return std::isfinite(v) ? fmt::format("{:+7.3f}%", 100.0 * v) : std::string("     n/a"); }

/// Mean over R, G, B of one statistic of a group (NaN when no channel has values).
double rgb_mean(const AlbedoGroup& g, double ErrorStats::*field) {
    double sum = 0;
    int n = 0;
    for (int c = 0; c < 3; ++c)
        if (g.channel[c].count) sum += g.channel[c].*field, ++n;
    return n ? sum / n : NAN;
}

void albedo_row(std::string& s, const std::string& id, const AlbedoGroup& obs, const AlbedoGroup& fil) {
    s += fmt::format("  {:<16} {:>8} {} {} {} {}   {:>7} {} {}\n", id, obs.texels, pct(rgb_mean(obs, &ErrorStats::mean)),
                     pct(rgb_mean(obs, &ErrorStats::p95)), pct(rgb_mean(obs, &ErrorStats::max)),
                     spct(rgb_mean(obs, &ErrorStats::bias)), fil.texels, pct(rgb_mean(fil, &ErrorStats::mean)),
                     spct(rgb_mean(fil, &ErrorStats::bias)));
}

}  // namespace

std::string format_table(const EvaluationResult& r) {
    std::string s;
    if (!r.shapes.empty()) {
        s += "albedo vs truth: relative error |rec - true| / true, mean over R, G, B of each statistic\n";
        s += fmt::format("  {:<16} {:>8} {:>8} {:>8} {:>8} {:>8}   {:>7} {:>8} {:>8}\n", "shape", "observed", "mean", "p95", "max",
                         "bias", "filled", "mean", "bias");
        for (const ShapeAlbedo& a : r.shapes) albedo_row(s, a.id, a.observed, a.filled);
        if (r.all_observed) albedo_row(s, "all", *r.all_observed, *r.all_filled);
        s += "  luminance (observed): ";
        for (const ShapeAlbedo& a : r.shapes)
            s += fmt::format("{} {}/{}  ", a.id, pct(a.observed.channel[3].mean), spct(a.observed.channel[3].ratio_bias));
        s += "(mean / ratio bias)\n";
    }
    if (!r.views.empty()) {
        s += "\nre-render vs input (luminance, pixels touching an emitter left out): mean |r - i| / (i + eps), "
             "bias = sum r / sum i - 1, PSNR (dB);\n  noise = what the re-render's own noise accounts for; 8x8 = the same on "
             "8 x 8 pixel block means\n";
        s += fmt::format("  {:<20} {:>9} {:>9} {:>8} {:>11} {:>11} {:>10} {:>11}\n", "view", "rel err", "bias", "PSNR",
                         "noise err", "noise PSNR", "8x8 err", "8x8 noise");
        auto row = [&s](const std::string& id, const ViewResult& v) {
            s += fmt::format("  {:<20} {}  {} {:8.2f}    {}    {:8.2f}   {}    {}\n", id, pct(v.mean_rel_error), spct(v.bias),
                             v.psnr, pct(v.noise_rel_error), v.psnr_noise, pct(v.block_rel_error), pct(v.block_noise_rel_error));
        };
        for (const ViewResult& v : r.views) row(v.id, v);
        row("all (mean)", r.summary);
    }
    if (!r.regions.empty()) {
        s += "\nregions: original | re-rendered (mean luminance, std, mean RGB, CIE xy)\n";
        for (const RegionResult& g : r.regions) {
            std::string what = g.region.kind == Region::Kind::Shape
                                   ? "shape=" + g.region.shape
                                   : fmt::format("{},{},{},{}", g.region.x, g.region.y, g.region.w, g.region.h);
            s += fmt::format("  {}:{} ({} px)  Y {:.6g} | {:.6g} ({:+.3f}%)  std {:.6g} | {:.6g}\n", g.region.view, what,
                             g.original.pixels, g.original.mean_luminance, g.rerendered.mean_luminance,
                             100.0 * g.rel_mean_luminance, g.original.std_luminance, g.rerendered.std_luminance);
            s += fmt::format("      RGB ({:.6g}, {:.6g}, {:.6g}) | ({:.6g}, {:.6g}, {:.6g})  xy ({:.6f}, {:.6f}) | ({:.6f}, "
                             "{:.6f})  dxy ({:+.6f}, {:+.6f})\n",
                             g.original.mean_rgb.x, g.original.mean_rgb.y, g.original.mean_rgb.z, g.rerendered.mean_rgb.x,
                             g.rerendered.mean_rgb.y, g.rerendered.mean_rgb.z, g.original.xy.x, g.original.xy.y,
                             g.rerendered.xy.x, g.rerendered.xy.y, g.dx, g.dy);
        }
    }
    s += fmt::format("\nevaluate took {:.1f} s\n", r.seconds);
    return s;
}

}  // namespace delight::eval
