// Observed radiance per texel: every camera that sees the texel's surface point contributes the
// image value there; samples are fused per texel.
#include "delight/bake/bake.h"

#include <algorithm>
#include <cmath>
#include <span>

#include "delight/core/parallel.h"
#include "delight/image/filters.h"

namespace delight::bake {

void BakeStats::add(const BakeStats& o) {
    texels += o.texels; observed += o.observed; holes += o.holes; samples += o.samples;
    backfacing += o.backfacing; outside += o.outside; occluded += o.occluded; mixed += o.mixed; invalid += o.invalid;
}

PixelOwners pixel_owners(const scene::Scene& scene, const trace::Tracer& tracer, std::size_t sensor, float crease_cos,
                         int dilation) {
    const auto& cam = scene.sensors[sensor].camera;
    const int w = scene.sensors[sensor].width(), h = scene.sensors[sensor].height();
    struct Probe { int32_t shape; Vec3f ng; };
    // One row of probes (x = x0, x0 + 1, …, count of them, at height y) as one Embree stream
    // flagged coherent: a row of a camera's rays is what packets are made for (cheap hit
    // records: the shape and the geometric normal are all a probe keeps).
    auto probe_row = [&](double x0, double y, int count, Probe* out) {
        thread_local std::vector<trace::TRay> rays;
        thread_local std::vector<trace::Hit> hits;
        rays.resize(std::size_t(count));
        hits.resize(std::size_t(count));
        for (int x = 0; x < count; ++x) {
            scene::Ray r = cam.ray({x0 + x, y});
            rays[std::size_t(x)] = trace::TRay{Vec3f(r.o), Vec3f(r.d), float(r.tmin), float(r.tmax)};
        }
        tracer.intersect(std::span<const trace::TRay>(rays), std::span<trace::Hit>(hits), false, true);
        for (int x = 0; x < count; ++x) {
            const trace::Hit& hit = hits[std::size_t(x)];
            out[x] = hit.valid ? Probe{int32_t(hit.shape), hit.ng} : Probe{-2, Vec3f{0, 0, 0}};
        }
    };
    std::vector<Probe> corners(std::size_t(w + 1) * (h + 1));
    parallel_for(std::size_t(h + 1), 8, [&](std::size_t y0, std::size_t y1) {
        for (std::size_t y = y0; y < y1; ++y) probe_row(0.0, double(y), w + 1, &corners[y * (w + 1)]);
    });
    PixelOwners out;
    out.width = w;
    out.height = h;
    out.shape.assign(std::size_t(w) * h, -2);
    parallel_for(std::size_t(h), 8, [&](std::size_t y0, std::size_t y1) {
        std::vector<Probe> centre(static_cast<std::size_t>(w));
        for (std::size_t y = y0; y < y1; ++y) {
            probe_row(0.5, double(y) + 0.5, w, centre.data());
            for (int x = 0; x < w; ++x) {
                const Probe& c = centre[std::size_t(x)];
                int32_t owner = c.shape;
                for (int k = 0; k < 4 && owner >= 0; ++k) {
                    const Probe& p = corners[(y + (k >> 1)) * (w + 1) + x + (k & 1)];
                    if (p.shape != c.shape || dot(p.ng, c.ng) < crease_cos) owner = -1;
                }
                out.shape[y * w + x] = owner;
            }
        }
    });
    // A sliver of another shape (a corner of a bright emitter) can poke into a pixel between its
    // probes; the neighbouring pixel it comes from is mixed, so mixed pixels grow by `dilation`.
    for (int step = 0; step < dilation; ++step) {
        std::vector<int32_t> grown = out.shape;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                if (out.shape[std::size_t(y) * w + x] < 0) continue;
                bool near_mixed = false;
                for (int dy = -1; dy <= 1 && !near_mixed; ++dy)
                    for (int dx = -1; dx <= 1 && !near_mixed; ++dx) {
                        int xx = x + dx, yy = y + dy;
                        near_mixed = xx >= 0 && yy >= 0 && xx < w && yy < h && out.shape[std::size_t(yy) * w + xx] == -1;
                    }
                if (near_mixed) grown[std::size_t(y) * w + x] = -1;
            }
        out.shape.swap(grown);
    }
    return out;
}

