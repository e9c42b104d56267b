#pragma once
/// Next-event estimation over a scene's emitters (area lights: a
/// triangle chosen by area, then a direction uniform in its solid angle; point and spot lights),
/// and the matching solid-angle pdf for BSDF-sampled hits on area lights (needed by MIS).
#include <array>
#include <cstdint>
#include <vector>

#include "delight/core/math.h"
#include "delight/core/simd.h"
#include "delight/scene/scene.h"

namespace delight::light {

/// One light sample seen from a reference point.
struct LightSample {
    Vec3f q;          ///< point on the light (its position for point / spot lights)
    Vec3f nq;         ///< geometric normal at q (area lights only)
    Vec3f wi;         ///< unit direction from the reference point towards q
    float dist = 0;   ///< distance from the reference point to q
    Color value{0.f}; ///< area: emitted radiance; point / spot: intensity × falloff / dist²
    float pdf = 0;    ///< area: solid-angle pdf × selection probability; delta: selection probability
    bool delta = false;  ///< point or spot light (no MIS, no surface at q)
    bool analytic = false;  ///< from a light that `unoccluded` integrates in closed form
};

/// Emitters that next-event estimation samples, with per-light precomputed data.
class EmitterSampler {

public:
    /// What `sample` needs about the small area lights as seen from one point (which triangle to
    /// choose and how to sample it), computed once by `prepare` for many samples from that point.
    struct Local {
        Vec3f p;
        std::vector<double> total;                 ///< per light: sum of its triangles' weights
        std::vector<double> weight, omega;         ///< per triangle of a small area light
        std::vector<std::array<float, 13>> sph;    ///< per such triangle: spherical sampling setup
        /// Per such triangle, what a sample needs in float: the running sum of the selection
        /// probabilities (to choose it), 1 / its own (to reuse u1), and the sample's pdf without
        /// the per-sample factor (spherical: selection / solid angle, complete; by area:
        /// selection / area, times d² / cos to come).
        std::vector<float> cum, inv_select, pdf;
        /// Per light: 1 when it is a small area light whose triangles are all sampled by area
        /// from p (`sample4` then takes all four lanes at once).
        std::vector<uint8_t> by_area;
        /// Per light: for a small area light, its triangles' cum[t − 1] (0 for the first),
        /// inv_select and pdf, triangle t in lane t (what `sample8` picks lane by lane).
        std::vector<std::array<simd::v8f, 3>> lanes;
        /// Per light: for a point or spot light, its sample from p (it depends on p alone, not
        /// on the sample's numbers), which `sample4` / `sample8` copy into every lane that
        /// chooses it.
        std::vector<LightSample> delta;
    };
    /// Four light samples as structure of arrays: lane l is one LightSample (wi, dist, pdf,
    /// value, and the delta / analytic flags as masks: −1 set, 0 not); pdf = 0: useless (its
    /// other fields unspecified). Not zeroed on construction: `sample4` sets every field.
    template <int N> struct SampleN {
        typename simd::Lanes<N>::f wx, wy, wz, dist, pdf, vr, vg, vb;
        typename simd::Lanes<N>::i delta, analytic;
        typename simd::Lanes<N>::i light;  ///< the light each lane chose (its index, 0 … size() − 1)
    };
    using Sample4 = SampleN<4>;
    using Sample8 = SampleN<8>;
    explicit EmitterSampler(const scene::Scene& scene);

