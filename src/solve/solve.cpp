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

/// A two-sided shape's texel map for the side each texel is not recovered on (its normals turned).
atlas::TexelMap other_side(const atlas::TexelMap& texels) {
    atlas::TexelMap other = texels;
    for (Vec3f& nrm : other.normal) nrm = -nrm;
    return other;
}

/// ρ from (2) on observed texels, at most rho_max (clamped by raising E_i, which is updated); the
/// rest inpainted. Texels whose ρ comes out far above rho_max (far_above_max: more light seen than
/// the lights can put there) are failed estimates, not surfaces brighter than white: where they
/// are a few (at most kFarShare of the observed texels: a texel in a deep shadow whose L and E are
/// both near zero and noisy, a texel in a hard shadow whose pixels also saw the lit side, a pixel
/// of a bright rim) they are filled from the texels around them like unseen ones; clamped to
/// rho_max they read as white (a floor of albedo 0.5 under a point light, Mitsuba's renders: bias
/// +2.9 % clamped, +0.8 % filled; under a spot light +3.7 %, +0.04 %). Where they are more, the
/// inputs disagree with the scene (recover warns) and they are clamped.
void albedo_from(ShapeData& s, float rho_max) {
    const int n = s.texels.size;
    s.albedo = image::Image(n, n, 3);
    std::vector<uint8_t> known(std::size_t(n) * n, 0), far_at(known.size(), 0);
    std::vector<Color> raised(known.size());  // E_i raised where ρ is clamped
    s.far_above_max = s.observed_texels = s.unlit_texels = 0;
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
            else ++s.unlit_texels;
            continue;
        }
        ++s.observed_texels;
        if (far) ++s.far_above_max, far_at[i] = 1;
        raised[i] = Ei;
        s.albedo.set_rgb(x, y, rho);
        known[i] = 1;
    }
    const bool fill_far = double(s.far_above_max) <= kFarShare * double(s.observed_texels);
    for (std::size_t i = 0; i < known.size(); ++i) {
        if (!known[i]) continue;
        if (far_at[i] && fill_far) {
            known[i] = 0;  // E_i stays as estimated: the model does not reproduce this texel's L
            continue;
        }
        s.indirect.set_rgb(int(i % std::size_t(n)), int(i / std::size_t(n)), raised[i]);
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

/// A map of a shape's atlas with value(i, x, y) on its surface texels, dilated into the gutters
/// for bilinear lookups.
template <class Value> image::Image surface_map(const ShapeData& s, Value&& value) {
    const int n = s.texels.size;
    image::Image m(n, n, 3);
    std::vector<uint8_t> known(std::size_t(n) * n, 0);
    for (std::size_t i = 0; i < known.size(); ++i) {
        if (!on_surface(s, i)) continue;
        const int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
        m.set_rgb(x, y, value(i, x, y));
        known[i] = 1;
    }
    const std::vector<uint8_t> needed = atlas::lookup_texels(s.texels);
    image::inpaint(m, known, 3.0, &needed);
    return m;
}

/// Radiance of the current model on the surface: what the cameras saw where they saw it (there
/// ρ/π (E_d + E_i) equals it by construction of ρ), ρ/π (E_d + E_i) on the texels they did not
/// see.
image::Image model_radiance(const ShapeData& s) {
    return surface_map(s, [&](std::size_t i, int x, int y) {
        return observed(s, i) ? s.observed.radiance.rgb(x, y)
                              : s.albedo.rgb(x, y) * (s.direct.rgb(x, y) + s.indirect.rgb(x, y)) * kInvPiF;
    });
}

/// ρ/π E on the surface of a shape (ρ, E maps of its atlas); Σ of its luminance over the surface
/// texels added to `sum`.
image::Image reflected(const ShapeData& s, const image::Image& albedo, const image::Image& E, double* sum) {
    return surface_map(s, [&](std::size_t, int x, int y) {
        const Color L = albedo.rgb(x, y) * E.rgb(x, y) * kInvPiF;
        *sum += double(image::luminance(L));
        return L;
    });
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
                    const light::RadianceField& field, const SolveOptions& o, int round, Gains& gains, bool add = false,
                    bool few = false) {
    uint64_t rays = 0;
    gains.resize(shapes.size());
    for (std::size_t k = 0; k < shapes.size(); ++k) {
        ShapeData& s = shapes[k];
        if (!s.solved) continue;
        light::SamplingOptions so = o.gather_sampling;
        so.seed = mix64(o.seed ^ (uint64_t(round) << 32) ^ 0x51ed2701u);
        // The second pass's difference is zero in most directions: one point per replicate to
        // start (the counts come from the neighbours' pilots), more only where it varies.
        if (add || few) so.batch = so.min_samples = std::min(so.min_samples, o.unseen_min_samples);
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
        // Differences (the second pass, the depth rounds) keep their sign through the smoothing.
        image::Image smooth = light::smooth_on_surface(raw, s.texels, sigma, &reach, add || few);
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
    // Images of paths of at most D segments: light reaching a texel by at most D − 1, i.e. at most
    // D − 2 bounces before it.
    if (o.max_depth >= 2) lo.max_bounces = o.max_depth - 2;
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

/// The gather solver's E_i for images of paths of at most D = max_depth segments. A texel's
/// observed radiance holds the light that reached it by at most D − 1 segments; the gather
/// reads that radiance at the surfaces a texel sees, one segment further, so E_i from the
/// images holds light of up to D segments, where the texel's own radiance has D − 1. With
/// Δ_1 = ρ/π E_d and Δ_k = ρ/π G(Δ_{k−1}) (the radiance of exactly k segments, G the gather),
/// E_i = G(F), F = L_obs − Δ_{D−1} where a camera saw and Δ_1 + … + Δ_{D−2} where none did
/// (there the second pass's model has every bounce), found as E_i from the images less the
/// gather of the difference between their field and F. ρ is found again, and the whole done again
/// with it until ρ settles (6 rounds at most; the third step stretched, see below). D = 2
/// (direct light only): E_i = 0. Where Δ_{D−1} is predicted below 5·10⁻⁴ of Δ_1 (from the decay
/// of the first step), nothing is changed: deep paths carry too little light to matter.
/// Emitters' own reflection is left as the images show it (their albedo is not known).
template <class Finish, class Emit>
void correct_depth(const scene::Scene& scene, const trace::Tracer& tracer, std::vector<ShapeData>& shapes,
                   const std::vector<image::Image>& e_images, const std::vector<image::Image>& e_fields, const SolveOptions& o,
                   Gains& gains, Finish&& finish, Emit&& emit) {
    const int D = o.max_depth;
    constexpr int kRounds = 6;
    constexpr double kNegligible = 5e-4;
    // E_i of the current round as computed (albedo_from raises s.indirect where ρ is clamped).
    std::vector<image::Image> e_cur = e_images;
    double change_before = 0.0, omega = 1.0;
    // Emitters reflect too, with the albedo the scene gives them (not solved; Mitsuba's default 0.5
    // where none): their E_d and ρ maps for the Δ (ρ and E_d of the others are theirs).
    std::vector<image::Image> em_albedo(shapes.size()), em_direct(shapes.size());
    if (D > 2) {
        light::EmitterSampler lights(scene);
        for (std::size_t j = 0; j < shapes.size(); ++j) {
            const ShapeData& s = shapes[j];
            const scene::Mesh& m = scene.meshes[s.shape];
            if (s.solved || m.emitter < 0 || s.texels.size <= 0) continue;
            const scene::Bsdf* b = m.bsdf >= 0 && std::size_t(m.bsdf) < scene.bsdfs.size() ? &scene.bsdfs[std::size_t(m.bsdf)] : nullptr;
            if (b && !b->is_diffuse()) continue;
            const scene::Texture tex = b ? b->reflectance : scene::Texture::constant(Color{0.5f});
            const int n = s.texels.size;
            em_albedo[j] = image::Image(n, n, 3);
            for (std::size_t i = 0; i < s.texels.kind.size(); ++i) {
                if (!on_surface(s, i) || s.texels.triangle[i] < 0) continue;
                const auto& t = m.triangles[std::size_t(s.texels.triangle[i])];
                const Vec2f bc = s.texels.bary[i];
                const Vec2f uv = m.uvs.empty() ? Vec2f{0.0f, 0.0f}
                                               : m.uvs[t[0]] * (1.0f - bc.x - bc.y) + m.uvs[t[1]] * bc.x + m.uvs[t[2]] * bc.y;
                em_albedo[j].set_rgb(int(i % std::size_t(n)), int(i / std::size_t(n)), vmax(tex.eval(uv), Color{0.0f}));
            }
            light::SamplingOptions so = o.direct_sampling;
            so.seed = mix64(o.seed ^ 0xd1ec7e);
            so.target_noise = std::max(so.target_noise, 0.01f);  // a small correction: 1 % will do
            em_direct[j] = light::direct_irradiance(scene, tracer, lights, s.shape, s.texels, so);
        }
    }
    auto reflects = [&](std::size_t j) { return (shapes[j].solved && scene.meshes[shapes[j].shape].emitter < 0) || !em_albedo[j].empty(); };
    auto albedo_of = [&](std::size_t j) -> const image::Image& { return em_albedo[j].empty() ? shapes[j].albedo : em_albedo[j]; };
    auto direct_of = [&](std::size_t j) -> const image::Image& { return em_direct[j].empty() ? shapes[j].direct : em_direct[j]; };
    for (int round = 0; round < kRounds; ++round) {
        auto t0 = Clock::now();
        IterationStats it;
        it.iteration = int(2 + round);
        std::vector<image::Image> before;
        for (auto& s : shapes) before.push_back(s.solved ? s.albedo : image::Image());
        if (D == 2) {
            for (auto& s : shapes)
                if (s.solved) s.indirect = image::Image(s.direct.width(), s.direct.height(), 3, 0.0f);
        } else {
            // Δ_1, then Δ_2 … Δ_{D−1}; `shorter` sums Δ_1 … Δ_{D−2}.
            std::vector<image::Image> delta(shapes.size()), shorter(shapes.size());
            double first = 0.0, last = 0.0;
            for (std::size_t j = 0; j < shapes.size(); ++j)
                if (reflects(j)) delta[j] = shorter[j] = reflected(shapes[j], albedo_of(j), direct_of(j), &first);
            last = first;
            // Fields of reflected light alone: no emission to take off.
            auto gather = [&](const std::vector<const image::Image*>& maps, int pass, bool few) {
                light::RadianceField f = field_of(shapes, maps, scene.meshes.size());
                f.minus_emission = false;
                it.rays += gather_all(scene, tracer, shapes, f, o, pass, gains, false, few);
            };
            bool negligible = false;
            for (int k = 2; k <= D - 1 && !negligible; ++k) {
                std::vector<const image::Image*> maps(shapes.size(), nullptr);
                for (std::size_t j = 0; j < shapes.size(); ++j)
                    if (!delta[j].empty()) maps[j] = &delta[j];
                const int pass = 100 + k;  // the same numbers every round: the changes are ρ's, not noise
                gather(maps, pass, true);  // G(Δ_{k−1}) into the solved shapes' s.indirect
                std::vector<image::Image> next(shapes.size());
                double sum = 0.0;
                for (std::size_t j = 0; j < shapes.size(); ++j) {
                    if (delta[j].empty()) continue;
                    if (shapes[j].solved) {
                        next[j] = reflected(shapes[j], albedo_of(j), shapes[j].indirect, &sum);
                    } else {  // an emitter: gather_all does not gather for it
                        light::RadianceField f = field_of(shapes, maps, scene.meshes.size());
                        f.minus_emission = false;
                        light::SamplingOptions so = o.gather_sampling;
                        so.seed = mix64(o.seed ^ (uint64_t(pass) << 32) ^ 0x51ed2701u ^ j);
                        so.batch = so.min_samples = std::min(so.min_samples, o.unseen_min_samples);
                        // Its E_d may be 0 (a luminaire facing away from the others): no noise scale to
                        // stop at, so a cap; what it reflects is a small part of anyone's light.
                        so.max_samples = std::min(so.max_samples, 64);
                        so.target_noise = std::max(so.target_noise, 0.01f);
                        light::EstimatorStats st;
                        const image::Image e = light::gather_indirect(scene, tracer, f, shapes[j].shape, shapes[j].texels, so, &em_direct[j], &st);
                        it.rays += st.rays;
                        next[j] = reflected(shapes[j], albedo_of(j), e, &sum);
                    }
                    if (k <= D - 2)
                        for (std::size_t i = 0; i < next[j].data().size(); ++i) shorter[j].data()[i] += next[j].data()[i];
                }
                delta = std::move(next);
                // Δ_{D−1} predicted from the decay of this step; decided once (later rounds refine ρ).
                const double ratio = last > 0.0 ? sum / last : 0.0;
                if (round == 0)
                    negligible = !(first > 0.0) || sum * std::pow(std::min(ratio, 1.0), double(D - 1 - k)) < kNegligible * first;
                last = sum;
            }
            if (negligible) {
                for (std::size_t j = 0; j < shapes.size(); ++j)
                    if (shapes[j].solved) shapes[j].indirect = e_images[j];
                log::info("max_depth {}: light of {} or more segments is below {:g} of the direct light here; E_i left as gathered",
                          D, D, kNegligible);
                finish(it);
                return;
            }
            // E_i = G(F), as E_i from the images less G(their field − F): a difference small
            // enough for the cheap sampling of the second pass. F is the observed radiance less
            // Δ_{D−1} where seen, Δ_1 … Δ_{D−2} where not; an emitter's, its observed map less its
            // Δ_{D−1} (the gather takes its emission off the observed map only).
            std::vector<image::Image> diff(shapes.size());
            std::vector<const image::Image*> maps(shapes.size(), nullptr);
            for (std::size_t j = 0; j < shapes.size(); ++j) {
                ShapeData& s = shapes[j];
                if (!reflects(j)) continue;
                if (!s.solved) {  // an emitter: the difference is its Δ_{D−1}, seen or not
                    diff[j] = delta[j];
                    maps[j] = &diff[j];
                    continue;
                }
                const image::Image& used = e_fields[j].empty() ? s.observed.radiance : e_fields[j];
                diff[j] = surface_map(s, [&](std::size_t i, int x, int y) {
                    const Color F = observed(s, i) ? vmax(s.observed.radiance.rgb(x, y) - delta[j].rgb(x, y), Color{0.0f})
                                                   : shorter[j].rgb(x, y);
                    return used.rgb(x, y) - F;
                });
                maps[j] = &diff[j];
            }
            gather(maps, 100, true);  // G(field − F) into s.indirect
            for (std::size_t j = 0; j < shapes.size(); ++j) {
                ShapeData& s = shapes[j];
                if (!s.solved) continue;
                auto& e = s.indirect.data();
                const auto& g = e_images[j].data();
                for (std::size_t i = 0; i < e.size(); ++i) e[i] = std::max(0.0f, g[i] - e[i]);
            }
            // The rounds converge linearly (ρ changed 0.055, 0.016, 0.006 on cbox at D = 3): the
            // step after the second round is stretched by 1 / (1 − q), q the ratio of the last two
            // changes (at most 2.5 times), which lands near the fixed point of such a sequence.
            for (std::size_t j = 0; j < shapes.size(); ++j) {
                ShapeData& s = shapes[j];
                if (!s.solved) continue;
                auto& e = s.indirect.data();
                auto& c = e_cur[j].data();
                for (std::size_t i = 0; i < e.size(); ++i) {
                    c[i] = std::max(0.0f, c[i] + float(omega) * (e[i] - c[i]));
                    e[i] = c[i];
                }
            }
        }
        finish(it);
        it.rho_change = albedo_change(before, shapes);
        it.seconds = since(t0);
        log::info("max_depth {}: E_i without the light of more than {} segments (round {}{}): {:.2f} s, albedo change {:.5f}", D,
                  D, round + 1, omega > 1.0 ? fmt::format(", step × {:.2f}", omega) : std::string(), it.seconds, it.rho_change);
        emit(it);
        if (D == 2 || it.rho_change < o.tolerance) return;
        if (round >= 1 && change_before > 0.0 && omega == 1.0) {
            const double q = it.rho_change / change_before;
            omega = q < 1.0 ? std::clamp(1.0 / (1.0 - q), 1.0, 2.5) : 1.0;
        } else if (omega > 1.0) {
            omega = 1.0;  // one stretched step, then plain rounds (a second could overshoot)
        }
        change_before = it.rho_change;
    }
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
        // A two-sided shape's other side: what it sends into the scene is ρ/π E there, not what
        // the cameras saw on the recovered side (the gather's second pass models it; its E_i is
        // gathered after the first pass). Sampled as coarsely as unseen texels' E_i needs.
        if (s.texels.sided && o.solver == Solver::Gather && o.model_unseen) {
            const atlas::TexelMap other = other_side(s.texels);
            std::vector<float> coarse(scale.size(), kUnobservedGatherNoise);
            light::EstimatorStats st2;
            ProgressScope scope2("E_d " + scene.meshes[s.shape].id + " (other side)", "rows");
            s.direct_other = light::direct_irradiance(scene, tracer, lights, s.shape, other, so, &st2, nullptr, &coarse);
            rep.direct_rays += st2.rays;
            log::debug("E_d {} (other side): {} texels, {:.0f} samples/texel, {:.2f} s", scene.meshes[s.shape].id, st2.texels,
                       st2.texels ? double(st2.samples) / double(st2.texels) : 0.0, st2.seconds);
        }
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
        const light::RadianceField observed_field = field_of(shapes, maps, scene.meshes.size());
        it.rays = gather_all(scene, tracer, shapes, observed_field, o, 0, gains);
        // A two-sided shape's other side (see direct_other): its E_i, gathered from what the
        // cameras saw, as coarsely as unseen texels need; the second pass models that side's light.
        std::vector<image::Image> indirect_other(shapes.size());
        for (std::size_t j = 0; j < shapes.size(); ++j) {
            ShapeData& s = shapes[j];
            if (!s.solved || s.direct_other.empty()) continue;
            const atlas::TexelMap other = other_side(s.texels);
            light::SamplingOptions so = o.gather_sampling;
            so.seed = mix64(o.seed ^ 0x07e5de5ULL);
            if (s.target_noise > 0.0) so.target_noise = float(s.target_noise);
            std::vector<float> coarse(other.kind.size(), kUnobservedGatherNoise);
            light::EstimatorStats st;
            ProgressScope scope("gather " + scene.meshes[s.shape].id + " (other side)", "rows");
            const image::Image raw = light::gather_indirect(scene, tracer, observed_field, s.shape, other, so, &s.direct_other, &st, &coarse);
            indirect_other[j] = light::smooth_on_surface(raw, other, o.indirect_smoothing);
            it.rays += st.rays;
            log::debug("gather {} (other side): {} texels, {:.0f} rays/texel, {:.2f} s", scene.meshes[s.shape].id, st.texels,
                       st.texels ? double(st.rays) / double(st.texels) : 0.0, st.seconds);
        }
        // E_i as gathered (albedo_from raises it where ρ would pass albedo_max): the second pass adds to it.
        std::vector<image::Image> gathered;
        for (auto& s : shapes) gathered.push_back(s.solved ? s.indirect : image::Image());
        std::vector<image::Image> e_images = gathered;  // E_i from the images' radiance, both passes
        std::vector<image::Image> e_fields(shapes.size());  // …gathered from: the model where unseen (empty: the observed map)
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
            std::vector<image::Image> deltas(shapes.size()), back_deltas(shapes.size());
            std::vector<const image::Image*> dmaps(shapes.size(), nullptr);
            double unseen = 0.0, seen = 0.0;  // Σ |ΔL| over unseen texels (and sides), Σ L over seen ones (luminance)
            for (std::size_t j = 0; j < shapes.size(); ++j) {
                ShapeData& s = shapes[j];
                if (!s.solved || scene.meshes[s.shape].emitter >= 0) continue;
                deltas[j] = model_radiance(s);
                e_fields[j] = deltas[j];
                auto& d = deltas[j].data();
                const auto& l = s.observed.radiance.data();
                for (std::size_t i = 0; i < d.size(); ++i) d[i] -= l[i];
                for (std::size_t i = 0; i < s.observed.state.size(); ++i) {
                    if (!on_surface(s, i)) continue;
                    const int x = int(i % std::size_t(s.texels.size)), y = int(i / std::size_t(s.texels.size));
                    if (observed(s, i)) seen += double(image::luminance(s.observed.radiance.rgb(x, y)));
                    else unseen += std::abs(double(image::luminance(deltas[j].rgb(x, y))));
                }
                if (!s.direct_other.empty()) {
                    // By geometric side: the recovered side's difference, and the other side's
                    // ρ/π (E_d + E_i) there less what the first pass read for it (the recovered side's map).
                    const scene::Mesh& mesh = scene.meshes[s.shape];
                    const image::Image other = surface_map(s, [&](std::size_t, int x, int y) {
                        return s.albedo.rgb(x, y) * (s.direct_other.rgb(x, y) + indirect_other[j].rgb(x, y)) * kInvPiF -
                               s.observed.radiance.rgb(x, y);
                    });
                    image::Image front = deltas[j];
                    back_deltas[j] = deltas[j];
                    for (std::size_t i = 0; i < s.observed.state.size(); ++i) {
                        if (!on_surface(s, i)) continue;
                        const int x = int(i % std::size_t(s.texels.size)), y = int(i / std::size_t(s.texels.size));
                        unseen += std::abs(double(image::luminance(other.rgb(x, y))));
                        const bool recovered_on_front = dot(s.texels.normal[i], mesh.face_normal(std::size_t(s.texels.triangle[i]))) >= 0.0f;
                        (recovered_on_front ? back_deltas[j] : front).set_rgb(x, y, other.rgb(x, y));
                    }
                    // Gutters: the side's own values carried out (what bilinear lookups at a chart's edge read).
                    const std::vector<uint8_t> needed = atlas::lookup_texels(s.texels);
                    std::vector<uint8_t> known(s.observed.state.size(), 0);
                    for (std::size_t i = 0; i < known.size(); ++i) known[i] = on_surface(s, i) ? 1 : 0;
                    image::inpaint(front, known, 3.0, &needed);
                    image::inpaint(back_deltas[j], known, 3.0, &needed);
                    deltas[j] = std::move(front);
                }
                dmaps[j] = &deltas[j];
            }
            if (unseen > 0.0) {
                for (std::size_t j = 0; j < shapes.size(); ++j)
                    if (shapes[j].solved) shapes[j].indirect = gathered[j];
                IterationStats it2;
                it2.iteration = 1;
                light::RadianceField dfield = field_of(shapes, dmaps, scene.meshes.size());
                dfield.back.assign(scene.meshes.size(), nullptr);
                for (std::size_t j = 0; j < shapes.size(); ++j)
                    if (!back_deltas[j].empty()) dfield.back[shapes[j].shape] = &back_deltas[j];
                it2.rays = gather_all(scene, tracer, shapes, dfield, o, 1, gains, true);
                for (std::size_t j = 0; j < shapes.size(); ++j)
                    if (shapes[j].solved) e_images[j] = shapes[j].indirect;
                std::vector<image::Image> before;
                for (auto& s : shapes) before.push_back(s.solved ? s.albedo : image::Image());
                finish(it2);
                it2.rho_change = albedo_change(before, shapes);
                it2.seconds = since(t1);
                log::info("unseen surfaces: modelled radiance differs from the inpainted by {:.2f} % of the seen radiance "
                          "(per texel, summed); second gather {:.2f} s, albedo change {:.5f}",
                          seen > 0.0 ? 100.0 * unseen / seen : 0.0, it2.seconds, it2.rho_change);
                emit(it2);
            } else {
                e_fields.assign(shapes.size(), image::Image());  // no second pass: the observed maps alone
            }
        }
        if (o.max_depth >= 2) correct_depth(scene, tracer, shapes, e_images, e_fields, o, gains, finish, emit);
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
