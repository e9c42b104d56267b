// The three solvers. All share: E_d by next-event estimation, ρ = π L / (E_d + E_i) clamped to
// [0, 1] by raising E_i (METHOD step 7), holes filled by inpainting the albedo.
#include "delight/solve/solve.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "delight/core/error.h"
#include "delight/core/log.h"
#include "delight/core/progress.h"
#include "delight/core/random.h"
#include "delight/image/filters.h"
#include "delight/light/light_tracer.h"

namespace delight::solve {

Solver parse_solver(const std::string& name) {
    if (name == "paper") return Solver::Paper;
    if (name == "gather") return Solver::Gather;
    if (name == "fixed-point") return Solver::FixedPoint;
    throw Error(ErrorKind::Usage, fmt::format("--solver must be paper, gather or fixed-point, got '{}'", name));
}

const char* solver_name(Solver s) {
    switch (s) {
        case Solver::Paper: return "paper";
        case Solver::Gather: return "gather";
        case Solver::FixedPoint: return "fixed-point";
    }
    return "?";
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// Irradiance noise targets are multiplied by these where no camera saw the texel (E_d; gather).
constexpr float kUnobservedNoise = 10.0f, kUnobservedGatherNoise = 2.0f;

bool observed(const ShapeData& s, std::size_t i) { return s.observed.state[i] == bake::TexelState::Observed; }
bool on_surface(const ShapeData& s, std::size_t i) {
    auto k = s.texels.kind[i];
    return k == atlas::TexelKind::Inside || k == atlas::TexelKind::Border;
}

/// ρ from (2) on observed texels, at most rho_max (clamped by raising E_i, which is updated); the
/// rest inpainted.
void albedo_from(ShapeData& s, float rho_max) {
    const int n = s.texels.size;
    s.albedo = image::Image(n, n, 3);
    std::vector<uint8_t> known(std::size_t(n) * n, 0);
    s.far_above_max = s.observed_texels = 0;
    for (std::size_t i = 0; i < known.size(); ++i) {
        if (!observed(s, i)) continue;
        int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
        Color L = s.observed.radiance.rgb(x, y), Ed = s.direct.rgb(x, y), Ei = s.indirect.rgb(x, y), rho;
        bool any = false, far = false;
        for (int c = 0; c < 3; ++c) {
            float E = Ed[c] + Ei[c];
            if (E > 0.0f) {
                rho[c] = kPiF * L[c] / E;
                any = true;
                if (rho[c] > kFarAboveMax * rho_max) far = true;
                if (rho[c] > rho_max) {  // raise this channel's E_i until ρ = rho_max
                    Ei[c] = std::max(0.0f, kPiF * L[c] / rho_max - Ed[c]);
                    rho[c] = rho_max;
                }
            } else {
                rho[c] = L[c] > 0.0f ? 1.0f : 0.0f;  // light but no irradiance: an estimate failed; cap
                if (L[c] > 0.0f) far = true;
            }
            rho[c] = std::clamp(rho[c], 0.0f, rho_max);
        }
        if (!any) {  // no light reaches it at all: a hole for the albedo
            if (far) ++s.observed_texels, ++s.far_above_max;  // …though the cameras saw light there
            continue;
        }
        ++s.observed_texels;
        if (far) ++s.far_above_max;
        s.indirect.set_rgb(x, y, Ei);
        s.albedo.set_rgb(x, y, rho);
        known[i] = 1;
    }
    // Where the whole solve would be slow (thousands of small charts), only the texels a lookup
    // reads are inpainted; the rest of the gutter gets its nearest values.
    const std::vector<uint8_t> needed = atlas::lookup_texels(s.texels);
    image::inpaint(s.albedo, known, 3.0, &needed);
    for (float& v : s.albedo.data()) v = std::clamp(v, 0.0f, rho_max);
}

/// Relative error of the rendered radiance ρ/π (E_d + E_i) against the observed one.
struct ErrorFigures {
    double mean = 0, max = 0;
};

ErrorFigures error_map(ShapeData& s, const std::vector<uint8_t>* excluded) {
    const int n = s.texels.size;
    s.error = image::Image(n, n, 3);
    double sum = 0, mx = 0;
    std::size_t count = 0;
    for (std::size_t i = 0; i < s.observed.state.size(); ++i) {
        if (!observed(s, i)) continue;
        int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
        Color L = s.observed.radiance.rgb(x, y);
        Color R = s.albedo.rgb(x, y) * (s.direct.rgb(x, y) + s.indirect.rgb(x, y)) * kInvPiF;
        Color e;
        for (int c = 0; c < 3; ++c) e[c] = L[c] > 0 ? (L[c] - R[c]) / L[c] : 0.0f;
        s.error.set_rgb(x, y, e);
        if (excluded && (*excluded)[i]) continue;
        float yl = image::luminance(L);
        if (!(yl > 0)) continue;
        double rel = std::abs(double(yl - image::luminance(R))) / yl;
        sum += rel;
        mx = std::max(mx, rel);
        ++count;
    }
    return {count ? sum / double(count) : 0.0, mx};
}

double albedo_change(const std::vector<image::Image>& before, const std::vector<ShapeData>& shapes) {
    double sum = 0;
    std::size_t count = 0;
    for (std::size_t k = 0; k < shapes.size(); ++k) {
        const ShapeData& s = shapes[k];
        if (!s.solved || before[k].empty()) continue;
        for (std::size_t i = 0; i < s.observed.state.size(); ++i) {
            if (!on_surface(s, i)) continue;
            int x = int(i % std::size_t(s.texels.size)), y = int(i / std::size_t(s.texels.size));
            sum += std::abs(image::luminance(s.albedo.rgb(x, y)) - image::luminance(before[k].rgb(x, y)));
            ++count;
        }
    }
    return count ? sum / double(count) : 0.0;
}

/// The paper's first guess (step 6): E_i = share · E_d; where E_d = 0, share · the scene's mean.
void first_guess(std::vector<ShapeData>& shapes, double share) {
    Vec3d sum{0, 0, 0};
    std::size_t count = 0;
    for (auto& s : shapes) {
        if (!s.solved) continue;
        for (std::size_t i = 0; i < s.observed.state.size(); ++i)
            if (observed(s, i)) {
                sum += Vec3d(s.direct.rgb(int(i % std::size_t(s.texels.size)), int(i / std::size_t(s.texels.size))));
                ++count;
            }
    }
    Color mean = count ? Color(sum / double(count)) : Color{0.0f};
    for (auto& s : shapes) {
        if (!s.solved) continue;
        const int n = s.texels.size;
        s.indirect = image::Image(n, n, 3);
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                Color ed = s.direct.rgb(x, y);
                s.indirect.set_rgb(x, y, (max_component(ed) > 0.0f ? ed : mean) * float(share));
            }
    }
}

/// Radiance of the current model on the surface: what the cameras saw where they saw it (there
/// ρ/π (E_d + E_i) equals it by construction of ρ), ρ/π (E_d + E_i) on the texels they did not
/// see; dilated into the gutters for bilinear lookups.
image::Image model_radiance(const ShapeData& s) {
    const int n = s.texels.size;
    image::Image m(n, n, 3);
    std::vector<uint8_t> known(std::size_t(n) * n, 0);
    for (std::size_t i = 0; i < known.size(); ++i) {
        if (!on_surface(s, i)) continue;
        int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
        m.set_rgb(x, y, observed(s, i) ? s.observed.radiance.rgb(x, y)
                                        : s.albedo.rgb(x, y) * (s.direct.rgb(x, y) + s.indirect.rgb(x, y)) * kInvPiF);
        known[i] = 1;
    }
    const std::vector<uint8_t> needed = atlas::lookup_texels(s.texels);
    image::inpaint(m, known, 3.0, &needed);
    return m;
}

light::RadianceField field_of(const std::vector<ShapeData>& shapes, const std::vector<const image::Image*>& maps,
                              std::size_t mesh_count) {
    light::RadianceField f;
    f.radiance.assign(mesh_count, nullptr);
    f.atlases.assign(mesh_count, nullptr);
    for (std::size_t k = 0; k < shapes.size(); ++k) {
        f.radiance[shapes[k].shape] = maps[k];
        f.atlases[shapes[k].shape] = &shapes[k].atlas;
    }
    return f;
}

/// Per shape (index into `shapes`), the smoothing's gain: a property of the texel map and σ
/// alone, so made once for all of a solve's gathers.
using Gains = std::vector<std::vector<float>>;

uint64_t gather_all(const scene::Scene& scene, const trace::Tracer& tracer, std::vector<ShapeData>& shapes,
                    const light::RadianceField& field, const SolveOptions& o, int round, Gains& gains, bool add = false) {
    uint64_t rays = 0;
    gains.resize(shapes.size());
    for (std::size_t k = 0; k < shapes.size(); ++k) {
        ShapeData& s = shapes[k];
        if (!s.solved) continue;
        light::SamplingOptions so = o.gather_sampling;
        so.seed = mix64(o.seed ^ (uint64_t(round) << 32) ^ 0x51ed2701u);
        // The second pass's difference is zero in most directions: one point per replicate to
        // start (the counts come from the neighbours' pilots), more only where it varies.
        if (add) so.batch = so.min_samples = std::min(so.min_samples, o.unseen_min_samples);
        if (s.target_noise > 0.0) so.target_noise = float(s.target_noise);
        light::EstimatorStats st;
        // The noise scale: E_d, or π L_obs where more (a lower bound of E_d + E_i since ρ ≤ 1).
        image::Image ref = s.direct;
        for (std::size_t i = 0; i < ref.data().size(); ++i) ref.data()[i] = std::max(ref.data()[i], kPiF * s.observed.radiance.data()[i]);
        // Smoothing (the gather solver only, see SolveOptions::indirect_smoothing): each texel
        // needs `gain` times less precision before it.
        const float sigma = o.solver == Solver::Gather ? o.indirect_smoothing : 0.0f;
        if (gains[k].size() != s.texels.kind.size()) gains[k] = light::smoothing_gain(s.texels, sigma);
        std::vector<float> gain = gains[k], reach;
        // Unobserved texels (inpainted albedo) need less: their E_i also enters their observed
        // neighbours' smoothing, hence a milder factor than E_d's.
        for (std::size_t i = 0; i < gain.size(); ++i)
            if (!observed(s, i)) gain[i] *= kUnobservedGatherNoise;
        ProgressScope scope("gather " + scene.meshes[s.shape].id, "rows");
        image::Image raw = light::gather_indirect(scene, tracer, field, s.shape, s.texels, so, &ref, &st, &gain, &reach);
        // E_i bends where other surfaces are close: there the kernel narrows to a share κ of the
        // harmonic mean distance R to the gather's hits.
        for (float& r : reach) r *= float(o.smoothing_reach);
        image::Image smooth = light::smooth_on_surface(raw, s.texels, sigma, &reach, add);
        if (add && s.indirect.width() == smooth.width() && s.indirect.height() == smooth.height())
            for (std::size_t i = 0; i < smooth.data().size(); ++i) s.indirect.data()[i] = std::max(0.0f, s.indirect.data()[i] + smooth.data()[i]);
        else
            s.indirect = std::move(smooth);
        rays += st.rays;
        log::debug("gather {}: {} texels, {:.0f} rays/texel, {} capped, {:.2f} s", scene.meshes[s.shape].id, st.texels,
                   st.texels ? double(st.rays) / double(st.texels) : 0.0, st.capped, st.seconds);
    }
    return rays;
}

/// Light-traced E_i with the current albedo (emitter shapes absorb: their reflectance is not known).
uint64_t trace_all(const scene::Scene& scene, const trace::Tracer& tracer, std::vector<ShapeData>& shapes, const SolveOptions& o,
                   int round) {
    std::vector<light::TexelTarget> targets(scene.meshes.size());
    for (auto& s : shapes)
        if (s.solved) targets[s.shape] = {&s.atlas, &s.texels, &s.albedo};
    light::LightTracerOptions lo;
    lo.photons = o.photons;
    lo.seed = mix64(o.seed ^ (uint64_t(round) << 32) ^ 0x7ace7ace);
    ProgressScope scope("light tracing", "batches");
    light::LightTracerResult r = light::trace_light(scene, tracer, targets, lo);
    for (auto& s : shapes)
        if (s.solved) s.indirect = r.indirect[s.shape];
    log::debug("light tracing: {} photons, {} rays, {:.2f} s", r.photons, r.rays, r.seconds);
    return r.rays;
}

/// Typical relative standard error of the observed radiance: the median over the texels seen by
/// at least 3 cameras of sqrt(var / (n − 1)) / L (luminance-weighted). 0 when no texel qualifies.
double observation_noise(const ShapeData& s) {
    std::vector<float> rel;
    const int n = s.texels.size;
    if (s.observed.count.empty() || s.observed.variance.empty()) return 0.0;
    for (std::size_t i = 0; i < s.observed.state.size(); ++i) {
        if (!observed(s, i)) continue;
        int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
        float cnt = s.observed.count.at(x, y, 0);
        if (cnt < 3.0f) continue;
        float L = image::luminance(s.observed.radiance.rgb(x, y));
        float var = image::luminance(s.observed.variance.rgb(x, y));
        if (L > 0.0f && var >= 0.0f) rel.push_back(std::sqrt(var / (cnt - 1.0f)) / L);
    }
    if (rel.empty()) return 0.0;
    std::nth_element(rel.begin(), rel.begin() + std::ptrdiff_t(rel.size() / 2), rel.end());
    return double(rel[rel.size() / 2]);
}

/// Quartile fences over the error of observed texels (luminance): true = outlier.
std::vector<uint8_t> fences(const ShapeData& s, const std::vector<float>& err) {
    std::vector<float> v;
    for (std::size_t i = 0; i < err.size(); ++i)
        if (observed(s, i)) v.push_back(err[i]);
    std::vector<uint8_t> out(err.size(), 0);
    if (v.size() < 8) return out;
    std::sort(v.begin(), v.end());
    float q1 = v[v.size() / 4], q3 = v[v.size() * 3 / 4], iqr = q3 - q1;
    float lo = q1 - 1.5f * iqr, hi = q3 + 1.5f * iqr;
    for (std::size_t i = 0; i < err.size(); ++i) out[i] = observed(s, i) && (err[i] < lo || err[i] > hi);
    return out;
}

}  // namespace

