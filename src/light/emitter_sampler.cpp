#include "delight/light/emitter_sampler.h"

#include <algorithm>
#include <cmath>

namespace delight::light {

namespace {

/// A triangle whose estimated solid angle (area · cos / distance², at its centroid) is below this
/// is sampled by area: the integrand barely varies over it, and area sampling is several times
/// cheaper than spherical sampling (which also loses precision as the triangle shrinks). Measured
/// on a Cornell-like room with a 0.6² ceiling light: threshold 0.02 gave 10 % less variance for
/// 28 % more time; 0.2 keeps spherical sampling for the big, close lights where it matters.
constexpr double kSphericalMin = 0.2;
/// Guard for spherical sampling: its exact solid angle must be at least this.
constexpr double kMinSolidAngle = 1e-4;

/// Solid angle of the triangle with vertices a, b, c seen from the origin (Van Oosterom and
/// Strackee 1983; stable for small triangles).
double solid_angle(const Vec3d& a, const Vec3d& b, const Vec3d& c) {
    double la = length(a), lb = length(b), lc = length(c);
    double num = std::abs(dot(a, cross(b, c)));
    double den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
    double omega = 2.0 * std::atan2(num, den);
    return omega < 0.0 ? omega + 2.0 * kPi : omega;
}

/// Lights with at most this many triangles choose one by solid angle rather than by area.
constexpr uint32_t kSmallLight = 8;

/// Unit vector orthogonal to `v` in the plane of (v, w), pointing towards w.
template <class V> V ortho_towards(const V& v, const V& w) {
    V o = w - v * dot(w, v);
    auto l = length(o);
    return l > 0 ? o / l : V{0, 0, 0};
}

/// Uniform sampling of the spherical triangle (a, b, c) (unit vectors) of area `area`, after
/// Arvo's "Stratified sampling of spherical triangles" (SIGGRAPH 1995): u1 picks the
/// sub-triangle area, u2 the position along the arc from b. Only the angle at a is needed; its
/// sine and cosine come from the edge-plane normals. What depends only on the triangle is set up
/// once, in double (13 numbers: a, b, ortho(a, c), cos α, sin α, a·b, area); a sample costs one
/// sincos, in float: only triangles of a large solid angle (≥ ~0.2 sr, or close by) are sampled
/// so, where float loses nothing that matters (a direction off by ~1e-7).
struct SphericalSetup {
    static std::array<double, 13> make(const Vec3d& a, const Vec3d& b, const Vec3d& c, double area) {
        std::array<double, 13> s{};
        Vec3d n1 = cross(a, b), n2 = cross(a, c);
        double l12 = length(n1) * length(n2);
        Vec3d oac = ortho_towards(a, c);
        double ca = l12 > 0.0 ? std::clamp(dot(n1, n2) / l12, -1.0, 1.0) : 2.0;  // 2: degenerate, return b
        double sa = std::sqrt(std::max(0.0, 1.0 - std::min(ca * ca, 1.0)));
        s = {a.x, a.y, a.z, b.x, b.y, b.z, oac.x, oac.y, oac.z, ca, sa, dot(a, b), area};
        return s;
    }
    static std::array<float, 13> to_float(const std::array<double, 13>& d) {
        std::array<float, 13> f{};
        for (std::size_t i = 0; i < f.size(); ++i) f[i] = float(d[i]);
        return f;
    }
    static Vec3f sample(const std::array<float, 13>& st, float u1, float u2) {
        const Vec3f a{st[0], st[1], st[2]}, b{st[3], st[4], st[5]}, oac{st[6], st[7], st[8]};
        const float ca = st[9], sa = st[10], ab = st[11], area = st[12];
        if (ca > 1.5f) return b;
        float sh = std::sin(u1 * area), ch = std::cos(u1 * area);
        float s = sh * ca - ch * sa;  // sin(Â − α)
        float t = ch * ca + sh * sa;  // cos(Â − α)
        float u = t - ca, v = s + sa * ab;
        float den = (v * s + u * t) * sa;
        float q = den != 0.0f ? ((v * t - u * s) * ca - v) / den : 1.0f;
        q = std::clamp(q, -1.0f, 1.0f);
        // c_hat: the third vertex of the sub-triangle of area Â, on the arc from a to c.
        Vec3f c_hat = a * q + oac * std::sqrt(std::max(0.0f, 1.0f - q * q));
        float z = std::clamp(1.0f - u2 * (1.0f - dot(c_hat, b)), -1.0f, 1.0f);
        return b * z + ortho_towards(b, c_hat) * std::sqrt(std::max(0.0f, 1.0f - z * z));
    }
};

/// ∫ max(0, ns·ω) dω over the directions ω from the origin towards triangle v (relative
/// positions): the triangle clipped by the plane through the origin normal to ns
/// (Sutherland–Hodgman; at most 4 vertices), then Lambert's formula for the clipped polygon,
/// ½ |Σ_edges θ_e ns·ĉ_e| with θ_e the angle an edge subtends and ĉ_e its edge-plane normal.
double clipped_projected_solid_angle(const Vec3d (&v)[3], const Vec3d& ns) {
    Vec3d poly[4];
    int n = 0;
    for (int i = 0; i < 3; ++i) {
        const Vec3d &a = v[i], &b = v[(i + 1) % 3];
        double da = dot(a, ns), db = dot(b, ns);
        if (da >= 0.0) poly[n++] = a;
        if ((da >= 0.0) != (db >= 0.0) && n < 4) poly[n++] = a + (b - a) * (da / (da - db));
    }
    if (n < 3) return 0.0;
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
        const Vec3d &a = poly[i], &b = poly[(i + 1) % n];
        Vec3d c = cross(a, b);
        double lc = length(c);
        if (lc > 0.0) sum += std::atan2(lc, dot(a, b)) / lc * dot(ns, c);
    }
    return 0.5 * std::abs(sum);
}

}  // namespace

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
            Vec3f centroid = (p0 + p1 + p2) / 3.0f;
            float r2 = std::max({dot(p0 - centroid, p0 - centroid), dot(p1 - centroid, p1 - centroid),
                                 dot(p2 - centroid, p2 - centroid)});
            Triangle t{p0, e1, e2, len > 0.0f ? c / len : Vec3f{0.0f, 0.0f, 1.0f}, 0.5f * len, centroid, r2};
            m_triangles.push_back(t);
            total += 0.5 * double(len);
            running.push_back(total);
        }
        if (!(total > 0.0)) {  // degenerate: nothing to sample (nor to hit)
            m_triangles.resize(light.first);
            continue;
        }
        light.count = uint32_t(mesh.triangles.size());
        if (light.count <= kSmallLight) {
            light.local = m_local_triangles;
            m_local_triangles += light.count;
        }
        light.inv_area = float(1.0 / total);
        for (double r : running) m_cdf.push_back(float(r / total));
        m_cdf.back() = 1.0f;
        m_mesh_light[m] = int(m_lights.size());
        m_lights.push_back(light);
    }
    if (const Bounds3 b = scene.bounds(); b.valid()) {
        m_centre = b.center();
        m_radius = 0.5f * length(b.extent());
    }
    for (const scene::Emitter& em : scene.emitters) {
        if (em.type == Type::Directional) {
            Light light;
            light.type = em.type;
            light.intensity = em.irradiance;
            light.towards = -Vec3f(em.direction);
            light.emitter = &em;
            m_lights.push_back(light);
        } else if (em.type == Type::Point || em.type == Type::Spot) {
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
    m_lanes.resize(m_lights.size());
    for (std::size_t k = 0; k < m_lights.size(); ++k) {
        const Light& l = m_lights[k];
        if (l.type != Type::Area || l.count > kSmallLight) continue;
        auto& v = m_lanes[k];
        v = {};
        for (uint32_t t = 0; t < l.count; ++t) {
            const Triangle& tr = m_triangles[l.first + t];
            const Vec3f f[4] = {tr.p0, tr.e1, tr.e2, tr.n};
            for (int j = 0; j < 4; ++j) v[std::size_t(3 * j)][t] = f[j].x, v[std::size_t(3 * j + 1)][t] = f[j].y, v[std::size_t(3 * j + 2)][t] = f[j].z;
        }
    }
    m_select_pdf = m_lights.empty() ? 0.0f : 1.0f / float(m_lights.size());
    for (const Light& l : m_lights) {
        if (l.type == Type::Area && l.count > kAnalyticTriangles) m_all_analytic = false;
        if (l.type != Type::Area) m_has_delta = true;
    }
}

EmitterSampler::Strategy EmitterSampler::strategy(const Triangle& t, const Vec3d& p) {
    Strategy st;
    const Vec3d n(t.n), a = Vec3d(t.p0) - p;
    if (!(dot(a, n) < 0.0)) return st;  // p behind (or in) the emitting plane
    Vec3d d = Vec3d(t.centroid) - p;
    double d2 = dot(d, d);
    bool near = d2 < 4.0 * double(t.radius2);  // the centroid estimate is poor: be exact
    if (!near) {
        st.weight = std::max(double(t.area) * std::max(-dot(d, n), 0.0) / (d2 * std::sqrt(d2)), 1e-30);
        if (st.weight < kSphericalMin) return st;
    }
    double omega = solid_angle(a, a + Vec3d(t.e1), a + Vec3d(t.e2));
    if (near) st.weight = std::max(omega, 1e-30);
    st.omega = omega >= kMinSolidAngle ? omega : 0.0;
    return st;
}

double EmitterSampler::select_pdf(const Light& light, uint32_t i, const Vec3d& p, double weight_i) const {
    if (light.count > kSmallLight) return double(m_triangles[light.first + i].area) * double(light.inv_area);
    double total = 0.0;
    for (uint32_t j = 0; j < light.count; ++j) total += strategy(m_triangles[light.first + j], p).weight;
    return total > 0.0 ? weight_i / total : 0.0;
}

void EmitterSampler::prepare_light(std::size_t k, Local& local) const {
    const Light& light = m_lights[k];
    if (light.type != scene::Emitter::Type::Area) {
        local.delta[k] = delta_sample(light, local.p);
        return;
    }
    if (light.count > kSmallLight) return;
    const Vec3d P(local.p);
    double total = 0.0;
    for (uint32_t j = 0; j < light.count; ++j) {
        const Triangle& t = m_triangles[light.first + j];
        Strategy st = strategy(t, P);
        local.weight[light.local + j] = st.weight;
        local.omega[light.local + j] = st.omega;
        total += st.weight;
        if (st.omega > 0.0) {
            const Vec3d a = Vec3d(t.p0) - P, b = a + Vec3d(t.e1), c = a + Vec3d(t.e2);
            local.sph[light.local + j] = SphericalSetup::to_float(SphericalSetup::make(normalize(a), normalize(b), normalize(c), st.omega));
        }
    }
    local.total[k] = total;
    uint8_t by_area = 1;
    double run = 0.0;
    for (uint32_t j = 0; j < light.count; ++j) {
        const std::size_t e = light.local + j;
        const double select = total > 0.0 ? local.weight[e] / total : 0.0;
        run += select;
        local.cum[e] = j + 1 == light.count ? 1.0f : float(run);
        local.inv_select[e] = select > 0.0 ? float(1.0 / select) : 0.0f;
        const double per = local.omega[e] > 0.0 ? 1.0 / local.omega[e] : 1.0 / double(m_triangles[light.first + j].area);
        local.pdf[e] = float(double(m_select_pdf) * select * per);
        if (local.omega[e] > 0.0) by_area = 0;
    }
    local.by_area[k] = by_area;
    auto& lanes = local.lanes[k];
    lanes = {};
    for (uint32_t j = 0; j < light.count; ++j) {
        const std::size_t e = light.local + j;
        lanes[0][j] = j ? local.cum[e - 1] : 0.0f;
        lanes[1][j] = local.inv_select[e];
        lanes[2][j] = local.pdf[e];
    }
}

void EmitterSampler::size_local(Local& local) const {
    if (local.total.size() != m_lights.size()) local.total.assign(m_lights.size(), 0.0);
    local.by_area.assign(m_lights.size(), 0);  // set again by prepare_light (a Local may have served another sampler)
    for (auto* v : {&local.weight, &local.omega}) v->resize(m_local_triangles);
    for (auto* v : {&local.cum, &local.inv_select, &local.pdf}) v->resize(m_local_triangles);
    local.sph.resize(m_local_triangles);
    local.lanes.resize(m_lights.size());
    local.delta.assign(m_lights.size(), LightSample{});  // an area light's entry stays "no sample" (a Local may have served another sampler)
}

void EmitterSampler::prepare(const Vec3f& p, Local& local) const {
    local.p = p;
    size_local(local);
    for (std::size_t k = 0; k < m_lights.size(); ++k) prepare_light(k, local);
}

LightSample EmitterSampler::sample(const Vec3f& p, float u0, float u1, float u2) const {
    // One sample from a point: prepare only the light that u0 chooses.
    thread_local Local local;
    if (m_lights.empty()) return {};
    local.p = p;
    size_local(local);
    prepare_light(std::min(m_lights.size() - 1, std::size_t(u0 * float(m_lights.size()))), local);
    return sample(local, u0, u1, u2);
}

LightSample EmitterSampler::sample(const Local& local, float u0, float u1, float u2) const {
    LightSample s;
    if (m_lights.empty()) return s;
    const Vec3f p = local.p;
    std::size_t n = m_lights.size();
    std::size_t k = std::min(n - 1, std::size_t(u0 * float(n)));
    const Light& light = m_lights[k];
    if (light.type == scene::Emitter::Type::Area && light.count <= kSmallLight) {
        // Few triangles (rectangles, cube faces): one chosen by its (estimated) solid angle seen
        // from p, so that near and far halves of a big quad are not chosen alike; all in float
        // from what `prepare` set up for p.
        if (!(local.total[k] > 0.0)) return s;
        const float* cum = local.cum.data() + light.local;
        uint32_t i = 0;
        while (i + 1 < light.count && cum[i] <= u1) ++i;
        const std::size_t e = light.local + i;
        if (!(local.inv_select[e] > 0.0f)) return s;
        const float v1 = std::clamp((u1 - (i ? cum[i - 1] : 0.0f)) * local.inv_select[e], 0.0f, 1.0f);
        const Triangle& t = m_triangles[light.first + i];
        if (local.omega[e] > 0.0) {
            const Vec3f w = SphericalSetup::sample(local.sph[e], v1, u2);
            const float dn = dot(w, t.n);
            if (!(dn < 0.0f)) return s;
            const float tq = dot(t.p0 - p, t.n) / dn;
            if (!(tq > 0.0f) || !std::isfinite(tq)) return s;
            s.q = p + w * tq;
            s.wi = w;
            s.dist = tq;
            s.pdf = local.pdf[e];
        } else {
            const float su = std::sqrt(v1);
            s.q = t.p0 + t.e1 * (su * (1.0f - u2)) + t.e2 * (su * u2);
            const Vec3f d = s.q - p;
            const float d2 = dot(d, d);
            if (!(d2 > 0.0f)) return s;
            const float inv = 1.0f / std::sqrt(d2);
            s.dist = d2 * inv;
            s.wi = d * inv;
            const float cos_l = -dot(d, t.n);  // × dist
            if (!(cos_l > 0.0f)) return s;
            s.pdf = local.pdf[e] * d2 * s.dist / cos_l;
        }
        s.nq = t.n;
        s.value = light.radiance;
        s.analytic = light.count <= kAnalyticTriangles;
        return s;
    }
    if (light.type == scene::Emitter::Type::Area) {
        // Many triangles: one by area (u1 is reused inside the chosen CDF bin, so the pair stays
        // uniform), then its strategy from p.
        const Vec3d P(p);
        const float* cdf = m_cdf.data() + light.first;
        std::size_t i = std::size_t(std::upper_bound(cdf, cdf + light.count, u1) - cdf);
        i = std::min<std::size_t>(i, light.count - 1);
        const float lo = i == 0 ? 0.0f : cdf[i - 1], hi = cdf[i];
        const double v1 = hi > lo ? std::clamp(double(u1 - lo) / double(hi - lo), 0.0, 1.0) : 0.5;
        const double select = double(m_triangles[light.first + i].area) * double(light.inv_area);
        const Strategy st = strategy(m_triangles[light.first + i], P);
        if (!(st.weight > 0.0)) return s;  // behind the triangle: it emits away from p
        const Triangle& t = m_triangles[light.first + i];
        const double omega = st.omega;
        double cos_l, tri_pdf;
        if (omega > 0.0) {
            // Uniform in the triangle's solid angle (Arvo 1995): the integrand left is only the
            // receiver's cosine, which matters for big lights close by.
            const Vec3d a = Vec3d(t.p0) - P;
            const std::array<float, 13> setup = SphericalSetup::to_float(
                SphericalSetup::make(normalize(a), normalize(a + Vec3d(t.e1)), normalize(a + Vec3d(t.e2)), omega));
            Vec3f w = SphericalSetup::sample(setup, float(v1), u2);
            float dn = dot(w, t.n);
            if (!(dn < 0.0f)) return s;
            float tq = dot(t.p0 - p, t.n) / dn;
            if (!(tq > 0.0f) || !std::isfinite(tq)) return s;
            s.q = p + w * tq;
            s.wi = w;
            s.dist = tq;
            cos_l = -double(dn);
            tri_pdf = 1.0 / omega;
        } else {
            // Small or far: uniform by area (square-root parameterisation).
            double su = std::sqrt(v1);
            const Vec3d q = Vec3d(t.p0) + Vec3d(t.e1) * (su * (1.0 - u2)) + Vec3d(t.e2) * (su * u2);
            s.q = Vec3f(q);
            Vec3d d = q - P;
            double d2 = dot(d, d);
            if (!(d2 > 0.0)) return s;
            double dist = std::sqrt(d2);
            s.dist = float(dist);
            s.wi = Vec3f(d / dist);
            cos_l = -dot(d, Vec3d(t.n)) / dist;
            if (!(cos_l > 0.0)) return s;
            tri_pdf = d2 / (double(t.area) * cos_l);
        }
        s.nq = t.n;
        s.value = light.radiance;
        s.pdf = float(double(m_select_pdf) * select * tri_pdf);
        s.analytic = light.count <= kAnalyticTriangles;
        return s;
    }
    return delta_sample(light, p);
}

LightSample EmitterSampler::delta_sample(const Light& light, const Vec3f& p) const {
    LightSample s;
    s.delta = true;
    if (light.type == scene::Emitter::Type::Directional) {
        // Light from infinitely far along `towards`: its point lies beyond the scene's bounding
        // sphere (twice its radius past p's distance to the centre), where a shadow ray ends.
        s.wi = light.towards;
        s.dist = 2.0f * (length(p - m_centre) + m_radius) + 1.0f;
        s.q = p + s.wi * s.dist;
        if (!(max_component(light.intensity) > 0.0f) || !std::isfinite(s.dist)) return s;
        s.value = light.intensity;
        s.pdf = m_select_pdf;
        s.analytic = true;
        return s;
    }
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
    s.analytic = true;
    return s;
}

void EmitterSampler::sample4(const Local& local, simd::v4f u0, simd::v4f u1, simd::v4f u2, Sample4& out) const {
    sample_lanes<4>(local, u0, u1, u2, out);
}

void EmitterSampler::sample8(const Local& local, simd::v8f u0, simd::v8f u1, simd::v8f u2, Sample8& out) const {
    sample_lanes<8>(local, u0, u1, u2, out);
}

template <int N>
void EmitterSampler::sample_lanes(const Local& local, typename simd::Lanes<N>::f u0, typename simd::Lanes<N>::f u1,
                                  typename simd::Lanes<N>::f u2, SampleN<N>& out) const {
    using namespace simd;
    using vf = typename Lanes<N>::f;
    using vi = typename Lanes<N>::i;
    if (m_lights.empty()) {
        out = SampleN<N>{vf{}, vf{}, vf{}, vf{}, vf{}, vf{}, vf{}, vf{}, vi{}, vi{}, vi{}};
        return;
    }
    // Lanes taken light by light (the light of the first lane left, then the next): the first
    // light's lanes are written straight to `out`, later lights' lanes merged in by mask.
    const std::size_t n = m_lights.size();
    const vi last = vi{} + int(n - 1), chosen = to_int(u0 * float(n));  // u0 ∈ [0, 1): the index sample takes
    const vi light_of = select(chosen > last, last, chosen);
    auto bits = [](vi m) {
        if constexpr (N == 8) {
            return uint32_t(mask_bits(m));
        } else {
            uint32_t b = 0;
            for (int l = 0; l < N; ++l) b |= uint32_t(m[l] != 0) << l;
            return b;
        }
    };
    uint32_t left = (1u << N) - 1;
    bool first = true;
    while (left) {
        const int k = light_of[__builtin_ctz(left)];
        const vi m = light_of == k;  // every lane of light k is left still: each light comes once
        const uint32_t lanes = bits(m);
        left &= ~lanes;
        SampleN<N> g;
        light_lanes<N>(local, std::size_t(k), lanes, u0, u1, u2, g);
        if (first) {
            out = g;
            first = false;
            continue;
        }
        out.wx = select(m, g.wx, out.wx), out.wy = select(m, g.wy, out.wy), out.wz = select(m, g.wz, out.wz);
        out.dist = select(m, g.dist, out.dist), out.pdf = select(m, g.pdf, out.pdf);
        out.vr = select(m, g.vr, out.vr), out.vg = select(m, g.vg, out.vg), out.vb = select(m, g.vb, out.vb);
        out.delta = select(m, g.delta, out.delta), out.analytic = select(m, g.analytic, out.analytic);
        out.light = select(m, g.light, out.light);
    }
}

template <int N>
void EmitterSampler::light_lanes(const Local& local, std::size_t k, uint32_t lanes, typename simd::Lanes<N>::f u0,
                                 typename simd::Lanes<N>::f u1, typename simd::Lanes<N>::f u2, SampleN<N>& out) const {
    using namespace simd;
    using vf = typename Lanes<N>::f;
    using vi = typename Lanes<N>::i;
    const Light& light = m_lights[k];
    if (light.type != scene::Emitter::Type::Area && k < local.delta.size()) {
        // A point or spot light: its one sample from p, made by `prepare`, in every lane.
        const LightSample& s = local.delta[k];
        out.wx = vf{} + s.wi.x, out.wy = vf{} + s.wi.y, out.wz = vf{} + s.wi.z;
        out.dist = vf{} + s.dist, out.pdf = vf{} + s.pdf;
        out.vr = vf{} + s.value.x, out.vg = vf{} + s.value.y, out.vb = vf{} + s.value.z;
        out.delta = vi{} + (s.delta ? -1 : 0);
        out.analytic = vi{} + (s.analytic ? -1 : 0);
        out.light = vi{} + int(k);
        return;
    }
    const bool together = k < local.by_area.size() && local.by_area[k] && local.total[k] > 0.0;
    if (!together) {
        out = SampleN<N>{vf{}, vf{}, vf{}, vf{}, vf{}, vf{}, vf{}, vf{}, vi{}, vi{}, vi{}};
        for (int l = 0; l < N; ++l) {
            if (!((lanes >> l) & 1u)) continue;
            const LightSample s = sample(local, u0[l], u1[l], u2[l]);
            out.wx[l] = s.wi.x, out.wy[l] = s.wi.y, out.wz[l] = s.wi.z;
            out.dist[l] = s.dist, out.pdf[l] = s.pdf;
            out.vr[l] = s.value.x, out.vg[l] = s.value.y, out.vb[l] = s.value.z;
            out.delta[l] = s.delta ? -1 : 0;
            out.analytic[l] = s.analytic ? -1 : 0;
        }
        out.light = vi{} + int(k);
        return;
    }
    // The small-light area path of `sample`, all lanes at once (same operations, same order).
    const float* cum = local.cum.data() + light.local;
    vi tri = vi{} + 0;
    for (uint32_t t = 0; t + 1 < light.count; ++t) tri -= (vf{} + cum[t]) <= u1;  // the first cum > u1
    vf lo{}, isel{}, pe{}, p0x{}, p0y{}, p0z{}, e1x{}, e1y{}, e1z{}, e2x{}, e2y{}, e2z{}, nx{}, ny{}, nz{};
    if constexpr (N == 8) {
        // Each field picked lane by lane from the light's tables (triangle t in lane t).
        const auto& tl = m_lanes[k];
        const auto& ll = local.lanes[k];
        lo = permute(ll[0], tri), isel = permute(ll[1], tri), pe = permute(ll[2], tri);
        p0x = permute(tl[0], tri), p0y = permute(tl[1], tri), p0z = permute(tl[2], tri);
        e1x = permute(tl[3], tri), e1y = permute(tl[4], tri), e1z = permute(tl[5], tri);
        e2x = permute(tl[6], tri), e2y = permute(tl[7], tri), e2z = permute(tl[8], tri);
        nx = permute(tl[9], tri), ny = permute(tl[10], tri), nz = permute(tl[11], tri);
    } else
    for (uint32_t t = 0; t < light.count; ++t) {
        const vi m = tri == int(t);
        if (!any(m)) continue;
        const std::size_t e = light.local + t;
        const Triangle& tr = m_triangles[light.first + t];
        auto put = [&](vf& v, float x) { v = select(m, vf{} + x, v); };
        put(lo, t ? cum[t - 1] : 0.0f), put(isel, local.inv_select[e]), put(pe, local.pdf[e]);
        put(p0x, tr.p0.x), put(p0y, tr.p0.y), put(p0z, tr.p0.z);
        put(e1x, tr.e1.x), put(e1y, tr.e1.y), put(e1z, tr.e1.z);
        put(e2x, tr.e2.x), put(e2y, tr.e2.y), put(e2z, tr.e2.z);
        put(nx, tr.n.x), put(ny, tr.n.y), put(nz, tr.n.z);
    }
    const vf v1 = clamp((u1 - lo) * isel, 0.0f, 1.0f);
    const vf su = simd::sqrt(v1), a = su * (1.0f - u2), b = su * u2;
    const vf dx = p0x + e1x * a + e2x * b - local.p.x, dy = p0y + e1y * a + e2y * b - local.p.y,
              dz = p0z + e1z * a + e2z * b - local.p.z;
    const vf d2 = dx * dx + dy * dy + dz * dz;
    const vf inv = 1.0f / simd::sqrt(d2);
    const vf cos_l = -(dx * nx + dy * ny + dz * nz);
    const vi ok = (isel > 0.0f) & (d2 > 0.0f) & (cos_l > 0.0f);
    out.dist = d2 * inv;
    out.wx = dx * inv, out.wy = dy * inv, out.wz = dz * inv;
    out.pdf = select(ok, pe * d2 * out.dist / cos_l, vf{});
    out.vr = vf{} + light.radiance.x, out.vg = vf{} + light.radiance.y, out.vb = vf{} + light.radiance.z;
    out.delta = vi{};
    out.analytic = vi{} + (light.count <= kAnalyticTriangles ? -1 : 0);
    out.light = vi{} + int(k);
}

Color EmitterSampler::unoccluded(const Local& local, const Vec3f& ns) const {
    Vec3d sum{0.0, 0.0, 0.0};
    const Vec3d P(local.p), Ns(ns);
    for (std::size_t k = 0; k < m_lights.size(); ++k) {
        const Light& light = m_lights[k];
        if (light.type == scene::Emitter::Type::Area) {
            if (light.count > kAnalyticTriangles) continue;
            double total = 0.0;
            for (uint32_t j = 0; j < light.count; ++j) {
                const Triangle& t = m_triangles[light.first + j];
                const Vec3d a = Vec3d(t.p0) - P;
                if (!(dot(a, Vec3d(t.n)) < 0.0)) continue;  // p behind: the triangle emits away
                const Vec3d v[3] = {a, a + Vec3d(t.e1), a + Vec3d(t.e2)};
                total += clipped_projected_solid_angle(v, Ns);
            }
            sum += Vec3d(light.radiance) * total;
            continue;
        }
        // Point and spot: exactly what a sample of this light is worth (the one `prepare` made).
        const LightSample& s = local.delta[k];
        const float cos_s = dot(ns, s.wi);
        if (s.pdf > 0.0f && cos_s > 0.0f) sum += Vec3d(s.value) * double(cos_s);
    }
    return Color(sum);
}

float EmitterSampler::pdf_area(int light, uint32_t triangle, const Vec3f& p, const Vec3f& q, const Vec3f& nq) const {
    // Mirrors `sample`: the same choice of triangle and of strategy within it.
    const Light& l = m_lights[std::size_t(light)];
    if (triangle >= l.count) return 0.0f;
    const Triangle& t = m_triangles[l.first + triangle];
    const Vec3d P(p);
    Strategy st = strategy(t, P);
    if (!(st.weight > 0.0)) return 0.0f;
    double select = select_pdf(l, triangle, P, st.weight);
    double omega = st.omega;
    double tri_pdf;
    if (omega > 0.0) {
        tri_pdf = 1.0 / omega;
    } else {
        Vec3d d = Vec3d(q) - P;
        double d2 = dot(d, d);
        double cos_l = std::abs(dot(d, Vec3d(nq))) / std::sqrt(d2);
        if (!(cos_l > 0.0) || !(t.area > 0.0f)) return 0.0f;
        tri_pdf = d2 / (double(t.area) * cos_l);
    }
    return float(double(m_select_pdf) * select * tri_pdf);
}

}  // namespace delight::light
