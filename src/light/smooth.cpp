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

/// The local linear fit at texel i: value(i) = Σ l_j v_j, the equivalent kernel l of the
/// Gaussian-weighted least-squares plane v ≈ a + b·(x − x_i) in the tangent plane, a taken.
/// Unlike the plain weighted mean it has no first-order bias where the neighbourhood is one-sided
/// (chart edges, creases, contact with other objects); it falls back to the weighted mean where
/// the neighbours do not span the plane. l_j = w_j (r0 + r1 dx_j + r2 dy_j), so one pass over
/// the neighbours suffices: `acc(j, w, dx, dy)` gathers whatever sums the caller combines with
/// the returned (r0, r1, r2) (false: no neighbour).
template <class F>
bool local_fit(const atlas::TexelMap& t, std::size_t i, const Kernel& k, const std::vector<float>* reach, double r[3],
               F&& acc) {
    const Vec3f p = t.position[i];
    const Frame frame(t.normal[i]);
    double m[6] = {0, 0, 0, 0, 0, 0};  // Σw, Σw dx, Σw dy, Σw dx², Σw dx dy, Σw dy²
    for_neighbours(t, i, k.radius, k.inv2s2, k.max_d2, k.min_cos, reach, [&](std::size_t j, float w) {
        Vec3f d = t.position[j] - p;
        double dx = dot(d, frame.s), dy = dot(d, frame.t);
        m[0] += w; m[1] += w * dx; m[2] += w * dy; m[3] += w * dx * dx; m[4] += w * dx * dy; m[5] += w * dy * dy;
        acc(j, double(w), dx, dy);
    });
    if (!(m[0] > 0)) return false;
    // Row 0 of the inverse of [[m0 m1 m2] [m1 m3 m4] [m2 m4 m5]] (symmetric).
    double c0 = m[3] * m[5] - m[4] * m[4], c1 = m[2] * m[4] - m[1] * m[5], c2 = m[1] * m[4] - m[2] * m[3];
    double det = m[0] * c0 + m[1] * c1 + m[2] * c2;
    // Well conditioned only when the neighbours spread in both directions: det / (m0 q²) is 1
    // for a full disc, ≈ 0.36 for a half disc, → 0 for a strip one texel wide.
    double q = 0.5 * (m[3] + m[5]);
    bool linear = q > 0 && det > 0.05 * m[0] * q * q;
    r[0] = linear ? c0 / det : 1.0 / m[0];
    r[1] = linear ? c1 / det : 0.0;
    r[2] = linear ? c2 / det : 0.0;
    return true;
}

}  // namespace

std::vector<float> smoothing_gain(const atlas::TexelMap& texels, float sigma_texels) {
    std::vector<float> gain(texels.kind.size(), 1.0f);
    const float h = texel_world_size(texels);
    Kernel k = kernel(h, sigma_texels);
    if (!k.valid) return gain;
    auto exact = [&](std::size_t i) {
        // Σ l² = Σ w² (r0 + r1 dx + r2 dy)², from the w²-weighted moments.
        double q[6] = {0, 0, 0, 0, 0, 0}, r[3];
        bool any = local_fit(texels, i, k, nullptr, r, [&](std::size_t, double w, double dx, double dy) {
            double w2 = w * w;
            q[0] += w2; q[1] += w2 * dx; q[2] += w2 * dy; q[3] += w2 * dx * dx; q[4] += w2 * dx * dy; q[5] += w2 * dy * dy;
        });
        double sl2 = any ? r[0] * r[0] * q[0] + 2 * r[0] * r[1] * q[1] + 2 * r[0] * r[2] * q[2] + r[1] * r[1] * q[3] +
                               2 * r[1] * r[2] * q[4] + r[2] * r[2] * q[5]
                         : 0.0;
        return sl2 > 0 ? float(std::max(1.0, 1.0 / std::sqrt(sl2))) : 1.0f;
    };
    // The gain varies slowly (it is a property of the neighbourhood's shape): exact on every other
    // texel in x and y, elsewhere the least of the up to four such texels around that lie on the
    // same surface (normal within the kernel's cut, within 3 texels), exact where none does.
    const int n = texels.size;
    std::vector<uint8_t> done(gain.size(), 0);
    parallel_for(std::size_t(n + 1) / 2, 1, [&](std::size_t r0, std::size_t r1) {
        for (std::size_t r = r0; r < r1; ++r)
            for (int x = 0; x < n; x += 2) {
                std::size_t i = texels.index(x, int(2 * r));
                if (on_surface(texels.kind[i])) gain[i] = exact(i), done[i] = 1;
            }
    });
    parallel_for(std::size_t(n), 1, [&](std::size_t y0, std::size_t y1) {
        for (std::size_t y = y0; y < y1; ++y)
            for (int x = 0; x < n; ++x) {
                std::size_t i = texels.index(x, int(y));
                if (done[i] || !on_surface(texels.kind[i])) continue;
                float g = INFINITY;
                for (int yy = int(y) & ~1; yy <= (int(y) & ~1) + 2; yy += 2)
                    for (int xx = x & ~1; xx <= (x & ~1) + 2; xx += 2) {
                        if (xx >= n || yy >= n) continue;
                        std::size_t j = texels.index(xx, yy);
                        if (!done[j] || dot(texels.normal[j], texels.normal[i]) < k.min_cos) continue;
                        Vec3f d = texels.position[j] - texels.position[i];
                        if (dot(d, d) > 9.0f * h * h) continue;
                        g = std::min(g, gain[j]);
                    }
                gain[i] = std::isfinite(g) ? g : exact(i);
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
            Vec3d v0{0, 0, 0}, v1{0, 0, 0}, v2{0, 0, 0};  // Σ w v, Σ w v dx, Σ w v dy
            double r[3];
            bool any = local_fit(texels, i, k, max_sigma, r, [&](std::size_t j, double w, double dx, double dy) {
                Vec3d v = Vec3d(in.rgb(int(j % std::size_t(n)), int(j / std::size_t(n)))) * w;
                v0 += v;
                v1 += v * dx;
                v2 += v * dy;
            });
            // A linear fit may extrapolate below zero next to a steep drop: irradiance is not negative.
            if (any) {
                Vec3d sum = v0 * r[0] + v1 * r[1] + v2 * r[2];
                out.set_rgb(int(i % std::size_t(n)), int(i / std::size_t(n)), vmax(Color(sum), Color{0.0f}));
            }
        }
    });
    return out;
}

}  // namespace delight::light