SolveReport solve(const scene::Scene& scene, const trace::Tracer& tracer, std::vector<ShapeData>& shapes, const SolveOptions& o,
                  const std::function<void(const IterationStats&)>& observer) {
    SolveReport rep;
    if (!(o.albedo_max > 0.0f) || !std::isfinite(o.albedo_max))
        throw Error(ErrorKind::Usage, fmt::format("--albedo-max must be a positive number, got {}", o.albedo_max));
    auto t_start = Clock::now();
    light::EmitterSampler lights(scene);
    for (auto& s : shapes) {
        if (!s.solved) continue;
        s.observation_noise = observation_noise(s);
        s.target_noise = o.direct_sampling.target_noise;
        if (o.noise_budget > 0.0)
            s.target_noise = std::clamp(o.noise_budget * s.observation_noise, double(o.direct_sampling.target_noise),
                                        std::max(double(o.max_target_noise), double(o.direct_sampling.target_noise)));
        if (s.observation_noise > 0.0)
            log::info("{}: observed radiance noise {:.2f} % per texel (median) -> irradiance sampled to {:.2f} %",
                      scene.meshes[s.shape].id, 100.0 * s.observation_noise, 100.0 * s.target_noise);
        else
            log::info("{}: observed radiance noise unknown (no texel seen by 3 cameras) -> irradiance sampled to {:.2f} %",
                      scene.meshes[s.shape].id, 100.0 * s.target_noise);
    }
    for (auto& s : shapes) {
        if (!s.solved) continue;
        light::SamplingOptions so = o.direct_sampling;
        so.seed = mix64(o.seed ^ 0xd1ec7);
        so.target_noise = float(s.target_noise);
        light::EstimatorStats st;
        // π L_obs ≤ E_d + E_i (ρ ≤ 1): the scale E_d's noise is measured against.
        image::Image floor = s.observed.radiance;
        for (float& v : floor.data()) v *= kPiF;
        // Where no camera saw the surface the albedo is inpainted, not solved: E_d there only feeds
        // the exported maps and the fixed-point model, and needs far less precision.
        std::vector<float> scale(s.texels.kind.size(), 1.0f);
        for (std::size_t i = 0; i < scale.size(); ++i)
            if (!observed(s, i)) scale[i] = kUnobservedNoise;
        ProgressScope scope("E_d " + scene.meshes[s.shape].id, "rows");
        s.direct = light::direct_irradiance(scene, tracer, lights, s.shape, s.texels, so, &st, &floor, &scale);
        rep.direct_rays += st.rays;
        log::debug("E_d {}: {} texels, {:.0f} samples/texel, {} capped, {:.2f} s", scene.meshes[s.shape].id, st.texels,
                   st.texels ? double(st.samples) / double(st.texels) : 0.0, st.capped, st.seconds);
    }
    rep.direct_seconds = since(t_start);
    auto t_solve = Clock::now();
    Gains gains;
    auto emit = [&](IterationStats it) {
        rep.iterations.push_back(it);
        rep.rays += it.rays;
        if (observer) observer(it);
    };

    if (o.solver == Solver::Gather) {
        auto t0 = Clock::now();
        std::vector<const image::Image*> maps;
        for (auto& s : shapes) maps.push_back(&s.observed.radiance);
        IterationStats it;
        it.rays = gather_all(scene, tracer, shapes, field_of(shapes, maps, scene.meshes.size()), o, 0, gains);
        // E_i as gathered (albedo_from raises it where ρ would pass albedo_max): the second pass adds to it.
        std::vector<image::Image> gathered;
        for (auto& s : shapes) gathered.push_back(s.solved ? s.indirect : image::Image());
        auto finish = [&](IterationStats& stats) {
            ErrorFigures ef;
            for (auto& s : shapes) {
                if (!s.solved) continue;
                albedo_from(s, o.albedo_max);
                ErrorFigures e = error_map(s, nullptr);
                ef.mean = std::max(ef.mean, e.mean);
                ef.max = std::max(ef.max, e.max);
            }
            stats.mean_rel_error = ef.mean;
            stats.max_rel_error = ef.max;
        };
        finish(it);
        it.seconds = since(t0);
        emit(it);
        // Second pass: the unseen texels' modelled radiance minus the inpainted one (zero where
        // a camera saw; emitters keep theirs: what they emit is known, not modelled).
        if (o.model_unseen) {
            auto t1 = Clock::now();
            std::vector<image::Image> deltas(shapes.size());
            std::vector<const image::Image*> dmaps(shapes.size(), nullptr);
            double unseen = 0.0, seen = 0.0;  // Σ |ΔL| over unseen texels, Σ L over seen ones (luminance)
            for (std::size_t j = 0; j < shapes.size(); ++j) {
                ShapeData& s = shapes[j];
                if (!s.solved || scene.meshes[s.shape].emitter >= 0) continue;
                deltas[j] = model_radiance(s);
                auto& d = deltas[j].data();
                const auto& l = s.observed.radiance.data();
                for (std::size_t i = 0; i < d.size(); ++i) d[i] -= l[i];
                for (std::size_t i = 0; i < s.observed.state.size(); ++i) {
                    if (!on_surface(s, i)) continue;
                    const int x = int(i % std::size_t(s.texels.size)), y = int(i / std::size_t(s.texels.size));
                    if (observed(s, i)) seen += double(image::luminance(s.observed.radiance.rgb(x, y)));
                    else unseen += std::abs(double(image::luminance(deltas[j].rgb(x, y))));
                }
                dmaps[j] = &deltas[j];
            }
            if (unseen > 0.0) {
                for (std::size_t j = 0; j < shapes.size(); ++j)
                    if (shapes[j].solved) shapes[j].indirect = gathered[j];
                IterationStats it2;
                it2.iteration = 1;
                it2.rays = gather_all(scene, tracer, shapes, field_of(shapes, dmaps, scene.meshes.size()), o, 1, gains, true);
                std::vector<image::Image> before;
                for (auto& s : shapes) before.push_back(s.solved ? s.albedo : image::Image());
                finish(it2);
                it2.rho_change = albedo_change(before, shapes);
                it2.seconds = since(t1);
                log::info("unseen surfaces: modelled radiance differs from the inpainted by {:.2f} % of the seen radiance "
                          "(per texel, summed); second gather {:.2f} s, albedo change {:.5f}",
                          seen > 0.0 ? 100.0 * unseen / seen : 0.0, it2.seconds, it2.rho_change);
                emit(it2);
            }
        }
    } else {
        // First guess (METHOD steps 6-7), then iterations.
        first_guess(shapes, o.first_guess_share);
        for (auto& s : shapes)
            if (s.solved) albedo_from(s, o.albedo_max);
        for (int k = 0; k < o.iterations; ++k) {
            auto t0 = Clock::now();
            std::vector<image::Image> before;
            for (auto& s : shapes) before.push_back(s.solved ? s.albedo : image::Image());
            IterationStats it;
            it.iteration = k + 1;
            ErrorFigures ef;
            if (o.solver == Solver::FixedPoint) {
                if (o.fixed_point_source == IndirectSource::LightTrace) {
                    it.rays = trace_all(scene, tracer, shapes, o, k);
                } else {
                    std::vector<image::Image> models(shapes.size());
                    std::vector<const image::Image*> maps;
                    for (std::size_t j = 0; j < shapes.size(); ++j) {
                        if (shapes[j].solved) models[j] = model_radiance(shapes[j]);
                        maps.push_back(shapes[j].solved ? &models[j] : &shapes[j].observed.radiance);
                    }
                    it.rays = gather_all(scene, tracer, shapes, field_of(shapes, maps, scene.meshes.size()), o, k, gains);
                }
                for (auto& s : shapes) {
                    if (!s.solved) continue;
                    // Error of the model with the old albedo and the new E_i: how settled E_i is.
                    ErrorFigures e = error_map(s, nullptr);
                    ef.mean = std::max(ef.mean, e.mean);
                    ef.max = std::max(ef.max, e.max);
                    albedo_from(s, o.albedo_max);
                }
            } else {
                // The paper: light tracing with ρ_k, error map, quartile fences, E_i correction.
                it.rays = trace_all(scene, tracer, shapes, o, k);
                const double alpha = o.alpha0 / (1.0 + k);
                for (auto& s : shapes) {
                    if (!s.solved) continue;
                    const int n = s.texels.size;
                    std::vector<float> err_y(s.observed.state.size(), 0.0f);
                    image::Image err(n, n, 3);
                    for (std::size_t i = 0; i < err_y.size(); ++i) {
                        if (!observed(s, i)) continue;
                        int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
                        Color L = s.observed.radiance.rgb(x, y);
                        Color R = s.albedo.rgb(x, y) * (s.direct.rgb(x, y) + s.indirect.rgb(x, y)) * kInvPiF;
                        err.set_rgb(x, y, L - R);
                        err_y[i] = image::luminance(L - R);
                    }
                    std::vector<uint8_t> out = o.outlier_fences ? fences(s, err_y) : std::vector<uint8_t>(err_y.size(), 0);
                    ErrorFigures e = error_map(s, &out);
                    ef.mean = std::max(ef.mean, e.mean);
                    ef.max = std::max(ef.max, e.max);
                    for (std::size_t i = 0; i < err_y.size(); ++i) {
                        if (!observed(s, i) || out[i]) continue;
                        int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
                        Color ei = s.indirect.rgb(x, y) + s.albedo.rgb(x, y) * err.rgb(x, y) * float(alpha * (1.0 / kPi));
                        s.indirect.set_rgb(x, y, vmax(ei, Color{0.0f}));
                    }
                    albedo_from(s, o.albedo_max);
                }
            }
            it.mean_rel_error = ef.mean;
            it.max_rel_error = ef.max;
            it.rho_change = albedo_change(before, shapes);
            it.seconds = since(t0);
            emit(it);
            double measure = o.solver == Solver::Paper ? it.max_rel_error : it.rho_change;
            if (measure < o.tolerance) break;
        }
        for (auto& s : shapes)
            if (s.solved) error_map(s, nullptr);
    }
    rep.solve_seconds = since(t_solve);
    return rep;
}

}  // namespace delight::solve
