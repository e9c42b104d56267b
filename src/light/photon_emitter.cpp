#include "photon_emitter.h"

#include <algorithm>
#include <cmath>

namespace delight::light {

namespace {

using Type = scene::Emitter::Type;

inline float luminance(const Color& c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

/// Uniform direction on the unit sphere.
inline Vec3f uniform_sphere(float u1, float u2) {
    float z = 1.0f - 2.0f * u1, r = std::sqrt(std::max(0.0f, 1.0f - z * z)), phi = 2.0f * kPiF * u2;
    return {r * std::cos(phi), r * std::sin(phi), z};
}

/// Index i with cdf[i−1] ≤ u < cdf[i] in a normalised running sum.
template <class T> inline std::size_t pick(const T* cdf, std::size_t n, double u) {
    const T v = T(u);
    std::size_t i = 0;
    if (n <= 16) {
        // Few entries (an emitter's triangles, often two): the count of entries ≤ u, which is
        // upper_bound's answer on a sorted array, without its unpredictable branches.
        for (std::size_t k = 0; k < n; ++k) i += std::size_t(cdf[k] <= v);
    } else {
        i = std::size_t(std::upper_bound(cdf, cdf + n, v) - cdf);
    }
    return std::min(i, n - 1);
}

/// Spot sampling grid resolution (per axis, in cos θ and φ) for the power estimate: the falloff is
/// smooth in θ, so 64² midpoints are within 1e-3 of the integral; only the emitter choice uses it.
constexpr int kSpotGrid = 64;

}  // namespace

PhotonEmitter::PhotonEmitter(const scene::Scene& scene) {
    // Area emitters through their meshes (as EmitterSampler), so a source is exactly what the tracer can hit.
    for (const scene::Mesh& mesh : scene.meshes) {
        if (mesh.emitter < 0 || std::size_t(mesh.emitter) >= scene.emitters.size()) continue;
        const scene::Emitter& em = scene.emitters[std::size_t(mesh.emitter)];
        if (em.type != Type::Area || max_component(em.radiance) <= 0.0f) continue;
        Source s;
        s.type = Type::Area;
        s.first = uint32_t(m_triangles.size());
        double total = 0.0;
        std::vector<double> running;
        running.reserve(mesh.triangles.size());
        for (const auto& tri : mesh.triangles) {
            Vec3f p0 = mesh.positions[tri[0]], e1 = mesh.positions[tri[1]] - p0, e2 = mesh.positions[tri[2]] - p0;
            Vec3f c = cross(e1, e2);
            float len = length(c);
            const Vec3f n = len > 0.0f ? c / len : Vec3f{0.0f, 0.0f, 1.0f};
            m_triangles.push_back({p0, e1, e2, n});
            total += 0.5 * double(len);
            running.push_back(total);
        }
        if (!(total > 0.0)) {
            m_triangles.resize(s.first);
            continue;
        }
        s.count = uint32_t(mesh.triangles.size());
        for (double r : running) m_tri_cdf.push_back(float(r / total));
        m_tri_cdf.back() = 1.0f;
        s.power = em.radiance * float(kPi * total);  // Lambertian emitter: π L A
        s.emitter = &em;
        m_sources.push_back(s);
    }
    // The environment and directional lights send their photons from a disk across the
    // scene's bounding sphere.
    Color env{0.f};
    bool directional = false;
    for (const scene::Emitter& em : scene.emitters) {
        if (em.type == Type::Constant) env += em.radiance;
        directional |= em.type == Type::Directional && max_component(em.irradiance) > 0.0f;
    }
    if (max_component(env) > 0.0f || directional) {
        const Bounds3 b = scene.bounds();
        if (b.valid()) {
            m_centre = b.center();
            // A little larger than the bounding sphere, so the disk lies wholly outside the scene.
            m_radius = 0.5f * length(b.extent()) * 1.001f + 1e-4f;
        }
    }
    for (const scene::Emitter& em : scene.emitters) {
        if (em.type == Type::Directional) {
            // Parallel light: photons from a disk of the bounding sphere's radius across the
            // beam, upstream of the scene; flux E · πR².
            if (!(m_radius > 0.0f) || !(max_component(em.irradiance) > 0.0f)) continue;
            Source s;
            s.type = Type::Directional;
            s.emitter = &em;
            s.direction = Vec3f(em.direction);
            s.power = em.irradiance * float(kPi * double(m_radius) * double(m_radius));
            m_sources.push_back(s);
            continue;
        }
        if (em.type == Type::Point) {
            Source s;
            s.type = Type::Point;
            s.emitter = &em;
            s.position = Vec3f(em.position());
            s.power = em.intensity * float(4.0 * kPi);
            m_sources.push_back(s);
        } else if (em.type == Type::Spot) {
            Source s;
            s.type = Type::Spot;
            s.emitter = &em;
            s.position = Vec3f(em.position());
            // The same float cosine spot_factor compares with, so the sampled cone is its support.
            s.cos_cutoff = std::cos(float(deg_to_rad(em.cutoff_angle)));
            double omega = 2.0 * kPi * (1.0 - double(s.cos_cutoff));
            Vec3d mean{0.0}, peak{0.0};
            for (int i = 0; i < kSpotGrid; ++i)
                for (int j = 0; j < kSpotGrid; ++j) {
                    double z = 1.0 - (i + 0.5) / kSpotGrid * (1.0 - s.cos_cutoff), phi = 2.0 * kPi * (j + 0.5) / kSpotGrid;
                    double r = std::sqrt(std::max(0.0, 1.0 - z * z));
                    Vec3d f(em.spot_factor(Vec3d{r * std::cos(phi), r * std::sin(phi), z}));
                    mean += f / double(kSpotGrid * kSpotGrid);
                    peak = vmax(peak, f);
                }
            s.power = em.intensity * Color(mean * omega);
            // Kept for the weight bound: per-photon weight is I · factor · Ω / pdf.
            s.weight = em.intensity * Color(peak * omega);
            m_sources.push_back(s);
        }
    }
    if (max_component(env) > 0.0f) {
        if (m_radius > 0.0f) {
            Source s;
            s.type = Type::Constant;
            // Every direction: the flux through a disk of radius R facing it, L · πR² per steradian.
            s.power = env * float(4.0 * kPi * kPi * double(m_radius) * double(m_radius));
            m_sources.push_back(s);
        }
    }
    // Choose by luminance of power; a source too dim to matter is still chosen now and then
    // (floor), so that its light is never dropped altogether.
    std::vector<double> lum(m_sources.size());
    double total = 0.0;
    for (std::size_t i = 0; i < m_sources.size(); ++i) {
        lum[i] = std::max(double(luminance(m_sources[i].power)), 1e-12 * double(max_component(m_sources[i].power)));
        total += lum[i];
    }
    if (!(total > 0.0)) {
        m_sources.clear();
        return;
    }
    double run = 0.0;
    for (std::size_t i = 0; i < m_sources.size(); ++i) {
        Source& s = m_sources[i];
        s.select_pdf = lum[i] / total;
        run += lum[i];
        m_cdf.push_back(run / total);
        double w_peak;
        if (s.type == Type::Spot) {
            Color peak = s.weight;
            s.weight = s.emitter->intensity * float(2.0 * kPi * (1.0 - double(s.cos_cutoff)) / s.select_pdf);
            // A projected texture may peak between grid points: margin of 2 (deposits saturate anyway).
            w_peak = 2.0 * double(max_component(peak)) / s.select_pdf;
        } else {
            s.weight = Color(Vec3d(s.power) / s.select_pdf);
            w_peak = double(max_component(s.weight));
        }
        m_max_weight = std::max(m_max_weight, w_peak);
        m_total_power += s.power;
    }
    m_cdf.back() = 1.0;
}

bool PhotonEmitter::sample(Pcg32& rng, AreaStart& area, trace::TRay& ray, Color& weight) const {
    weight = Color{0.f};
    ray = trace::TRay{};
    if (m_sources.empty()) {
        ray.d = {0.f, 0.f, 1.f};
        return false;
    }
    const Source& s = m_sources[pick(m_cdf.data(), m_cdf.size(), rng.next_double())];
    float u1 = rng.next_float(), u2 = rng.next_float(), u3 = rng.next_float(), u4 = rng.next_float();
    weight = s.weight;
    switch (s.type) {
        case Type::Area: {
            // Triangle by area (u1 reused inside it, rescaled), point uniform, cosine direction on
            // the front side (made by the caller from u3, u4): together uniform in area ×
            // projected solid angle, pdf = cos / (π A).
            std::size_t k = pick(m_tri_cdf.data() + s.first, s.count, u1);
            float lo = k == 0 ? 0.0f : m_tri_cdf[s.first + k - 1], hi = m_tri_cdf[s.first + k];
            float v = hi > lo ? std::clamp((u1 - lo) / (hi - lo), 0.0f, 1.0f) : 0.5f;
            const Triangle& t = m_triangles[s.first + k];
            float su = std::sqrt(v), b1 = 1.0f - su, b2 = u2 * su;  // uniform on the triangle
            area.p = t.p0 + t.e1 * b1 + t.e2 * b2;
            area.n = t.n;
            area.u1 = u3;
            area.u2 = u4;
            return true;
        }
        case Type::Point: {
            ray.o = s.position;
            ray.d = uniform_sphere(u1, u2);
            break;
        }
        case Type::Spot: {
            // Uniform in the cone's solid angle; weighted by the falloff (× texture) there.
            double z = 1.0 - double(u1) * (1.0 - double(s.cos_cutoff));
            double r = std::sqrt(std::max(0.0, 1.0 - z * z)), phi = 2.0 * kPi * double(u2);
            Vec3d local{r * std::cos(phi), r * std::sin(phi), z};
            ray.o = s.position;
            ray.d = Vec3f(normalize(s.emitter->to_world.vector(local)));
            weight = s.weight * s.emitter->spot_factor(local);
            break;
        }
        case Type::Directional: {
            Frame f(s.direction);
            float r = m_radius * std::sqrt(u1), phi = 2.0f * kPiF * u2;
            ray.o = m_centre - s.direction * m_radius + f.s * (r * std::cos(phi)) + f.t * (r * std::sin(phi));
            ray.d = s.direction;
            break;
        }
        case Type::Constant: {
            // Direction of travel uniform on the sphere; origin uniform on a disk of the bounding
            // sphere's radius, facing it, upstream of the scene.
            Vec3f d = uniform_sphere(u1, u2);
            Frame f(d);
            float r = m_radius * std::sqrt(u3), phi = 2.0f * kPiF * u4;
            ray.o = m_centre - d * m_radius + f.s * (r * std::cos(phi)) + f.t * (r * std::sin(phi));
            ray.d = d;
            break;
        }
    }
    return false;
}

}  // namespace delight::light
