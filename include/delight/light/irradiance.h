#pragma once
/// Per-texel irradiance estimators: direct irradiance E_d from the known emitters (METHOD step 5)
/// and the hemisphere gather of indirect irradiance E_i from a radiance per shape (the observed
/// maps → one pass; the current model → fixed-point iteration).
#include <cstdint>
#include <vector>

#include "delight/image/image.h"
#include "delight/light/emitter_sampler.h"
#include "delight/light/texel_targets.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"

namespace delight::light {

/// Adaptive sample counts between min and max samples, aiming at a relative standard error of
/// `target_noise`: a pilot of min_samples per texel (8 Sobol replicates of min_samples / 8 points),
/// then the count its neighbours' pilots call for.
struct SamplingOptions {
    int batch = 64;  ///< the gather's pilot has at least this many samples (E_d: min_samples only)
    int min_samples = 128;
    int max_samples = 4096;
    float target_noise = 0.003f;  ///< relative standard error of the estimate (0.3 %)
    uint64_t seed = 0;
    /// Benchmarks (E_d only): when set, receives every active ray traced, each trace call's
    /// rays (one texel's, in the order traced) as one run, whose lengths go to record_runs.
    /// Texels in the order the threads finish them; recording costs time.
    std::vector<trace::TRay>* record_rays = nullptr;
    std::vector<uint32_t>* record_runs = nullptr;
};

/// Counters of one estimator run.
struct EstimatorStats {
    uint64_t rays = 0, samples = 0, texels = 0, capped = 0;  ///< capped: texels that hit max_samples
    /// E_d: samples answered by a ray shared with the texel's other samples of the same point or
    /// spot light (traced once a texel and pass, counted once in `rays`).
    uint64_t shared = 0;
    double seconds = 0.0;
};

/// E_d per texel (RGB, size × size) of shape `shape`: area, point and spot lights by next-event
/// estimation with shadow rays, the constant environment by cosine-weighted rays that escape.
/// Each texel takes a pilot (min_samples), then as many samples as make the standard error
/// target_noise × max(E_d, floor) by its neighbours' pilots (never its own: unbiased), at most
/// max_samples; floor (if given, luminance per texel) is a lower bound of the total irradiance,
/// e.g. π × the observed radiance (ρ ≤ 1): where indirect light dominates, E_d need not be
/// known as finely. Texels whose neighbours' pilots did not vary (fully lit, fully shadowed, by
/// the control variate exact) stop there.
/// noise_scale (if given, per texel) multiplies target_noise, e.g. > 1 where no camera saw the surface.
/// Lights that `EmitterSampler::unoccluded` integrates serve as a control variate (exact where
/// nothing is in the way); every estimator is a prefix of R scrambled Sobol replicates.
image::Image direct_irradiance(const scene::Scene& scene, const trace::Tracer& tracer, const EmitterSampler& lights,
                               std::size_t shape, const atlas::TexelMap& texels, const SamplingOptions& options,
                               EstimatorStats* stats = nullptr, const image::Image* floor = nullptr,
                               const std::vector<float>* noise_scale = nullptr);

/// Outgoing radiance of every shape, looked up at a ray hit; what the gather integrates.
struct RadianceField {
    /// Per shape: RGB radiance map (bilinear lookups in its atlas), null where the shape
    /// returns no light. Emitter shapes: the map holds the observed radiance, from which the
    /// known emission is subtracted.
    std::vector<const image::Image*> radiance;
    std::vector<const atlas::Atlas*> atlases;
    /// Per shape (optional; two-sided shapes): the map of its geometric back, where it sends
    /// other light than from its front; null (or absent): `radiance` serves both sides.
    std::vector<const image::Image*> back;
    /// The emitters' maps hold what the cameras saw, their emission included, which is taken off
    /// (E_d has it); false for fields of reflected light only (differences, single bounces).
    bool minus_emission = true;
};

/// E_i per texel = ∫ L(hit(p, ω)) cos θ dω over the hemisphere of the texel's normal, by
/// cosine-weighted low-discrepancy rays: π · mean of L at the hits. Hits on back faces of
/// one-sided surfaces and escaping rays give 0 (the environment is direct light). A pilot of
/// min_samples rays per texel first; then each texel gets the rays that its 5×5 neighbours'
/// pilots (itself left out) say make the standard error target_noise × noise_scale[texel] ×
/// (E_i + reference) — never decided from its own samples, so the estimate is unbiased at any
/// target. reference = E_d if given, noise_scale (if given) e.g. the `smoothing_gain` of a later
/// smoothing.
/// hit_distance (if given) receives per texel the harmonic mean distance to what the rays hit
/// (Ward's R: E_i changes by about d / R over a distance d; INFINITY where nothing was hit).
image::Image gather_indirect(const scene::Scene& scene, const trace::Tracer& tracer, const RadianceField& field,
                             std::size_t shape, const atlas::TexelMap& texels, const SamplingOptions& options,
                             const image::Image* reference = nullptr, EstimatorStats* stats = nullptr,
                             const std::vector<float>* noise_scale = nullptr, std::vector<float>* hit_distance = nullptr);

/// Smooths a quantity that varies slowly over the surface (E_i): per surface texel, the mean of
/// the surface texels around it (in the atlas, so within its chart or across a seam) weighted by
/// a Gaussian of `sigma_texels` texel sizes in world distance, cut at 3σ; neighbours whose normal
/// differs by more than ~25° do not count (creases keep their sides apart). The value kept is
/// that of a local linear fit (no first-order bias where the neighbourhood is one-sided).
/// max_sigma (world units, per texel) narrows the kernel, e.g. to a share of `hit_distance`
/// near other surfaces, where E_i bends. σ ≤ 0: unchanged. The fit is clamped at 0 (an
/// irradiance) unless `signed_values` (a correction that may be negative).
image::Image smooth_on_surface(const image::Image& values, const atlas::TexelMap& texels, float sigma_texels,
                               const std::vector<float>* max_sigma = nullptr, bool signed_values = false);

/// Per texel, by how much that smoothing divides the standard deviation of independent noise:
/// sqrt(effective number of texels averaged) = Σw / sqrt(Σw²) (1 where nothing is averaged).
std::vector<float> smoothing_gain(const atlas::TexelMap& texels, float sigma_texels);

/// Bilinear lookup of a texture-space map at barycentrics of a triangle (texel centres at
/// (i + 0.5) / size, clamped at the map's edges: the maps are dilated beyond the charts).
Color lookup_bilinear(const image::Image& map, const atlas::Atlas& atlas, uint32_t triangle, float b1, float b2);

}  // namespace delight::light
