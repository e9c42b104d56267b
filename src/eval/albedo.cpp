// Recovered albedo textures against the true reflectances.
#include <cmath>
#include <memory>

#include <fmt/format.h>

#include "delight/atlas/atlas.h"
#include "delight/core/error.h"
#include "delight/eval/evaluate.h"
#include "delight/image/colour.h"

namespace delight::eval {

namespace {

/// True when both meshes have the same triangles in the same order at the same positions
/// (within `tol`), so that a (triangle, barycentrics) pair names the same point on both.
bool same_triangles(const scene::Mesh& a, const scene::Mesh& b, float tol) {
    if (a.triangles.size() != b.triangles.size()) return false;
    for (std::size_t t = 0; t < a.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) {
            Vec3f d = a.positions[a.triangles[t][k]] - b.positions[b.triangles[t][k]];
            if (std::abs(d.x) > tol || std::abs(d.y) > tol || std::abs(d.z) > tol) return false;
        }
    return true;
}

Vec2f interpolate_uv(const scene::Mesh& m, std::size_t t, float b1, float b2) {
    if (m.uvs.empty()) return {0.0f, 0.0f};  // as the tracer (and Mitsuba) without uvs
    const auto& tri = m.triangles[t];
    return m.uvs[tri[0]] * (1.0f - b1 - b2) + m.uvs[tri[1]] * b1 + m.uvs[tri[2]] * b2;
}

const scene::Texture& reflectance_of(const scene::Scene& s, const scene::Mesh& m) {
    static const scene::Texture kDefault = scene::Texture::constant(Color{0.5f});  // Mitsuba's default diffuse
    if (m.bsdf < 0 || std::size_t(m.bsdf) >= s.bsdfs.size()) return kDefault;
    return s.bsdfs[std::size_t(m.bsdf)].reflectance;
}

}  // namespace

ShapeAlbedo compare_albedo(const scene::Scene& recovered, std::size_t shape, const image::Image& coverage, int padding,
                           const scene::Scene& truth, const trace::Tracer* truth_tracer,
                           std::array<AlbedoAccumulators, 3>* pooled) {
    const scene::Mesh& mesh = recovered.meshes[shape];
    ShapeAlbedo out;
    out.id = mesh.id;
    const scene::Texture& tex = reflectance_of(recovered, mesh);
    if (!tex.is_bitmap || !tex.bitmap || tex.bitmap->empty())
        throw Error(ErrorKind::Input, mesh.loc, fmt::format("recovered shape '{}' has no albedo texture", mesh.id));
    const image::Image& bitmap = *tex.bitmap;
    const int n = bitmap.width();
    out.texture_size = n;
    if (bitmap.height() != n)
        throw Error(ErrorKind::Input, Location{tex.filename}, fmt::format("albedo texture is {}x{}, not square", n, bitmap.height()));
    if (coverage.width() != n || coverage.height() != n)
        throw Error(ErrorKind::Input, mesh.loc,
                    fmt::format("shape '{}': coverage map is {}x{} but its texture {}x{}", mesh.id, coverage.width(),
                                coverage.height(), n, n));

    std::size_t truth_index = truth.meshes.size();
    for (std::size_t i = 0; i < truth.meshes.size(); ++i)
        if (truth.meshes[i].id == mesh.id) truth_index = i;
    if (truth_index == truth.meshes.size())
        throw Error(ErrorKind::Input, Location{truth.path}, fmt::format("the truth has no shape '{}'", mesh.id));
    const scene::Mesh& tmesh = truth.meshes[truth_index];
    const scene::Texture& ttex = reflectance_of(truth, tmesh);

    // The recovered mesh's own uvs are the atlas: rasterise them as `recover` did.
    atlas::AtlasOptions ao;
    ao.padding = padding;
    ao.texture_size = n;
    ao.keep_uvs = true;
    atlas::Atlas at = atlas::build_atlas(mesh, n, ao);
    atlas::TexelMap tm = atlas::build_texel_map(mesh, at, padding);

    Bounds3 bb = tmesh.bounds();
    const float diag = bb.valid() ? length(bb.extent()) : 1.0f;
    const bool match = same_triangles(mesh, tmesh, 1e-5f * diag + 1e-7f);
    out.match = match ? "triangles" : "rays";
    std::unique_ptr<trace::Tracer> own_tracer;
    if (!match && !truth_tracer) {
        own_tracer = std::make_unique<trace::Tracer>(truth);
        truth_tracer = own_tracer.get();
    }
    const float delta = 1e-3f * diag;  // how far off the truth surface a recovered point may lie

    std::array<AlbedoAccumulators, 3> acc;  // observed, filled, unfilled
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            std::size_t i = tm.index(x, y);
            if (tm.kind[i] != atlas::TexelKind::Inside && tm.kind[i] != atlas::TexelKind::Border) continue;
            Vec2f uv;
            if (match) {
                uv = interpolate_uv(tmesh, std::size_t(tm.triangle[i]), tm.bary[i].x, tm.bary[i].y);
            } else {
                // The nearest point of the truth shape along ±normal, within delta.
                const Vec3f p = tm.position[i], nrm = mesh.face_normal(std::size_t(tm.triangle[i]));
                trace::Hit best;
                float best_d = INFINITY;
                for (float side : {1.0f, -1.0f}) {
                    trace::TRay r{p + nrm * (side * delta), nrm * (-side), 0.0f, 2.0f * delta};
                    trace::Hit h = truth_tracer->intersect(r);
                    if (h.valid && h.shape == truth_index && std::abs(h.t - delta) < best_d) {
                        best = h;
                        best_d = std::abs(h.t - delta);
                    }
                }
                if (!best.valid) {
                    ++out.unmatched;
                    continue;
                }
                uv = best.uv;
            }
            const Color truth_rho = ttex.eval(uv);
            const Color rec = bitmap.rgb(x, y);  // what Mitsuba reads at the texel centre (bilinear, raw)
            int state = int(std::lround(coverage.at(x, y, 0)));
            AlbedoAccumulators& a = acc[state == int(Coverage::Observed) ? 0 : (state == int(Coverage::Filled) ? 1 : 2)];
            ++a.texels;
            for (int c = 0; c < 3; ++c) a.channel[c].add(rec[c], truth_rho[c]);
            a.channel[3].add(image::luminance709(Vec3d(rec)), image::luminance709(Vec3d(truth_rho)));
        }
    out.observed = acc[0].group();
    out.filled = acc[1].group();
    out.unfilled = acc[2].group();
    if (pooled)
        for (int k = 0; k < 3; ++k) (*pooled)[k].merge(acc[k]);
    return out;
}

}  // namespace delight::eval
