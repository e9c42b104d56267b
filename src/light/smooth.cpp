// Smoothing of a slowly varying per-texel quantity (the indirect irradiance) over the surface.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "delight/core/parallel.h"
#include "delight/core/simd.h"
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

/// Eight floats at a time (delight/core/simd.h: AVX2 where built for it, else pairs of SSE or NEON
/// registers). Eight lanes instead of four: cbox's 7 shapes at 256², σ = 3 texels, 0.80 → 0.59 s
/// on a 2-core Xeon (`bench_irradiance --size 256 --only smooth`), the same sums to 9 digits.
using simd::hsum;
using simd::load8;
using simd::v8f;
using simd::v8i;

/// exp(−x) for x ∈ [0, 4.5] (the kernel is cut at 3σ, x = d² / 2σ² ≤ 4.5) as (e^(−x/8))⁸, the
/// inner exponential by its degree-7 Taylor polynomial: relative error < 4e-6, no table, eight
/// at a time. Lanes beyond 4.5 are garbage that the caller masks out.
inline v8f exp_neg(v8f x) {
    const v8f y = x * 0.125f;
    v8f e = 1.0f - y * (1.0f / 7);
    e = 1.0f - y * (1.0f / 6) * e;
    e = 1.0f - y * (1.0f / 5) * e;
    e = 1.0f - y * (1.0f / 4) * e;
    e = 1.0f - y * (1.0f / 3) * e;
    e = 1.0f - y * (1.0f / 2) * e;
    e = 1.0f - y * e;
    e *= e;
    e *= e;
    return e * e;
}

/// The texel map as structure-of-arrays floats, rows padded to a multiple of eight columns plus
/// eight (off-surface, weight 0), so that a row of neighbours is whole vectors in every quantity:
/// positions, normals, 1 on the surface / 0 elsewhere, 9 × reach² (the squared world distance
/// within which a texel lets others average it) and, for smoothing, the RGB values.
struct Soa {
    int n = 0, stride = 0;
    std::vector<float> px, py, pz, nx, ny, nz, on, reach9, r, g, b;
    Soa(const atlas::TexelMap& t, const std::vector<float>* reach, const image::Image* values) : n(t.size) {
        stride = (n + 7) / 8 * 8 + 8;
        const std::size_t m = std::size_t(stride) * std::size_t(n);
        for (auto* v : {&px, &py, &pz, &nx, &ny, &nz, &on}) v->assign(m, 0.0f);
        reach9.assign(m, INFINITY);
        if (values)
            for (auto* v : {&r, &g, &b}) v->assign(m, 0.0f);
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const std::size_t i = t.index(x, y), o = std::size_t(y) * std::size_t(stride) + std::size_t(x);
                if (!on_surface(t.kind[i])) continue;
                px[o] = t.position[i].x, py[o] = t.position[i].y, pz[o] = t.position[i].z;
                nx[o] = t.normal[i].x, ny[o] = t.normal[i].y, nz[o] = t.normal[i].z;
                on[o] = 1.0f;
                if (reach) reach9[o] = 9.0f * (*reach)[i] * (*reach)[i];
                if (values) {
                    const Color c = values->rgb(x, y);
                    r[o] = c.x, g[o] = c.y, b[o] = c.z;
                }
            }
    }
};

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

