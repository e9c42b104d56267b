#include "emitters.h"

#include <algorithm>
#include <cmath>

namespace delight::render {

EmitterSampler::EmitterSampler(const scene::Scene& scene) : m_mesh_light(scene.meshes.size(), -1) {
    using Type = scene::Emitter::Type;
    // Area lights are found through the meshes (Mesh::emitter), so a light is exactly the
    // geometry the tracer can hit.
    for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
        const scene::Mesh& mesh = scene.meshes[m];
        if (mesh.emitter < 0 || std::size_t(mesh.emitter) >= scene.emitters.size()) continue;
        const scene::Emitter& em = scene.emitters[std::size_t(mesh.emitter)];
        if (em.type != Type::Area || max_component(em.radiance) <= 0.0f) continue;
        Light light;
        light.type = Type::Area;
        light.radiance = em.radiance;
        light.first = uint32_t(m_triangles.size());
        double total = 0.0;
        std::vector<double> running;
        running.reserve(mesh.triangles.size());
        for (const auto& tri : mesh.triangles) {
            Vec3f p0 = mesh.positions[tri[0]], p1 = mesh.positions[tri[1]], p2 = mesh.positions[tri[2]];
            Vec3f e1 = p1 - p0, e2 = p2 - p0, c = cross(e1, e2);
            float len = length(c);
            Triangle t{p0, e1, e2, len > 0.0f ? c / len : Vec3f{0.0f, 0.0f, 1.0f}};
            m_triangles.push_back(t);
            total += 0.5 * double(len);
            running.push_back(total);
        }
        if (!(total > 0.0)) {  // degenerate: nothing to sample (nor to hit)
            m_triangles.resize(light.first);
            continue;
        }
        light.count = uint32_t(mesh.triangles.size());
        light.inv_area = float(1.0 / total);
        for (double r : running) m_cdf.push_back(float(r / total));
        m_cdf.back() = 1.0f;
        m_mesh_light[m] = int(m_lights.size());
        m_lights.push_back(light);
    }
    for (const scene::Emitter& em : scene.emitters) {
        if (em.type == Type::Point || em.type == Type::Spot) {
            Light light;
            light.type = em.type;
            light.intensity = em.intensity;
            light.position = Vec3f(em.position());
            light.emitter = &em;
            light.world_to_local = em.to_world.inverse();
            m_lights.push_back(light);
        } else if (em.type == Type::Constant) {
            // Cosine-sampled diffuse bounces importance-sample a uniform environment perfectly,
            // so it gets no next-event estimation: escaping rays collect it with weight 1.
            m_environment += em.radiance;
            m_has_environment = true;
        }
    }
    m_select_pdf = m_lights.empty() ? 0.0f : 1.0f / float(m_lights.size());
}

LightSample EmitterSampler::sample(const Vec3f& p, float u0, float u1, float u2) const {
    LightSample s;
    if (m_lights.empty()) return s;
    std::size_t n = m_lights.size();
    std::size_t k = std::min(n - 1, std::size_t(u0 * float(n)));
    const Light& light = m_lights[k];
    if (light.type == scene::Emitter::Type::Area) {
        // Triangle by area (u1 is reused inside the chosen CDF bin, so the pair stays uniform).
        const float* cdf = m_cdf.data() + light.first;
        std::size_t i = std::size_t(std::upper_bound(cdf, cdf + light.count, u1) - cdf);
        i = std::min<std::size_t>(i, light.count - 1);
        float lo = i == 0 ? 0.0f : cdf[i - 1], hi = cdf[i];
        float v1 = hi > lo ? std::clamp((u1 - lo) / (hi - lo), 0.0f, 1.0f) : 0.5f;
        const Triangle& t = m_triangles[light.first + i];
        // Uniform point in the triangle (square-root parameterisation).
        float su = std::sqrt(v1);
        float b1 = su * (1.0f - u2), b2 = su * u2;
        s.q = t.p0 + t.e1 * b1 + t.e2 * b2;
        s.nq = t.n;
        Vec3f d = s.q - p;
        float d2 = dot(d, d);
        if (!(d2 > 0.0f)) return s;
        s.dist = std::sqrt(d2);
        s.wi = d / s.dist;
        float cos_l = -dot(s.wi, t.n);
        if (!(cos_l > 0.0f)) return s;  // the light's back: emits nothing
        s.value = light.radiance;
        s.pdf = m_select_pdf * light.inv_area * d2 / cos_l;
        return s;
    }
    s.delta = true;
    s.q = light.position;
    Vec3f d = s.q - p;
    float d2 = dot(d, d);
    if (!(d2 > 0.0f)) return s;
    s.dist = std::sqrt(d2);
    s.wi = d / s.dist;
    Color value = light.intensity / d2;
    if (light.type == scene::Emitter::Type::Spot) {
        Vec3d local = light.world_to_local.vector(Vec3d(-s.wi));
        double ll = length(local);
        if (!(ll > 0.0)) return s;
        value *= light.emitter->spot_factor(local / ll);
    }
    if (max_component(value) <= 0.0f) return s;
    s.value = value;
    s.pdf = m_select_pdf;
    return s;
}

float EmitterSampler::pdf_area(int light, const Vec3f& p, const Vec3f& q, const Vec3f& nq) const {
    const Light& l = m_lights[std::size_t(light)];
    Vec3f d = q - p;
    float d2 = dot(d, d);
    float cos_l = std::abs(dot(d, nq)) / std::sqrt(d2);
    if (!(cos_l > 0.0f)) return 0.0f;
    return m_select_pdf * l.inv_area * d2 / cos_l;
}

}  // namespace delight::render