namespace {

struct Sample {
    Color value;
    float weight;
};

/// Barycentrics of a point given in texel units of the atlas, clamped into the triangle.
Vec2f texel_point_bary(const atlas::Atlas& at, std::size_t t, int size, double x, double y) {
    const auto& tri = at.triangles[t];
    Vec2d a = Vec2d(at.uvs[tri[0]]) * double(size), b = Vec2d(at.uvs[tri[1]]) * double(size), c = Vec2d(at.uvs[tri[2]]) * double(size);
    double det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
    if (std::abs(det) < 1e-14) return {1.0f / 3, 1.0f / 3};
    double b1 = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / det;
    double b2 = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
    // Clamp into the triangle (sub-points of border texels may fall outside it).
    b1 = std::max(0.0, b1);
    b2 = std::max(0.0, b2);
    double s = b1 + b2;
    if (s > 1.0) { b1 /= s; b2 /= s; }
    return {float(b1), float(b2)};
}

Color fuse(std::vector<Sample>& s, Fusion mode, float trim, Color* variance) {
    auto weighted = [&](std::size_t lo, std::size_t hi) {
        Vec3d sum{0, 0, 0};
        double wsum = 0;
        for (std::size_t i = lo; i < hi; ++i) { sum += Vec3d(s[i].value) * double(s[i].weight); wsum += s[i].weight; }
        Vec3d mean = sum / wsum;
        Vec3d var{0, 0, 0};
        for (std::size_t i = lo; i < hi; ++i) {
            Vec3d d = Vec3d(s[i].value) - mean;
            var += d * d * double(s[i].weight);
        }
        *variance = Color(var / wsum);
        return Color(mean);
    };
    if (mode == Fusion::WeightedMean || s.size() < 3) return weighted(0, s.size());
    std::sort(s.begin(), s.end(), [](const Sample& a, const Sample& b) { return image::luminance(a.value) < image::luminance(b.value); });
    if (mode == Fusion::TrimmedMean) {
        std::size_t drop = std::size_t(std::floor(trim * float(s.size())));
        if (2 * drop >= s.size()) drop = (s.size() - 1) / 2;
        return weighted(drop, s.size() - drop);
    }
    // Median per channel; the variance stays the spread of all samples.
    weighted(0, s.size());
    Color med;
    std::vector<float> v(s.size());
    for (int c = 0; c < 3; ++c) {
        for (std::size_t i = 0; i < s.size(); ++i) v[i] = s[i].value[c];
        std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
        float hi = v[v.size() / 2];
        if (v.size() % 2 == 0) {
            float lo = *std::max_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2));
            med[c] = 0.5f * (lo + hi);
        } else {
            med[c] = hi;
        }
    }
    return med;
}

}  // namespace

std::size_t choose_sides(const scene::Scene& scene, std::size_t shape, atlas::TexelMap& texels, const std::vector<Capture>& captures,
                         const std::vector<PixelOwners>& owners) {
    const scene::Mesh& mesh = scene.meshes[shape];
    if (!(mesh.bsdf >= 0 && scene.bsdfs[std::size_t(mesh.bsdf)].twosided)) return 0;
    std::vector<uint8_t> turned(texels.kind.size(), 0);
    parallel_for(texels.kind.size(), 4096, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) {
            if (texels.kind[i] != atlas::TexelKind::Inside && texels.kind[i] != atlas::TexelKind::Border) continue;
            const Vec3f p = texels.position[i], ns = texels.normal[i];
            // [seen][side]: over the cameras whose pixel there shows this shape (or a mix, at a silhouette
            // or crease), and over all it projects into (what decides where no camera sees it).
            double sum[2][2] = {};
            for (std::size_t k = 0; k < captures.size(); ++k) {
                const Capture& cap = captures[k];
                const auto& cam = scene.sensors[cap.sensor].camera;
                Vec2d px;
                if (!cam.project(Vec3d(p), &px) || !cam.inside(px)) continue;
                const Vec3f to = Vec3f(cam.position()) - p;
                const float d2 = dot(to, to);
                if (!(d2 > 0.0f)) continue;
                const float c = dot(ns, to) / std::sqrt(d2);
                const double w = double(std::abs(c)) / double(d2);
                bool seen = owners.empty();
                if (!seen) {  // another shape (or nothing) in the pixel: this camera does not see the texel; a mixed pixel may
                    const PixelOwners& ow = owners[k];
                    const int ix = std::clamp(int(px.x), 0, ow.width - 1), iy = std::clamp(int(px.y), 0, ow.height - 1);
                    const int32_t owner = ow.shape[std::size_t(iy) * std::size_t(ow.width) + std::size_t(ix)];
                    seen = owner == int32_t(shape) || owner == -1;
                }
                sum[1][c > 0.0f ? 0 : 1] += w;
                if (seen) sum[0][c > 0.0f ? 0 : 1] += w;
            }
            const double* s = sum[0][0] + sum[0][1] > 0.0 ? sum[0] : sum[1];
            const double front = s[0], back = s[1];
            turned[i] = back > front ? 1 : 0;
        }
    });
    std::size_t n = 0;
    for (std::size_t i = 0; i < turned.size(); ++i)
        if (turned[i]) {
            texels.normal[i] = -texels.normal[i];
            ++n;
        }
    texels.sided = true;
    return n;
}