/// Sums over the neighbours j of surface texel i that the smoothing averages (within `radius`
/// texels, within the cut at 3σ, normal within the kernel's cone, and i within 3 × j's own reach,
/// so that a texel whose E_i bends close by, a light's back a hair away, is not spread into its
/// neighbours), with weights w_j and tangent-plane offsets (dx, dy): the moments m = Σ w (1, dx,
/// dy, dx², dx dy, dy²); with values, v = Σ w · (value − value_i) (1, dx, dy) per channel; without,
/// q = the moments of w² (for the gain). Eight neighbours at a time; reduced once at the end.
struct Sums {
    float m[6] = {0, 0, 0, 0, 0, 0};
    float v[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    float q[6] = {0, 0, 0, 0, 0, 0};
};
void neighbour_sums(const atlas::TexelMap& t, const Soa& a, std::size_t i, const Kernel& k, bool values, Sums& out) {
    const int n = t.size;
    const int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
    const Vec3f p = t.position[i], nr = t.normal[i];
    const Frame f(nr);
    const float inv2s2 = k.inv2s2, max_d2 = k.max_d2, min_cos = k.min_cos;
    v8f acc[15];
    for (v8f& v : acc) v = v8f{};
    // Values relative to texel i's own (added back by the caller): smaller summands, so the float
    // sums lose less to the linear fit's cancellations.
    const std::size_t self = std::size_t(y) * std::size_t(a.stride) + std::size_t(x);
    const float cr = values ? a.r[self] : 0.0f, cg = values ? a.g[self] : 0.0f, cb = values ? a.b[self] : 0.0f;
    for (int dy = -k.radius; dy <= k.radius; ++dy) {
        const int yy = y + dy;
        if (yy < 0 || yy >= n) continue;
        const int x0 = std::max(x - k.radius, 0), x1 = std::min(x + k.radius, n - 1);
        const std::size_t row = std::size_t(yy) * std::size_t(a.stride);
        for (int xx = x0; xx <= x1; xx += 8) {  // up to 7 lanes past x1: padding or beyond the radius
            const std::size_t o = row + std::size_t(xx);
            const v8f ex = load8(&a.px[o]) - p.x, ey = load8(&a.py[o]) - p.y, ez = load8(&a.pz[o]) - p.z;
            const v8f d2 = ex * ex + ey * ey + ez * ez;
            const v8f c = load8(&a.nx[o]) * nr.x + load8(&a.ny[o]) * nr.y + load8(&a.nz[o]) * nr.z;
            const v8i lane = v8i{0, 1, 2, 3, 4, 5, 6, 7} + xx;
            const v8i ok = (load8(&a.on[o]) > 0.0f) & (d2 <= max_d2) & (c >= min_cos) & (d2 <= load8(&a.reach9[o])) & (lane <= x1);
            const v8f w = (v8f)((v8i)exp_neg(d2 * inv2s2) & ok);
            const v8f dx = ex * f.s.x + ey * f.s.y + ez * f.s.z, dyv = ex * f.t.x + ey * f.t.y + ez * f.t.z;
            const v8f wx = w * dx, wy = w * dyv;
            acc[0] += w; acc[1] += wx; acc[2] += wy; acc[3] += wx * dx; acc[4] += wx * dyv; acc[5] += wy * dyv;
            if (values) {
                const v8f vr = load8(&a.r[o]) - cr, vg = load8(&a.g[o]) - cg, vb = load8(&a.b[o]) - cb;
                acc[6] += w * vr; acc[7] += w * vg; acc[8] += w * vb;
                acc[9] += wx * vr; acc[10] += wx * vg; acc[11] += wx * vb;
                acc[12] += wy * vr; acc[13] += wy * vg; acc[14] += wy * vb;
            } else {
                const v8f w2 = w * w, w2x = w2 * dx, w2y = w2 * dyv;
                acc[6] += w2; acc[7] += w2x; acc[8] += w2y; acc[9] += w2x * dx; acc[10] += w2x * dyv; acc[11] += w2y * dyv;
            }
        }
    }
    for (int j = 0; j < 6; ++j) out.m[j] = hsum(acc[j]);
    if (values)
        for (int j = 0; j < 9; ++j) out.v[j] = hsum(acc[6 + j]);
    else
        for (int j = 0; j < 6; ++j) out.q[j] = hsum(acc[6 + j]);
}

/// The local linear fit at texel i from its moments: value(i) = Σ l_j v_j, the equivalent kernel
/// l of the Gaussian-weighted least-squares plane v ≈ a + b·(x − x_i) in the tangent plane, a
/// taken. Unlike the plain weighted mean it has no first-order bias where the neighbourhood is
/// one-sided (chart edges, creases, contact with other objects); it falls back to the weighted
/// mean where the neighbours do not span the plane. l_j = w_j (r0 + r1 dx_j + r2 dy_j), so one
/// pass over the neighbours suffices (false: no neighbour).
bool local_fit(const float (&mf)[6], double r[3]) {
    const double m[6] = {mf[0], mf[1], mf[2], mf[3], mf[4], mf[5]};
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
    const Soa soa(texels, nullptr, nullptr);
    auto exact = [&](std::size_t i) {
        // Σ l² = Σ w² (r0 + r1 dx + r2 dy)², from the w²-weighted moments.
        Sums sums;
        neighbour_sums(texels, soa, i, k, false, sums);
        double r[3];
        const double q[6] = {sums.q[0], sums.q[1], sums.q[2], sums.q[3], sums.q[4], sums.q[5]};
        bool any = local_fit(sums.m, r);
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
                               const std::vector<float>* max_sigma, bool signed_values) {
    const float h = texel_world_size(texels);
    if (!kernel(h, sigma_texels).valid) return in;
    image::Image out = in;
    const int n = texels.size;
    const Soa soa(texels, max_sigma, &in);
    parallel_for(texels.kind.size(), 4096, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i) {
            if (!on_surface(texels.kind[i])) continue;
            Kernel k = kernel(h, sigma_texels, max_sigma ? (*max_sigma)[i] : INFINITY);
            if (!k.valid) continue;
            Sums sums;
            neighbour_sums(texels, soa, i, k, true, sums);
            double r[3];
            // A linear fit may extrapolate below zero next to a steep drop: irradiance is not
            // negative (a signed correction may be).
            if (local_fit(sums.m, r)) {
                const float* v = sums.v;
                // Σ l_j v_j = v_i Σ l_j + Σ l_j (v_j − v_i), Σ l_j = r · (m0, m1, m2) (1 but for rounding).
                const double sum_l = r[0] * sums.m[0] + r[1] * sums.m[1] + r[2] * sums.m[2];
                const int x = int(i % std::size_t(n)), y = int(i / std::size_t(n));
                Vec3d sum = Vec3d(in.rgb(x, y)) * sum_l + Vec3d(v[0], v[1], v[2]) * r[0] + Vec3d(v[3], v[4], v[5]) * r[1] +
                            Vec3d(v[6], v[7], v[8]) * r[2];
                out.set_rgb(x, y, signed_values ? Color(sum) : vmax(Color(sum), Color{0.0f}));
            }
        }
    });
    return out;
}

}  // namespace delight::light
