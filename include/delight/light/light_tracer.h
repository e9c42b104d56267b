#pragma once
/// The paper's secondary illumination: light paths traced from the sources, with the current
/// albedo at every diffuse bounce; every hit deposits its flux in the texel it lands in.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "delight/image/image.h"
#include "delight/light/texel_targets.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"

namespace delight::light {

/// Options of `trace_light`.
struct LightTracerOptions {
    uint64_t photons = 100'000'000;  ///< light paths (the paper: 10⁸ per pass)
    uint64_t seed = 0;               ///< same seed → same result at any thread count
    int max_bounces = -1;            ///< diffuse bounces after emission (−1: until Russian roulette ends the path)
    int rr_bounces = 3;              ///< Russian roulette from this bounce on (0-based: 0 = from the first bounce)
    /// Trace each work item bounce by bounce in batches, each sorted by origin and direction and
    /// traced as Embree packets. The same estimator as one ray at a time, and the same bytes but
    /// where Embree's packet and single-ray kernels part on a ray that grazes an edge (cbox: 79
    /// of 12.4M rays took another path).
    bool wavefront = true;
    std::size_t memory_budget = std::size_t(2) << 30;  ///< bytes for per-thread accumulators; beyond, per-item deposit lists
    std::vector<trace::TRay>* record_rays = nullptr;   ///< benchmarks: when set, receives every ray traced (item order, each wave as made, before its sort)
};

/// Irradiance per texel (flux / texel area), the first hits apart from the later ones.
/// Where the wavefront path's time went, in seconds summed over the worker threads (a steady
/// clock read a few times a wave; zero on the one-by-one path): the photons' starts and first
/// rays, the sort of each wave, Embree, the hit loop (texel, deposit, albedo, roulette, hit
/// point) and the bounces' new rays with the paths' compaction.
struct LightTracerPhases {
    double start = 0.0, sort = 0.0, trace = 0.0, hits = 0.0, bounce = 0.0;
    double total() const { return start + sort + trace + hits + bounce; }
    LightTracerPhases& operator+=(const LightTracerPhases& o) {
        start += o.start, sort += o.sort, trace += o.trace, hits += o.hits, bounce += o.bounce;
        return *this;
    }
};

struct LightTracerResult {
    std::vector<image::Image> direct;    ///< per shape, RGB size × size (empty image where no target)
    std::vector<image::Image> indirect;  ///< per shape: after at least one diffuse bounce = E_i(ρ)
    uint64_t photons = 0, rays = 0;
    double seconds = 0.0;
    LightTracerPhases phases;  ///< the wavefront path's time by phase (profiling; bench_light prints it)
};

/// Traces `options.photons` light paths (emitters chosen in proportion to their power;
/// per-channel throughput × albedo at each bounce; Russian roulette). targets.size() must equal
/// scene.meshes.size().
LightTracerResult trace_light(const scene::Scene& scene, const trace::Tracer& tracer, const std::vector<TexelTarget>& targets,
                              const LightTracerOptions& options);

}  // namespace delight::light
