// Forward path tracer for diffuse scenes, estimating what Mitsuba 3's `path` integrator estimates
// (same depth convention, NEE + BSDF sampling combined by the power heuristic, Russian roulette).
#include "delight/render/render.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <new>
#include <vector>

#include "delight/core/error.h"
#include "delight/core/parallel.h"
#include "delight/core/progress.h"
#include "delight/core/random.h"
#include "delight/light/emitter_sampler.h"

namespace delight::render {

using light::EmitterSampler;
using light::LightSample;

namespace {

using scene::ReconstructionFilter;

/// Mitsuba splats with a tabulated filter, not the analytic one: MI_FILTER_RESOLUTION values over
/// [0, radius], each the filter at the bin's inner end, looked up by int(|x| · res / radius).
/// The steps widen the gaussian noticeably (measured against Mitsuba 3 renders across an edge).
constexpr int kMitsubaFilterResolution = 31;

/// Importance sampling of one axis of the separable reconstruction filter, so that the plain mean
/// of the samples of a pixel is ∫w·L / ∫w, which is what Mitsuba's weighted splatting converges
/// to. w is Mitsuba's step-wise tabulation, so the density is piecewise constant and sampled
/// exactly.
class FilterSampler {
public:
    explicit FilterSampler(const ReconstructionFilter& f) {
        m_radius = float(f.radius > 0 ? f.radius : 0.5);
        if (f.type == ReconstructionFilter::Type::Box) { m_box = true; return; }
        constexpr int n = kMitsubaFilterResolution;
        m_cdf.resize(2 * n);
        double sum = 0.0;
        for (int k = 0; k < 2 * n; ++k) {  // bins of width radius / n over [−radius, radius]
            int j = k < n ? n - 1 - k : k - n;  // table index of |x| in this bin
            sum += std::max(0.0, f.eval(j * double(m_radius) / n));
            m_cdf[k] = sum;
        }
        if (!(sum > 0.0)) { m_box = true; return; }  // degenerate filter: fall back to the pixel
        for (double& c : m_cdf) c /= sum;
        m_cdf.back() = 1.0;
    }
    /// Offset from the pixel centre, in pixels.
    float sample(float u) const {
        if (m_box) return (2.0f * u - 1.0f) * m_radius;
        std::size_t n = m_cdf.size();
        std::size_t i = std::size_t(std::upper_bound(m_cdf.begin(), m_cdf.end(), double(u)) - m_cdf.begin());
        i = std::min(i, n - 1);
        double lo = i == 0 ? 0.0 : m_cdf[i - 1], hi = m_cdf[i];
        double t = hi > lo ? std::clamp((u - lo) / (hi - lo), 0.0, 1.0) : 0.5;
        return float(-double(m_radius) + (double(i) + t) * 2.0 * m_radius / double(n));
    }
    /// The continuous CDF of sample(): the share of offsets below x.
    double cdf(double x) const {
        const double t = std::clamp((x + m_radius) / (2.0 * m_radius), 0.0, 1.0);
        if (m_box) return t;
        const double f = t * double(m_cdf.size());
        const std::size_t i = std::min(std::size_t(f), m_cdf.size() - 1);
        const double lo = i == 0 ? 0.0 : m_cdf[i - 1];
        return lo + (m_cdf[i] - lo) * (f - double(i));
    }
    /// An offset of sample()'s distribution restricted to [lo, hi) (where the film position stays
    /// inside the image), from one number: exact inversion, no rejection. Rejecting until
    /// inside gave up after 64 tries, which a filter far wider than the image reached every time
    /// (gaussian stddev 1000 on 24 pixels darkened the image by a third, 10^6 to black).
    float sample_within(float u, double lo, double hi) const {
        lo = std::max(lo, -double(m_radius));
        hi = std::min(hi, double(m_radius));
        if (!(hi > lo)) return float(std::clamp(0.0, lo, hi));
        const double a = cdf(lo), b = cdf(hi);
        if (!(b > a)) return float(0.5 * (lo + hi));  // the filter is zero there
        const double x = sample(float(a + double(u) * (b - a)));
        return float(std::clamp(x, lo, std::nextafter(hi, lo)));
    }
    float radius() const { return m_radius; }

private:
    bool m_box = false;
    float m_radius = 0.5f;
    std::vector<double> m_cdf;  // over the 2 · resolution bins
};

/// Power heuristic (β = 2) for two one-sample strategies.
inline float mis_power(float a, float b) {
    float a2 = a * a, b2 = b * b;
    return a2 + b2 > 0.0f ? a2 / (a2 + b2) : 0.0f;
}

/// Per-mesh data the inner loop needs, resolved once.
struct MeshInfo {
    const scene::Texture* reflectance = nullptr;  // null: black
    bool twosided = false;
    bool constant = true;   // reflectance is a constant colour
    Color rho{0.0f};        // the constant
    int light = -1;         // EmitterSampler light index, or −1
};

/// Everything one path needs, shared read-only by all threads.
struct Context {
    const trace::Tracer* tracer = nullptr;
    const EmitterSampler* lights = nullptr;
    const std::vector<MeshInfo>* meshes = nullptr;
    int max_depth = -1;  // Mitsuba's: −1 unlimited
    int rr_depth = 5;
    bool hide_emitters = false;
};

/// Cosine-weighted direction about +z (concentric disk mapping, then lifted to the hemisphere).
inline Vec3f sample_cosine(float u1, float u2) {
    float a = 2.0f * u1 - 1.0f, b = 2.0f * u2 - 1.0f;
    float r, phi;
    if (a == 0.0f && b == 0.0f) return {0.0f, 0.0f, 1.0f};
    if (std::abs(a) > std::abs(b)) {
        r = a;
        phi = (kPiF / 4.0f) * (b / a);
    } else {
        r = b;
        phi = kPiF / 2.0f - (kPiF / 4.0f) * (a / b);
    }
    float x = r * std::cos(phi), y = r * std::sin(phi);
    float z = std::sqrt(std::max(0.0f, 1.0f - x * x - y * y));
    return {x, y, z};
}

/// Radiance along one camera ray. `rays` counts every ray traced (closest-hit and shadow).
Color trace_path(const Context& cx, trace::TRay ray, Pcg32& rng, uint64_t& rays) {
    const trace::Tracer& tracer = *cx.tracer;
    const EmitterSampler& lights = *cx.lights;
    const std::vector<MeshInfo>& meshes = *cx.meshes;
    Color result{0.0f}, beta{1.0f};
    float prev_bsdf_pdf = 0.0f;  // solid-angle pdf of the BSDF sample that produced `ray`
    Vec3f prev_p;                // the vertex it left from
    const bool unlimited = cx.max_depth < 0;

    for (int depth = 1;; ++depth) {  // depth of the vertex this ray finds (camera hit = 1)
        trace::Hit hit = tracer.intersect(ray);
        ++rays;
        if (!hit.valid) {
            if (lights.has_environment() && !(cx.hide_emitters && depth == 1)) result += beta * lights.environment();
            break;
        }
        const MeshInfo& mi = meshes[hit.shape];
        Vec3f wo = -ray.d;  // ray.d is unit
        Vec3f ng = hit.ng, ns = hit.ns;
        float cos_wo_g = dot(wo, ng);

        // Emission seen along the ray: front side (geometric normal, as the light sampler) only.
        if (mi.light >= 0 && cos_wo_g > 0.0f && !(cx.hide_emitters && depth == 1)) {
            float w = 1.0f;
            if (depth > 1) w = mis_power(prev_bsdf_pdf, lights.pdf_area(mi.light, hit.triangle, prev_p, hit.p, hit.ng));
            result += beta * lights.radiance(mi.light) * w;
        }
        if (!unlimited && depth >= cx.max_depth) break;  // no longer path may be counted
        if (!mi.reflectance) break;

        // Shading frame on the side the path arrives from (two-sided), or the front only. As in
        // Mitsuba 3, the sides of a BSDF are those of the shading normal alone (diffuse and
        // twosided test cos θ in the shading frame); the geometric normal only offsets new rays.
        float cos_wo_s = dot(wo, ns);
        if (mi.twosided && cos_wo_s < 0.0f) {
            ns = -ns;
            ng = -ng;
            cos_wo_s = -cos_wo_s;
        }
        if (!(cos_wo_s > 0.0f)) break;
        Color rho = mi.constant ? mi.rho : mi.reflectance->eval(hit.uv);
        if (max_component(rho) <= 0.0f) break;

        // Next-event estimation: a path one vertex longer, counted if within max_depth.
        if (!lights.empty() && (unlimited || depth + 1 <= cx.max_depth)) {
            float u0 = rng.next_float(), u1 = rng.next_float(), u2 = rng.next_float();
            LightSample ls = lights.sample(hit.p, u0, u1, u2);
            if (ls.pdf > 0.0f) {
                float cos_s = dot(ls.wi, ns);
                if (cos_s > 0.0f) {  // Mitsuba: no test against the geometric normal
                    trace::TRay shadow;
                    shadow.o = trace::Tracer::offset_origin(hit.p, ng, ls.wi);
                    // Stop just short of the light: its own surface must not occlude it.
                    Vec3f target = ls.delta ? ls.q : trace::Tracer::offset_origin(ls.q, ls.nq, -ls.wi);
                    shadow.d = target - shadow.o;
                    shadow.tmin = 0.0f;
                    shadow.tmax = 1.0f - 1e-4f;
                    ++rays;
                    if (dot(shadow.d, ls.wi) > 0.0f && !tracer.occluded(shadow)) {
                        float bsdf_pdf = cos_s * kInvPiF;
                        float w = ls.delta ? 1.0f : mis_power(ls.pdf, bsdf_pdf);
                        result += beta * rho * ls.value * (kInvPiF * cos_s * w / ls.pdf);
                    }
                }
            }
        }

        // BSDF sampling: cosine about the shading normal, weight f·cos/pdf = ρ.
        float u1 = rng.next_float(), u2 = rng.next_float();
        Vec3f local = sample_cosine(u1, u2);
        Vec3f wi = normalize(Frame(ns).to_world(local));
        if (!(local.z > 0.0f)) break;  // below the geometric surface is allowed, as in Mitsuba
        beta *= rho;
        prev_bsdf_pdf = local.z * kInvPiF;
        prev_p = hit.p;
        ray.o = trace::Tracer::offset_origin(hit.p, ng, wi);
        ray.d = wi;
        ray.tmin = 0.0f;
        ray.tmax = INFINITY;

        if (depth >= cx.rr_depth) {
            float q = std::min(max_component(beta), 0.95f);
            if (!(rng.next_float() < q)) break;
            beta = beta / q;
        }
    }
    return result;
}

}  // namespace

void check_film_size(const scene::Sensor& sensor) {
    // The film can claim up to 2^20 pixels a side: refuse what no image of delight's can hold
    // (2^31 floats, as when reading one) before allocating for it.
    const double floats = double(sensor.width()) * double(sensor.height()) * 3.0;
    if (floats > 2147483648.0)
        throw Error(ErrorKind::Input, sensor.loc,
                    fmt::format("sensor film of {}×{} pixels ({:.0f} GiB per image as float): too large to render",
                                sensor.width(), sensor.height(), floats * 4.0 / 1073741824.0));
}

RenderResult render_view(const scene::Scene& scene, const trace::Tracer& tracer, std::size_t sensor_index,
                         const RenderOptions& options) {
    auto start = std::chrono::steady_clock::now();
    scene.require_diffuse();
    if (sensor_index >= scene.sensors.size())
        throw Error(ErrorKind::Usage,
                    fmt::format("sensor {} does not exist (the scene has {})", sensor_index, scene.sensors.size()));
    const scene::Sensor& sensor = scene.sensors[sensor_index];
    const int width = sensor.width(), height = sensor.height();
    if (width <= 0 || height <= 0) throw Error(ErrorKind::Input, sensor.loc, "sensor film has no pixels");

    int spp = options.spp > 0 ? options.spp : sensor.sample_count;
    if (spp <= 0) throw Error(ErrorKind::Usage, fmt::format("samples per pixel must be positive (got {})", spp));
    int max_depth = options.max_depth;
    if (max_depth == -2) max_depth = scene.integrator.type == "direct" ? 2 : scene.integrator.max_depth;
    if (max_depth < -1) throw Error(ErrorKind::Usage, fmt::format("max_depth must be ≥ −1 (got {})", max_depth));
    bool hide = options.hide_emitters || scene.integrator.hide_emitters;

    check_film_size(sensor);
    const double floats = double(width) * double(height) * 3.0;
    RenderResult out;
    try {
        out.mean = image::Image(width, height, 3, 0.0f);
        out.variance = image::Image(width, height, 3, 0.0f);
    } catch (const std::bad_alloc&) {
        throw Error(ErrorKind::IO, sensor.loc,
                    fmt::format("not enough memory to render the sensor's {}×{} pixels ({:.1f} GiB as float, twice)", width, height,
                                floats * 4.0 / 1073741824.0));
    }
    if (max_depth == 0) {  // Mitsuba: no path is short enough
        out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        return out;
    }

    EmitterSampler lights(scene);
    std::vector<MeshInfo> meshes(scene.meshes.size());
    static const scene::Texture kDefaultGrey = scene::Texture::constant(Color{0.5f});
    for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
        const scene::Mesh& mesh = scene.meshes[m];
        MeshInfo& mi = meshes[m];
        mi.light = lights.light_of_mesh(uint32_t(m));
        const scene::Texture* tex = nullptr;
        if (mesh.bsdf >= 0 && std::size_t(mesh.bsdf) < scene.bsdfs.size()) {
            const scene::Bsdf& b = scene.bsdfs[std::size_t(mesh.bsdf)];
            tex = &b.reflectance;
            mi.twosided = b.twosided;
        } else if (mesh.emitter < 0) {
            tex = &kDefaultGrey;  // Mitsuba: a shape without a BSDF is diffuse 0.5 (black if it emits)
        }
        if (tex) {
            mi.constant = !tex->is_bitmap;
            mi.rho = tex->value;
            if (!mi.constant || max_component(mi.rho) > 0.0f) mi.reflectance = tex;
        }
    }