    /// True when there is at least one light to sample.
    bool empty() const { return m_lights.empty(); }
    /// Number of lights `sample` chooses among (u0 is not needed when it is 1).
    std::size_t size() const { return m_lights.size(); }
    /// Samples a light and a point on it as seen from `p`; u0 chooses the light, (u1, u2) the point.
    /// pdf = 0 when the sample is useless (back of an area light, degenerate).
    LightSample sample(const Vec3f& p, float u0, float u1, float u2) const;
    /// The same from a prepared point: identical results, much less work per sample.
    void prepare(const Vec3f& p, Local& local) const;
    LightSample sample(const Local& local, float u0, float u1, float u2) const;
    /// Four samples at once from a prepared point: lane l equals sample(local, u0[l], u1[l],
    /// u2[l]) (its wi, dist, pdf, value and flags). The lanes are taken light by light: those
    /// that choose a small area light sampled by area from local.p together, in the same float
    /// arithmetic; those that choose a point or spot light get its sample from p, made once by
    /// `prepare`; the others one by one.
    void sample4(const Local& local, simd::v4f u0, simd::v4f u1, simd::v4f u2, Sample4& out) const;
    /// The same, eight lanes at once (lane l equals sample4's, and sample's).
    void sample8(const Local& local, simd::v8f u0, simd::v8f u1, simd::v8f u2, Sample8& out) const;
    /// The irradiance at local.p (receiver shading normal ns) from the lights whose samples are
    /// marked `analytic`, without occlusion, in closed form: the integral that
    /// value · max(0, ns·wi) / pdf estimates over those samples (as in Mitsuba 3, the shading
    /// normal alone decides the side; the geometric normal does not clip). Area lights of at
    /// most kAnalyticTriangles triangles by Lambert's polygon formula (each front-facing triangle
    /// clipped to the shading hemisphere), point and spot lights exactly. A control variate for
    /// E_d: where nothing is in the way, E_d is this number.
    Color unoccluded(const Local& local, const Vec3f& ns) const;
    static constexpr uint32_t kAnalyticTriangles = 64;
    /// Light index of mesh `shape` when it is a sampled area light, else −1.
    int light_of_mesh(uint32_t shape) const {
        return shape < m_mesh_light.size() ? m_mesh_light[shape] : -1;
    }
    /// Emitted radiance of area light `light` (front side only; the caller checks the side).
    const Color& radiance(int light) const { return m_lights[std::size_t(light)].radiance; }
    /// Solid-angle pdf (× selection probability) with which `sample` would pick point q with
    /// geometric normal nq on triangle `triangle` of area light `light`, seen from p.
    float pdf_area(int light, uint32_t triangle, const Vec3f& p, const Vec3f& q, const Vec3f& nq) const;
    /// Sum of the constant (environment) emitters' radiance.
    const Color& environment() const { return m_environment; }
    /// True when the scene has a constant emitter.
    bool has_environment() const { return m_has_environment; }
    /// True when `unoccluded` integrates every light `sample` draws from (each sample is marked
    /// `analytic`): where it is 0, every sample is worth 0 too.
    bool all_analytic() const { return m_all_analytic; }
    /// True when some light is a point or spot light (its samples from a point are all one ray).
    bool has_delta() const { return m_has_delta; }

private:
    template <int N>
    void sample_lanes(const Local& local, typename simd::Lanes<N>::f u0, typename simd::Lanes<N>::f u1,
                      typename simd::Lanes<N>::f u2, SampleN<N>& out) const;
    /// The lanes in `lanes` (bits) of sample_lanes that choose light k (other lanes: anything).
    template <int N>
    void light_lanes(const Local& local, std::size_t k, uint32_t lanes, typename simd::Lanes<N>::f u0,
                     typename simd::Lanes<N>::f u1, typename simd::Lanes<N>::f u2, SampleN<N>& out) const;
    struct Triangle {
        Vec3f p0, e1, e2, n;  // vertex, edges, unit geometric normal
        float area = 0;
        Vec3f centroid;
        float radius2 = 0;  // squared distance from the centroid to the farthest vertex
    };
    struct Light {
        scene::Emitter::Type type;
        Color radiance{0.f};    // area
        Color intensity{0.f};   // point, spot; directional: irradiance
        Vec3f position;         // point, spot
        Vec3f towards;          // directional: unit direction towards the light (−direction of travel)
        const scene::Emitter* emitter = nullptr;  // spot: for spot_factor and to_world
        Transform world_to_local;                 // spot
        uint32_t first = 0, count = 0;            // area: range in m_triangles / m_cdf
        uint32_t local = 0;                       // small area light: first entry in Local's per-triangle arrays
        float inv_area = 0;                       // area: 1 / total area
    };
    /// How triangle t is sampled from p: `weight` chooses among a small light's triangles (an
    /// estimate of the solid angle: area · cos / d² at the centroid, or the exact one close by;
    /// 0 when p is behind t); `omega` > 0 is t's exact solid angle when it is sampled uniformly
    /// in solid angle, 0 when it is sampled by area. A pure function of (t, p), so that `sample`
    /// and `pdf_area` agree.
    struct Strategy {
        double weight = 0.0, omega = 0.0;
    };
    static Strategy strategy(const Triangle& t, const Vec3d& p);
    /// The sample of point, spot or directional light `light` from p (it needs no random numbers).
    LightSample delta_sample(const Light& light, const Vec3f& p) const;
    /// Fills local's entries of light k (a small area light, or a point or spot light's sample)
    /// for local.p.
    void prepare_light(std::size_t k, Local& local) const;
    /// Sizes local's arrays for this sampler.
    void size_local(Local& local) const;
    /// Probability of choosing triangle i of `light` from p (weight_i: its strategy weight).
    double select_pdf(const Light& light, uint32_t i, const Vec3d& p, double weight_i) const;

    std::vector<Light> m_lights;
    std::vector<Triangle> m_triangles;
    /// Per light: for a small area light, its triangles' p0, e1, e2 and n (x, y, z each: 12
    /// vectors), triangle t in lane t.
    std::vector<std::array<simd::v8f, 12>> m_lanes;
    std::vector<float> m_cdf;        // per area light, normalised running sums (last = 1)
    std::vector<int> m_mesh_light;   // mesh index → light index or −1
    uint32_t m_local_triangles = 0;  // triangles of small area lights (Local's array sizes)
    float m_select_pdf = 0;          // uniform choice among lights
    Color m_environment{0.f};
    bool m_has_environment = false;
    bool m_all_analytic = true;
    bool m_has_delta = false;
    Vec3f m_centre{0.f};  ///< bounding sphere of the scene (directional lights: their shadow rays end beyond it)
    float m_radius = 0.f;
};

}  // namespace delight::light
