#pragma once
/// Emission sampling for the light tracer: an emitter chosen in proportion to its power, then a
/// point and a direction on it. Internal to the light module.
#include <cstdint>
#include <vector>

#include "delight/core/math.h"
#include "delight/core/random.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"

namespace delight::light {

/// The scene's emitters as photon sources.
class PhotonEmitter {
public:
    explicit PhotonEmitter(const scene::Scene& scene);

    /// True when nothing emits.
    bool empty() const { return m_sources.empty(); }
    /// An area source's photon before its direction: the point on the emitter, its unit normal
    /// and the two uniform numbers of the cosine-distributed direction about it (the light
    /// tracer makes the directions and offset origins eight at a time, as for its bounces).
    struct AreaStart {
        Vec3f p, n;
        float u1 = 0.5f, u2 = 0.5f;
    };
    /// Draws one photon (a fixed count of random numbers per emitter type): its weight always
    /// (power / (selection pdf · position-direction pdf), per channel: the photon's flux × N);
    /// for an area source (returns true) its start in `area`, else its whole first ray in `ray`
    /// (unit direction, origin already offset off the emitting surface).
    bool sample(Pcg32& rng, AreaStart& area, trace::TRay& ray, Color& weight) const;
    /// An upper bound of any component of a photon's weight (for the fixed-point scale).
    double max_weight() const { return m_max_weight; }
    /// Total emitted power, per channel.
    const Color& total_power() const { return m_total_power; }
    /// Number of sources (area emitters, point, spot lights, one environment).
    std::size_t size() const { return m_sources.size(); }
    /// Probability with which source i is chosen.
    double selection_pdf(std::size_t i) const { return m_sources[i].select_pdf; }

private:
    struct Triangle {
        Vec3f p0, e1, e2, n;  // vertex, edges, unit geometric normal
    };
    struct Source {
        scene::Emitter::Type type = scene::Emitter::Type::Area;
        Color power{0.f};         // emitted power (spot: numerical estimate)
        double select_pdf = 0.0;
        Color weight{0.f};        // power / select_pdf (spot: intensity · cone solid angle / select_pdf)
        const scene::Emitter* emitter = nullptr;  // spot: spot_factor, to_world
        Vec3f position;           // point, spot
        Vec3f direction;          // directional: of travel
        uint32_t first = 0, count = 0;  // area: range in m_triangles / m_tri_cdf
        float cos_cutoff = 1.0f;  // spot
    };
    std::vector<Source> m_sources;
    std::vector<double> m_cdf;       // over sources, normalised running sums
    std::vector<Triangle> m_triangles;
    std::vector<float> m_tri_cdf;    // per area source, normalised running sums of triangle areas
    Vec3f m_centre;                  // environment, directional: bounding sphere of the scene
    float m_radius = 0.0f;
    double m_max_weight = 0.0;
    Color m_total_power{0.f};
};

}  // namespace delight::light