    Context cx;
    cx.tracer = &tracer;
    cx.lights = &lights;
    cx.meshes = &meshes;
    cx.max_depth = max_depth;
    cx.rr_depth = options.rr_depth;
    cx.hide_emitters = hide;

    const FilterSampler filter(sensor.rfilter);
    const bool reject_outside = !sensor.sample_border && filter.radius() > 0.5f;
    const scene::PerspectiveCamera& camera = sensor.camera;

    constexpr int kTile = 16;
    const int tiles_x = (width + kTile - 1) / kTile, tiles_y = (height + kTile - 1) / kTile;
    const std::size_t n_tiles = std::size_t(tiles_x) * tiles_y;
    std::vector<uint64_t> tile_rays(n_tiles, 0);
    const uint64_t seed_key = mix64(options.seed ^ 0x5bd1e9955bd1e995ULL);

    parallel_for(n_tiles, 1, [&](std::size_t tb, std::size_t te) {
        for (std::size_t tile = tb; tile < te; ++tile) {
            uint64_t rays = 0;
            int x0 = int(tile % tiles_x) * kTile, y0 = int(tile / tiles_x) * kTile;
            int x1 = std::min(width, x0 + kTile), y1 = std::min(height, y0 + kTile);
            for (int y = y0; y < y1; ++y)
                for (int x = x0; x < x1; ++x) {
                    // One stream per pixel, keyed by the pixel (never the thread): same bytes
                    // at any thread count.
                    uint64_t pixel = uint64_t(y) * uint64_t(width) + uint64_t(x);
                    Pcg32 rng(mix64(seed_key ^ mix64(pixel)), mix64(pixel + seed_key));
                    double mean[3] = {0, 0, 0}, m2[3] = {0, 0, 0};
                    for (int s = 0; s < spp; ++s) {
                        // A pixel of many samples can take minutes: Ctrl-C is heard inside it
                        // (the image is then not returned, see below).
                        if ((s & 255) == 255 && interrupted()) break;
                        // Film position by importance-sampling the filter; without sample_border
                        // the filter is truncated to the image (sampled there directly).
                        auto axis = [&](int i, int n) {
                            const double c = i + 0.5;
                            if (!reject_outside) return c + filter.sample(rng.next_float());
                            return c + filter.sample_within(rng.next_float(), -c, double(n) - c);
                        };
                        double px = axis(x, width);
                        double py = axis(y, height);
                        scene::Ray cr = camera.ray(Vec2d{px, py});
                        trace::TRay ray;
                        ray.o = Vec3f(cr.o);
                        ray.d = Vec3f(cr.d);
                        ray.tmin = float(cr.tmin);
                        ray.tmax = float(cr.tmax);
                        Color L = trace_path(cx, ray, rng, rays);
                        if (!all_finite(L)) L = Color{0.0f};  // never let one bad sample poison a pixel
                        // Welford: stable mean and variance in double.
                        double inv = 1.0 / double(s + 1);
                        for (int c = 0; c < 3; ++c) {
                            double v = L[c], d = v - mean[c];
                            mean[c] += d * inv;
                            m2[c] += d * (v - mean[c]);
                        }
                    }
                    for (int c = 0; c < 3; ++c) {
                        out.mean.at(x, y, c) = float(mean[c]);
                        // Variance of the pixel's mean: sample variance / spp.
                        out.variance.at(x, y, c) = spp > 1 ? float(m2[c] / double(spp - 1) / double(spp)) : 0.0f;
                    }
                }
            tile_rays[tile] = rays;
        }
    });
    check_interrupt();  // an interrupted render is incomplete: never handed on
    for (uint64_t r : tile_rays) out.rays += r;
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return out;
}

}  // namespace delight::render