RadianceMap bake_radiance(const scene::Scene& scene, const trace::Tracer& tracer, std::size_t shape, const atlas::Atlas& atlas,
                          const atlas::TexelMap& texels, const std::vector<Capture>& captures,
                          const std::vector<PixelOwners>& owners, const BakeOptions& o, BakeStats* stats_out) {
    const scene::Mesh& mesh = scene.meshes[shape];
    const bool twosided = mesh.bsdf >= 0 && scene.bsdfs[std::size_t(mesh.bsdf)].twosided;
    const int n = texels.size;
    RadianceMap map;
    map.size = n;
    map.radiance = image::Image(n, n, 3);
    map.variance = image::Image(n, n, 3);
    map.count = image::Image(n, n, 1);
    map.state.assign(std::size_t(n) * n, TexelState::Empty);

    std::vector<BakeStats> row_stats(static_cast<std::size_t>(n));
    // A row at a time: every usable sub-point of every texel and camera first (its pixel value
    // and its ray back to the camera), then all the row's rays as one Embree stream ordered by
    // camera and flagged coherent (rays from neighbouring texels converging on one camera are
    // what packets are made for), then the sums per texel and camera in the order made.
    struct Cell {      // one texel and camera
        Vec3d sum{0, 0, 0};
        int used = 0, tried = 0;
        float weight = 0.0f;
        uint32_t texel = 0;  // x in the row
    };
    struct Candidate {  // one sub-point whose pixel is usable: counts if its ray reaches the camera
        Vec3d value;
        uint32_t cell;
    };
    parallel_for(std::size_t(n), 1, [&](std::size_t y0, std::size_t y1) {
        std::vector<Sample> samples;
        std::vector<Cell> cells;
        std::vector<Candidate> cands;
        std::vector<uint32_t> cand_camera, camera_start, slot_of;
        std::vector<trace::TRay> cand_rays, rays;
        std::vector<uint8_t> hidden;
        std::vector<uint32_t> first_cell(std::size_t(n) + 1);
        for (std::size_t y = y0; y < y1; ++y) {
            BakeStats& st = row_stats[y];
            cells.clear();
            cands.clear();
            cand_camera.clear();
            cand_rays.clear();
            for (int x = 0; x < n; ++x) {
                first_cell[std::size_t(x)] = uint32_t(cells.size());
                std::size_t i = texels.index(x, int(y));
                atlas::TexelKind kind = texels.kind[i];
                if (kind == atlas::TexelKind::Gutter) map.state[i] = TexelState::Gutter;
                if (kind != atlas::TexelKind::Inside && kind != atlas::TexelKind::Border) continue;
                ++st.texels;
                const std::size_t tri = std::size_t(texels.triangle[i]);
                const auto& vi = mesh.triangles[tri];
                Vec3f ng = mesh.face_normal(tri);
                Vec3f ns = texels.normal[i];
                if (twosided && dot(ng, ns) < 0.0f) ng = -ng;  // recovered on its back (choose_sides)
                Vec3f p = texels.position[i];
                float side_len = std::sqrt(std::max(texels.area[i], 0.0f));
                for (std::size_t c = 0; c < captures.size(); ++c) {
                    const Capture& cap = captures[c];
                    const auto& cam = scene.sensors[cap.sensor].camera;
                    Vec3f o_cam = Vec3f(cam.position());
                    Vec3f to = o_cam - p;
                    float dist = length(to);
                    if (!(dist > 0)) continue;
                    Vec3f wdir = to / dist;
                    float cos_g = dot(ng, wdir), cos_s = dot(ns, wdir);
                    if (cos_g <= 0 || cos_s <= 0) { ++st.backfacing; continue; }
                    // Sub-points so that no pixel the texel covers is skipped (no aliasing).
                    double footprint = dist * cam.pixel_angle();
                    int k = std::clamp(int(std::ceil(side_len / footprint)), 1, o.max_supersample);
                    Cell cell;
                    cell.texel = uint32_t(x);
                    // Weight: viewing cosine × sharpness of the pixel footprint on the surface.
                    cell.weight = cos_g * cos_g / float(footprint * footprint);
                    const uint32_t cell_index = uint32_t(cells.size());
                    for (int sy = 0; sy < k; ++sy)
                        for (int sx = 0; sx < k; ++sx) {
                            ++cell.tried;
                            Vec3f q = p;
                            if (k > 1) {
                                Vec2f b = texel_point_bary(atlas, tri, n, x + (sx + 0.5) / k, double(y) + (sy + 0.5) / k);
                                q = mesh.positions[vi[0]] * (1 - b.x - b.y) + mesh.positions[vi[1]] * b.x + mesh.positions[vi[2]] * b.y;
                            }
                            Vec2d px;
                            if (!cam.project(Vec3d(q), &px) || !cam.inside(px)) { ++st.outside; continue; }
                            // Bilinear reconstruction between pixel centres: exact for a radiance that
                            // varies linearly across the pixels; the nearest pixel where a neighbour is unusable.
                            const int iw = cap.image.width(), ih = cap.image.height();
                            int ix = std::min(int(px.x), iw - 1), iy = std::min(int(px.y), ih - 1);
                            auto usable = [&](int xx, int yy) {
                                std::size_t pix = std::size_t(yy) * iw + xx;
                                return cap.valid[pix] && (owners.empty() || owners[c].shape[pix] == int32_t(shape));
                            };
                            std::size_t pix = std::size_t(iy) * iw + ix;
                            if (!cap.valid[pix]) { ++st.invalid; continue; }
                            if (!owners.empty() && owners[c].shape[pix] != int32_t(shape)) {
                                // Another shape fills the pixel: hidden from this camera; none does: mixed.
                                ++(owners[c].shape[pix] >= 0 ? st.occluded : st.mixed);
                                continue;
                            }
                            double fx = px.x - 0.5, fy = px.y - 0.5;
                            int x0 = int(std::floor(fx)), y0i = int(std::floor(fy));
                            double wx = fx - x0, wy = fy - y0i;
                            int xa = std::clamp(x0, 0, iw - 1), xb = std::clamp(x0 + 1, 0, iw - 1);
                            int ya = std::clamp(y0i, 0, ih - 1), yb = std::clamp(y0i + 1, 0, ih - 1);
                            Vec3d value;
                            if (usable(xa, ya) && usable(xb, ya) && usable(xa, yb) && usable(xb, yb)) {
                                value = (Vec3d(cap.image.rgb(xa, ya)) * (1 - wx) + Vec3d(cap.image.rgb(xb, ya)) * wx) * (1 - wy) +
                                        (Vec3d(cap.image.rgb(xa, yb)) * (1 - wx) + Vec3d(cap.image.rgb(xb, yb)) * wx) * wy;
                            } else {
                                value = Vec3d(cap.image.rgb(ix, iy));
                            }
                            Vec3f qd = o_cam - q;
                            float qdist = length(qd);
                            Vec3f dir = qd / qdist;
                            cands.push_back({value, cell_index});
                            cand_camera.push_back(uint32_t(c));
                            cand_rays.push_back({trace::Tracer::offset_origin(q, ng, dir), dir, 0.0f, qdist * (1.0f - 1e-4f)});
                        }
                    cells.push_back(cell);
                }
            }
            first_cell[std::size_t(n)] = uint32_t(cells.size());
            // The row's rays camera by camera (a counting sort, stable), traced as one stream.
            camera_start.assign(captures.size() + 1, 0);
            for (uint32_t c : cand_camera) ++camera_start[c + 1];
            for (std::size_t c = 1; c < camera_start.size(); ++c) camera_start[c] += camera_start[c - 1];
            slot_of.resize(cands.size());
            rays.resize(cands.size());
            for (std::size_t j = 0; j < cands.size(); ++j) {
                slot_of[j] = camera_start[cand_camera[j]]++;
                rays[slot_of[j]] = cand_rays[j];
            }
            hidden.resize(cands.size());
            tracer.occluded(std::span<const trace::TRay>(rays), std::span<uint8_t>(hidden), true);
            for (std::size_t j = 0; j < cands.size(); ++j) {
                if (hidden[slot_of[j]]) { ++st.occluded; continue; }
                Cell& cell = cells[cands[j].cell];
                cell.sum += cands[j].value;
                ++cell.used;
            }
            for (int x = 0; x < n; ++x) {
                std::size_t i = texels.index(x, int(y));
                atlas::TexelKind kind = texels.kind[i];
                if (kind != atlas::TexelKind::Inside && kind != atlas::TexelKind::Border) continue;
                samples.clear();
                for (uint32_t ci = first_cell[std::size_t(x)]; ci < first_cell[std::size_t(x) + 1]; ++ci) {
                    const Cell& cell = cells[ci];
                    // A camera counts when at least half of the texel's sub-points were usable there.
                    if (cell.used == 0 || 2 * cell.used < cell.tried) continue;
                    samples.push_back({Color(cell.sum / double(cell.used)), cell.weight});
                    ++st.samples;
                }
                if (samples.empty()) { ++st.holes; continue; }
                Color var;
                Color mean = fuse(samples, o.fusion, o.trim, &var);
                map.radiance.set_rgb(x, int(y), mean);
                map.variance.set_rgb(x, int(y), var);
                map.count.at(x, int(y), 0) = float(samples.size());
                map.state[i] = TexelState::Observed;
                ++st.observed;
            }
        }
    });
    if (stats_out) {
        BakeStats total;
        for (const auto& s : row_stats) total.add(s);
        *stats_out = total;
    }
    return map;
}

