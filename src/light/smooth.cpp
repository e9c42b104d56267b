// Smoothing of a slowly varying per-texel quantity (the indirect irradiance) over the surface.
#include <algorithm>
#include <cmath>

#include "delight/core/parallel.h"
#include "delight/light/irradiance.h"

namespace delight::light {

namespace {

bool on_surface(atlas::TexelKind k) { return k == atlas::TexelKind::Inside || k == atlas::TexelKind::Border; }

/// World size of one texel: the median side length sqrt(area) of the texels whose centre lies in
/// a triangle (xatlas packs every chart at the same scale).
float texel_world_size(const atlas::TexelMap& texels) {
    std::vector<float> side;
    for (std::size_t i = 0; i < texels.kind.size(); ++i)
        if (texels.kind[i] == atlas::TexelKind::Inside && texels.area[i] > 0.0f) side.push_back(std::sqrt(texels.area[i]));
    if (side.empty()) return 0.0f;
    std::nth_element(side.begin(), side.begin() + std::ptrdiff_t(side.size() / 2), side.end());
    return side[side.size() / 2];
}

/// exp(−x) on [0, 4.5] (the kernel is cut at 3σ, x = d² / 2σ² ≤ 4.5) from a table with linear
/// interpolation: relative error < 3e-6, several times cheaper than expf in the inner loop.
struct ExpTable {
    static constexpr int kSize = 1024;
    static constexpr float kMax = 4.5f;
    float v[kSize + 2];
    ExpTable() {
        for (int i = 0; i < kSize + 2; ++i) v[i] = std::exp(-float(i) * (kMax / kSize));
    }
    float operator()(float x) const {
        float f = std::min(x, kMax) * (kSize / kMax);
        int i = int(f);
        float t = f - float(i);
        return v[i] + (v[i + 1] - v[i]) * t;
    }
};
const ExpTable kExp;

/// Calls f(j, w) for the neighbours j of surface texel i that the smoothing averages. With
/// `reach` (per texel, world units), j only counts where i lies within 3 × j's own reach too: a
/// texel whose E_i bends close by (a light's back a hair away) is not spread into its neighbours.
template <class F> void for_neighbours(const atlas::TexelMap& t, std::size_t i, int radius, float inv2s2, float max_d2,
                                       float min_cos, const std::vector<float>* reach, F&& f) {
    const int n = t.size;
    const int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
    const Vec3f p = t.position[i], nr = t.normal[i];
    for (int dy = -radius; dy <= radius; ++dy) {
        int yy = y + dy;
        if (yy < 0 || yy >= n) continue;
        for (int dx = -radius; dx <= radius; ++dx) {
            int xx = x + dx;
            if (xx < 0 || xx >= n) continue;
            std::size_t j = t.index(xx, yy);
            if (!on_surface(t.kind[j])) continue;
            Vec3f d = t.position[j] - p;
            float d2 = dot(d, d);
            if (d2 > max_d2 || dot(t.normal[j], nr) < min_cos) continue;
            if (reach && d2 > 9.0f * (*reach)[j] * (*reach)[j]) continue;
            f(j, kExp(d2 * inv2s2));
        }
    }
}

struct Kernel {
    int radius = 0;
    float inv2s2 = 0, max_d2 = 0, min_cos = 0.9f;
    bool valid = false;
};

/// The Gaussian of σ = min(sigma_texels · h, max_sigma) world units, cut at 3σ.
Kernel kernel(float h, float sigma_texels, float max_sigma = INFINITY) {
    Kernel k;
    if (!(sigma_texels > 0.0f) || !(h > 0.0f)) return k;
    float s = std::min(sigma_texels * h, max_sigma);
    if (!(s > 0.1f * h)) return k;  // narrower than a texel: nothing to average
    k.radius = int(std::ceil(3.0f * s / h));
    k.inv2s2 = 1.0f / (2.0f * s * s);
    k.max_d2 = 9.0f * s * s;
    k.valid = true;
    return k;
}

/// The equivalent kernel of a local linear fit at texel i: value(i) = Σ l_j v_j, where the
/// Gaussian-weighted least-squares plane v ≈ a + b·(x − x_i) in the tangent plane is fitted to
/// the neighbours and a is taken. Unlike the plain weighted mean it has no first-order bias
/// where the neighbourhood is one-sided (chart edges, creases, contact with other objects).
/// Falls back to the weighted mean where the neighbours do not span the plane.
template <class F>
void equivalent_kernel(const atlas::TexelMap& t, std::size_t i, const Kernel& k, const std::vector<float>* reach, F&& f) {
    const Vec3f p = t.position[i];
    const Frame frame(t.normal[i]);
    // The neighbours and their weights, found once for both passes.
    struct Neighbour {
        std::size_t j;
        float w;
        double dx, dy;
    };
    thread_local std::vector<Neighbour> nb;
    nb.clear();
    double m[6] = {0, 0, 0, 0, 0, 0};  // Σw, Σw dx, Σw dy, Σw dx², Σw dx dy, Σw dy²
    for_neighbours(t, i, k.radius, k.inv2s2, k.max_d2, k.min_cos, reach, [&](std::size_t j, float w) {
        Vec3f d = t.position[j] - p;
        double dx = dot(d, frame.s), dy = dot(d, frame.t);
        m[0] += w; m[1] += w * dx; m[2] += w * dy; m[3] += w * dx * dx; m[4] += w * dx * dy; m[5] += w * dy * dy;
        nb.push_back({j, w, dx, dy});
    });
    if (!(m[0] > 0)) return;
    // Row 0 of the inverse of [[m0 m1 m2] [m1 m3 m4] [m2 m4 m5]] (symmetric).
    double c0 = m[3] * m[5] - m[4] * m[4], c1 = m[2] * m[4] - m[1] * m[5], c2 = m[1] * m[4] - m[2] * m[3];
    double det = m[0] * c0 + m[1] * c1 + m[2] * c2;
    // Well conditioned only when the neighbours spread in both directions: det / (m0 q²) is 1
    // for a full disc, ≈ 0.36 for a half disc, → 0 for a strip one texel wide.
    double q = 0.5 * (m[3] + m[5]);
    bool linear = q > 0 && det > 0.05 * m[0] * q * q;
    double r0 = linear ? c0 / det : 1.0 / m[0], r1 = linear ? c1 / det : 0.0, r2 = linear ? c2 / det : 0.0;
    for (const Neighbour& e : nb) f(e.j, double(e.w) * (r0 + r1 * e.dx + r2 * e.dy));
}

}  // namespace

std::vector<float> smoothing_gain(const atlas::TexelMap& texels, float sigma_texels) {
    std::vector<float> gain(texels.kind.size(), 1.0f);
    Kernel k = kernel(texel_world_size(texels), sigma_texels);
    if (!k.valid) return gain;
    parallel_for(texels.kind.size(), 4096, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i) {
            if (!on_surface(texels.kind[i])) continue;
            double sl2 = 0;
            equivalent_kernel(texels, i, k, nullptr, [&](std::size_t, double l) { sl2 += l * l; });
            gain[i] = sl2 > 0 ? float(std::max(1.0, 1.0 / std::sqrt(sl2))) : 1.0f;
        }
    });
    return gain;
}

image::Image smooth_on_surface(const image::Image& in, const atlas::TexelMap& texels, float sigma_texels,
                               const std::vector<float>* max_sigma) {
    const float h = texel_world_size(texels);
    if (!kernel(h, sigma_texels).valid) return in;
    image::Image out = in;
    const int n = texels.size;
    parallel_for(texels.kind.size(), 4096, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i) {
            if (!on_surface(texels.kind[i])) continue;
            Kernel k = kernel(h, sigma_texels, max_sigma ? (*max_sigma)[i] : INFINITY);
            if (!k.valid) continue;
            Vec3d sum{0, 0, 0};
            bool any = false;
            equivalent_kernel(texels, i, k, max_sigma, [&](std::size_t j, double l) {
                sum += Vec3d(in.rgb(int(j % std::size_t(n)), int(j / std::size_t(n)))) * l;
                any = true;
            });
            // A linear fit may extrapolate below zero next to a steep drop: irradiance is not negative.
            if (any) out.set_rgb(int(i % std::size_t(n)), int(i / std::size_t(n)), vmax(Color(sum), Color{0.0f}));
        }
    });
    return out;
}

}  // namespace delight::light
