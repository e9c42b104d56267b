#pragma once
/// The albedo solvers (METHOD steps 6–8 and the project's gather): from the observed
/// radiance maps and the known lights to albedo textures ρ ∈ [0,1]³.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "delight/atlas/atlas.h"
#include "delight/bake/bake.h"
#include "delight/image/image.h"
#include "delight/light/irradiance.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"

namespace delight::solve {

/// Which solver.
enum class Solver {
    Paper,       ///< METHOD step 8 as written: light tracing with the current albedo, error-driven E_i correction
    Gather,      ///< E_i gathered from the observed radiance maps (and a second pass for the unseen: model_unseen)
    FixedPoint,  ///< iterate ρ with E_i gathered (or light-traced) from the current model
};
Solver parse_solver(const std::string& name);  ///< "paper" | "gather" | "fixed-point"; throws Usage
const char* solver_name(Solver s);

/// How fixed-point finds E_i from the current model.
enum class IndirectSource { Gather, LightTrace };

/// Options of `solve`; defaults as the issue and METHOD give them.
struct SolveOptions {
    Solver solver = Solver::Gather;
    int iterations = 5;              ///< paper, fixed-point: most iterations
    double tolerance = 1e-3;         ///< stop when the iteration's measure is below this
    uint64_t photons = 100'000'000;  ///< paper (and fixed-point with light tracing): light paths per pass
    uint64_t seed = 0;
    double alpha0 = 2.0;             ///< paper: step α_k = α₀ / (1 + k)
    double first_guess_share = 0.5;  ///< paper: E_i⁰ = share · E_d (share of the scene mean where E_d = 0)
    bool outlier_fences = true;      ///< paper: quartile fences exclude outliers from the correction
    IndirectSource fixed_point_source = IndirectSource::Gather;
    /// Irradiance error budget: E_d and E_i sampled until their relative standard error is below
    /// noise_budget × the observed radiance's own relative noise (the shape's median spread
    /// between cameras), within [sampling target_noise, max_target_noise]; 0: the fixed
    /// target_noise. Measured (bench/accuracy, gather, 5 datasets): 0.25 is 12–43 % faster than
    /// 0 for +0.03–0.05 points of mean albedo error, shape biases unchanged. (Before E_d and the
    /// gather chose their counts from the neighbours' pilots, their per-texel stopping made 0.25
    /// bias the blue ceiling's albedo by +3.56 %.)
    double noise_budget = 0.25;
    float max_target_noise = 0.01f;
    /// The gather solver smooths its E_i over the surface (local linear fit under a Gaussian, σ in
    /// texels; 0: not) — E_i varies slowly, so each texel needs fewer rays for the same noise.
    /// Measured on the closed-box test (σ = 5 % of a wall): gather bias −0.26 % → −0.06 %, mean
    /// |error| 1.94 % → 1.69 %. On datasets/cbox (8 views), with the gather's sample counts taken
    /// from the neighbours' pilots: σ 1.5 / 2 / 3 / 4 texels → 86 / 61 / 38 / 28 M gather rays,
    /// observed albedo error 3.142 / 3.144 / 3.140 / 3.135 %, shape biases within 0.03 % of each
    /// other; 3 is the fastest overall (the kernel's cost grows as σ²). Not applied in
    /// fixed-point: there it moved the (pre-existing) offset of that solver from +0.49 % to
    /// +0.75 %, not yet understood.
    float indirect_smoothing = 3.0f;
    /// Largest albedo written (per channel). 1 keeps every texel physically valid, but clamps the
    /// noise of bright surfaces from one side: on datasets/cbox the boxes' blue channel (true
    /// 0.9) has 3–5 % of its texels at 1 and is biased −0.7 … −0.9 % by it, the channels far
    /// from 1 by −0.1 %. A larger value (e.g. 2) leaves the estimate unbiased and noisier.
    float albedo_max = 1.0f;
    /// The gather solver's second pass: what no camera saw has no observed radiance, and the one
    /// pass reads it inpainted from what the cameras saw (the lit tops of objects spread over their
    /// unseen undersides). With this on, the radiance of the unseen texels is then modelled as
    /// ρ/π (E_d + E_i) (ρ inpainted, E computed there) and the difference from the inpainted one
    /// gathered in a second, cheap pass (it is zero wherever the cameras saw): E_i is linear in the
    /// radiance. Off: one pass.
    bool model_unseen = true;
    /// The second pass's least rays per texel (its pilot): its difference is zero in most
    /// directions. On datasets/cbox 8 instead of the first pass's 32: 14.8 M → 4.1 M rays,
    /// 2.2 → 1.2 s, the same albedo error (3.12 %).
    int unseen_min_samples = 8;
    /// The longest light path in the images, in segments from the camera (Mitsuba's max_depth of
    /// the integrator that rendered them; −1: unlimited, as a photograph). A finite depth D cuts
    /// light of more than D segments: the gather solver then removes from its E_i the light of
    /// exactly D segments that the images' radiance (one segment shorter at the surface seen)
    /// still brings (see `solve`); the light tracer stops paths after D − 2 bounces. 2: no E_i.
    int max_depth = -1;
    /// …with σ at most this share κ of the harmonic mean distance to the surfaces the gather hit
    /// (Ward's R: E_i bends near other surfaces).
    double smoothing_reach = 0.1;
    light::SamplingOptions direct_sampling{.batch = 32, .min_samples = 64, .max_samples = 1024, .target_noise = 0.003f};
    light::SamplingOptions gather_sampling{.batch = 32, .min_samples = 32, .max_samples = 1024, .target_noise = 0.003f};
};

/// One shape being solved (or, for emitters, only providing its observed radiance).
struct ShapeData {
    std::size_t shape = 0;            ///< index into Scene::meshes
    bool solved = true;               ///< false for emitter shapes
    atlas::Atlas atlas;
    atlas::TexelMap texels;
    bake::RadianceMap observed;       ///< filled and dilated
    image::Image direct, indirect;    ///< E_d, E_i (RGB)
    /// Two-sided shapes recovered by side (texels.sided): E_d on each texel's other side, whose
    /// light the gather's second pass models as ρ/π (E_d + E_i) there (empty otherwise).
    image::Image direct_other;
    image::Image albedo;              ///< ρ (RGB), holes filled, gutters dilated
    image::Image error;               ///< relative error of L_render against L_obs (RGB), observed texels
    double observation_noise = 0.0;   ///< typical relative standard error of the observed radiance (0: unknown)
    double target_noise = 0.0;        ///< relative noise the irradiance estimates were sampled to
    /// Observed texels whose albedo from (2) came out far above albedo_max (more than
    /// kFarAboveMax times it in some channel, or light seen where no irradiance arrives) and was
    /// clamped, or filled from its neighbours (kFarShare): more light in the images than the scene's
    /// lights can put there. Noise alone clamps texels just above the bound, not these.
    std::size_t far_above_max = 0;
    std::size_t observed_texels = 0;  ///< observed texels with some irradiance or radiance (the share's denominator)
    std::size_t unlit_texels = 0;     ///< observed texels that neither receive light (E_d + E_i = 0) nor show any: albedo unknown
};

/// How far above albedo_max a texel's albedo must come out to count in far_above_max.
constexpr float kFarAboveMax = 1.5f;
/// At most this share of a shape's observed texels far above albedo_max are taken for failed
/// estimates and filled from their neighbours; beyond it the inputs disagree with the scene
/// (recover warns) and they are clamped to albedo_max.
constexpr double kFarShare = 0.05;

/// Figures of one iteration (or of the one pass).
struct IterationStats {
    int iteration = 0;
    double mean_rel_error = 0.0;  ///< mean over observed texels of |L_obs − L_render| / L_obs (luminance)
    double max_rel_error = 0.0;   ///< its maximum (after the outlier fences)
    double rho_change = 0.0;      ///< mean |ρ_k − ρ_{k−1}| (luminance)
    double seconds = 0.0;
    uint64_t rays = 0;
};

/// What `solve` reports.
struct SolveReport {
    std::vector<IterationStats> iterations;
    double direct_seconds = 0.0, solve_seconds = 0.0;
    uint64_t direct_rays = 0, rays = 0;
};

/// Solves the albedo of every `solved` shape in place. `observer` (optional) sees each iteration.
SolveReport solve(const scene::Scene& scene, const trace::Tracer& tracer, std::vector<ShapeData>& shapes,
                  const SolveOptions& options, const std::function<void(const IterationStats&)>& observer = {});

}  // namespace delight::solve
