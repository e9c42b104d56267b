#pragma once
/// Forward rendering of diffuse scenes, matching Mitsuba 3's `path` integrator: camera rays
/// through the film with its reconstruction filter, next-event estimation, cosine-sampled
/// diffuse bounces, Russian roulette.
#include <cstdint>

#include "delight/image/image.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"

namespace delight::render {

/// Options of `render_view`.
struct RenderOptions {
    int spp = 0;           ///< samples per pixel (0: the sensor's sample_count)
    int max_depth = -2;    ///< Mitsuba's meaning (−1 unlimited, 1 emitters only, 2 direct only); −2: the scene's
    uint64_t seed = 0;     ///< same seed → same bytes at any thread count
    int rr_depth = 5;      ///< Russian roulette from this path depth on (Mitsuba's default)
    bool hide_emitters = false;  ///< emitters seen directly by the camera render black
};

/// A rendered view: the mean radiance per pixel and the variance of that mean.
struct RenderResult {
    image::Image mean;      ///< RGB
    image::Image variance;  ///< RGB, variance of the pixel estimate (sample variance / spp)
    uint64_t rays = 0;      ///< rays traced
    double seconds = 0.0;
};

/// Throws Input (at the sensor) when its film is too large for an image of delight's (2^31 floats).
void check_film_size(const scene::Sensor& sensor);

/// Renders sensor `sensor` of `scene`. The scene's BSDFs must be diffuse (throws Input otherwise).
RenderResult render_view(const scene::Scene& scene, const trace::Tracer& tracer, std::size_t sensor,
                         const RenderOptions& options = {});

}  // namespace delight::render