bool next_to_emitter(const scene::Scene& scene, std::size_t shape) {
    Bounds3 all;
    for (const auto& m : scene.meshes) {
        Bounds3 b = m.bounds();
        if (b.valid()) { all.expand(b.lo); all.expand(b.hi); }
    }
    float margin = 0.02f * length(all.extent());
    Bounds3 b = scene.meshes[shape].bounds();
    for (const auto& m : scene.meshes) {
        if (m.emitter < 0 || &m == &scene.meshes[shape]) continue;
        Bounds3 e = m.bounds();
        bool apart = false;
        for (int a = 0; a < 3; ++a)
            apart |= e.lo[a] > b.hi[a] + margin || b.lo[a] > e.hi[a] + margin;
        if (!apart) return true;
    }
    return false;
}

void fill_holes(RadianceMap& map, const atlas::TexelMap& texels, const BakeOptions& o, bool near_emitter, int gutter) {
    const std::size_t count = map.state.size();
    std::vector<uint8_t> known(count, 0);
    for (std::size_t i = 0; i < count; ++i) known[i] = map.state[i] == TexelState::Observed;
    if (o.median_radius > 0 && near_emitter) image::masked_median(map.radiance, known, known, o.median_radius);
    if (o.hole_fill == HoleFill::Inpaint) {
        // Where the whole solve would be slow (an atlas of thousands of small charts), only the
        // holes and the gutter ring next to the charts (bilinear lookups at a chart's edge read it)
        // are solved; the rest of the gutter and the empty space get their nearest observed values.
        const std::vector<uint8_t> needed = atlas::lookup_texels(texels);
        image::inpaint(map.radiance, known, 3.0, &needed);
        for (std::size_t i = 0; i < count; ++i) {
            auto kind = texels.kind[i];
            if (!known[i] && (kind == atlas::TexelKind::Inside || kind == atlas::TexelKind::Border))
                map.state[i] = TexelState::Filled;
        }
    } else {
        // Holes stay black; only the gutters around observed texels are dilated.
        std::vector<uint8_t> grown = known;
        image::dilate(map.radiance, grown, gutter);
        for (std::size_t i = 0; i < count; ++i) {
            auto kind = texels.kind[i];
            if (grown[i] && !known[i] && (kind == atlas::TexelKind::Inside || kind == atlas::TexelKind::Border)) {
                map.radiance.set_rgb(int(i % std::size_t(map.size)), int(i / std::size_t(map.size)), Color{0.0f});
            }
        }
    }
}

}  // namespace delight::bake
