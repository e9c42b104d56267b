// The one place that includes xatlas: per-shape charts and packing, and the texture size rule.
#include "delight/atlas/atlas.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>

#include <fmt/format.h>
#include <xatlas.h>

#include "delight/core/error.h"
#include "delight/core/log.h"
#include "delight/core/progress.h"

namespace delight::atlas {

int choose_texture_size(const scene::Mesh& mesh, const std::vector<scene::Sensor>& sensors, const AtlasOptions& o,
                        std::string* reason) {
    if (o.texture_size > 0) {
        if (reason) *reason = fmt::format("fixed by --texture-size {}", o.texture_size);
        return o.texture_size;
    }
    double area = mesh.area();
    Vec3d c = Vec3d(mesh.bounds().center());
    double best_density = 0.0;
    std::string best_sensor;
    const Bounds3 box = mesh.bounds();
    for (std::size_t i = 0; i < sensors.size(); ++i) {
        const auto& cam = sensors[i].camera;
        // Only cameras that can see the object count: one right beside it that looks away
        // would otherwise ask for the largest texture (its distance to the centre is small).
        bool sees = false;
        for (int k = 0; k < 9 && !sees; ++k) {
            Vec3d q = k == 8 ? c : Vec3d{(k & 1) ? box.hi.x : box.lo.x, (k & 2) ? box.hi.y : box.lo.y, (k & 4) ? box.hi.z : box.lo.z};
            Vec2d px;
            sees = cam.project(q, &px) && cam.inside(px);
        }
        if (!sees) continue;
        double d = length(cam.position() - c);
        // Footprint of one pixel at distance d: s = 2 d tan(x_fov/2) / W (square pixels).
        double s = d * cam.pixel_angle();
        if (!(s > 0)) continue;
        double density = 1.0 / (s * s);
        if (density > best_density) {
            best_density = density;
            best_sensor = sensors[i].id.empty() ? fmt::format("#{}", i) : sensors[i].id;
        }
    }
    double raw = std::sqrt(area * best_density);
    int size = int(std::lround(std::clamp(raw, double(o.min_size), double(o.max_size))));
    if (reason) {
        if (best_density == 0.0)
            *reason = fmt::format("no sensor: smallest size {}", size);
        else
            *reason = fmt::format("sqrt(area {:.4g} × density {:.4g}/unit² from sensor {}) = {:.0f}{}", area, best_density,
                                  best_sensor, raw,
                                  raw < o.min_size ? fmt::format(", raised to {}", o.min_size)
                                  : raw > o.max_size ? fmt::format(", lowered to {}", o.max_size)
                                                     : std::string());
    }
    return size;
}

namespace {

double uv_signed_area(const Vec2f& a, const Vec2f& b, const Vec2f& c) {
    return 0.5 * (double(b.x - a.x) * double(c.y - a.y) - double(c.x - a.x) * double(b.y - a.y));
}

/// Keeps the mesh's uvs after checking that every texel centre is claimed by at most one triangle.
Atlas keep_own_uvs(const scene::Mesh& mesh, int size) {
    if (mesh.uvs.size() != mesh.positions.size())
        throw Error(ErrorKind::Input, mesh.loc, fmt::format("shape '{}' has no uvs to keep", mesh.id));
    for (const Vec2f& uv : mesh.uvs)
        if (!(uv.x >= -1e-6f && uv.x <= 1 + 1e-6f && uv.y >= -1e-6f && uv.y <= 1 + 1e-6f))
            throw Error(ErrorKind::Input, mesh.loc,
                        fmt::format("shape '{}': its uvs leave [0,1]² (e.g. ({}, {})), so they cannot be kept", mesh.id, uv.x, uv.y));
    std::vector<int32_t> owner(std::size_t(size) * size, -1);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        Vec2f a = mesh.uvs[tri[0]] * float(size), b = mesh.uvs[tri[1]] * float(size), c = mesh.uvs[tri[2]] * float(size);
        double area2 = 2.0 * uv_signed_area(a, b, c);
        if (std::abs(area2) < 1e-12) {
            if (mesh.triangle_area(t) > 0)
                throw Error(ErrorKind::Input, mesh.loc,
                            fmt::format("shape '{}': triangle {} has degenerate uvs, so they cannot be kept", mesh.id, t));
            continue;
        }
        int x0 = std::max(0, int(std::floor(std::min({a.x, b.x, c.x})))), x1 = std::min(size - 1, int(std::ceil(std::max({a.x, b.x, c.x}))));
        int y0 = std::max(0, int(std::floor(std::min({a.y, b.y, c.y})))), y1 = std::min(size - 1, int(std::ceil(std::max({a.y, b.y, c.y}))));
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                Vec2f p{x + 0.5f, y + 0.5f};
                double w0 = uv_signed_area(b, c, p) * 2 / area2, w1 = uv_signed_area(c, a, p) * 2 / area2, w2 = 1 - w0 - w1;
                const double eps = 1e-4;  // centres on a shared edge belong to both: not an overlap
                if (w0 > eps && w1 > eps && w2 > eps) {
                    int32_t& o = owner[std::size_t(y) * size + x];
                    if (o >= 0)
                        throw Error(ErrorKind::Input, mesh.loc,
                                    fmt::format("shape '{}': its uvs overlap (triangles {} and {} share texel ({}, {}) at size {}), "
                                                "so they cannot be kept; let delight unwrap it instead",
                                                mesh.id, o, t, x, y, size));
                    o = int32_t(t);
                }
            }
    }
    Atlas at;
    at.size = size;
    at.uvs = mesh.uvs;
    at.xref.resize(mesh.positions.size());
    for (std::size_t i = 0; i < at.xref.size(); ++i) at.xref[i] = uint32_t(i);
    at.triangles = mesh.triangles;
    at.chart_count = 0;
    at.kept_own_uvs = true;
    return at;
}

/// A piece of a mesh with its own vertex numbering, and the way back to the mesh.
struct Part {
    std::vector<Vec3f> positions, normals;
    std::vector<uint32_t> indices;
    std::vector<uint32_t> vertex_of;    // part vertex → mesh vertex
    std::vector<uint32_t> triangle_of;  // part triangle → mesh triangle
};

/// Splits the triangles (by centroid, median of the longest axis, recursively) into parts of
/// at most `max_triangles`; one part holding everything when the mesh is small enough.
std::vector<Part> split_parts(const scene::Mesh& mesh, std::size_t max_triangles) {
    std::vector<uint32_t> order(mesh.triangles.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = uint32_t(i);
    std::vector<Vec3f> centroid(mesh.triangles.size());
    for (std::size_t t = 0; t < centroid.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        centroid[t] = (mesh.positions[tri[0]] + mesh.positions[tri[1]] + mesh.positions[tri[2]]) * (1.0f / 3.0f);
    }
    std::vector<std::pair<std::size_t, std::size_t>> ranges;
    std::vector<std::pair<std::size_t, std::size_t>> todo{{0, order.size()}};
    while (!todo.empty()) {
        auto [lo, hi] = todo.back();
        todo.pop_back();
        if (hi - lo <= max_triangles) { ranges.push_back({lo, hi}); continue; }
        Bounds3 b;
        for (std::size_t i = lo; i < hi; ++i) b.expand(centroid[order[i]]);
        Vec3f e = b.extent();
        int axis = e.x >= e.y && e.x >= e.z ? 0 : (e.y >= e.z ? 1 : 2);
        std::size_t mid = lo + (hi - lo) / 2;
        std::nth_element(order.begin() + std::ptrdiff_t(lo), order.begin() + std::ptrdiff_t(mid), order.begin() + std::ptrdiff_t(hi),
                         [&](uint32_t a, uint32_t c) { return centroid[a][axis] < centroid[c][axis]; });
        todo.push_back({mid, hi});
        todo.push_back({lo, mid});
    }
    std::sort(ranges.begin(), ranges.end());
    const bool normals = mesh.normals.size() == mesh.positions.size();
    std::vector<uint32_t> local(mesh.positions.size(), UINT32_MAX);
    std::vector<Part> parts;
    for (auto [lo, hi] : ranges) {
        Part p;
        std::sort(order.begin() + std::ptrdiff_t(lo), order.begin() + std::ptrdiff_t(hi));  // keep the mesh's order inside a part
        for (std::size_t i = lo; i < hi; ++i) {
            uint32_t t = order[i];
            p.triangle_of.push_back(t);
            for (uint32_t v : mesh.triangles[t]) {
                if (local[v] == UINT32_MAX) {
                    local[v] = uint32_t(p.positions.size());
                    p.positions.push_back(mesh.positions[v]);
                    if (normals) p.normals.push_back(mesh.normals[v]);
                    p.vertex_of.push_back(v);
                }
                p.indices.push_back(local[v]);
            }
        }
        for (uint32_t v : p.vertex_of) local[v] = UINT32_MAX;
        parts.push_back(std::move(p));
    }
    return parts;
}

struct XatlasHandle {
    xatlas::Atlas* a = xatlas::Create();
    ~XatlasHandle() { xatlas::Destroy(a); }
};

}  // namespace

Atlas build_atlas(const scene::Mesh& mesh, int size, const AtlasOptions& o) {
    if (size < 8 || size > 32768)
        throw Error(ErrorKind::Usage, fmt::format("texture size {} for shape '{}' is outside 8..32768", size, mesh.id));
    if (o.keep_uvs) return keep_own_uvs(mesh, size);
    Atlas out;
    out.size = size;
    if (mesh.triangles.empty()) return out;

    // Big meshes go to xatlas as spatial parts (median splits along the longest axis): its chart
    // computation runs per mesh, in parallel, and its cost grows faster than the triangle count
    // within one mesh. Charts then never cross a part border (a seam there). Parts of 20 000
    // triangles rather than 50 000 (`bench_atlas --triangles 1000000 --part-triangles N`, a 1M
    // wavy grid at 2048², 2 cores): 16.7 s instead of 33.5 s, 512 charts instead of 350, 0.75 %
    // fewer texels used; 10 000: 11.9 s, 622 charts, 2.2 % fewer.
    std::vector<Part> parts = split_parts(mesh, std::size_t(std::max(1, o.part_triangles)));
    // xatlas drops triangles below an absolute area (FLT_EPSILON): a shape 0.2 mm across in metres
    // lost every triangle ("0 charts do not fit"), and a fine mesh its smallest ones. So it is
    // given the mesh centred and scaled to a mean triangle area of 1 wherever that mean is far
    // from 1 (below 10^-2 or above 10^4: shapes of ordinary size and detail are given as they
    // are). Areas and texels per unit below are in its units.
    const double mean_area = mesh.area() / double(mesh.triangles.size());
    const double unit = mean_area > 0.0 && std::isfinite(mean_area) && (mean_area < 1e-2 || mean_area > 1e4) ? 1.0 / std::sqrt(mean_area) : 1.0;
    if (unit != 1.0) {
        const Vec3f centre = mesh.bounds().center();
        for (Part& part : parts)
            for (Vec3f& p : part.positions) p = Vec3f(Vec3d(p - centre) * unit);
    }
    const double unit2 = unit * unit;
    XatlasHandle h;
    // A first Ctrl-C cancels xatlas's work (it asks this between steps of its charts and its
    // packing), which took up to minutes on big meshes before the interrupt was seen.
    xatlas::SetProgressCallback(h.a, [](xatlas::ProgressCategory, int, void*) { return !interrupted(); });
    for (const Part& part : parts) {
        xatlas::MeshDecl decl;
        decl.vertexPositionData = part.positions.data();
        decl.vertexPositionStride = sizeof(Vec3f);
        decl.vertexCount = uint32_t(part.positions.size());
        if (!part.normals.empty()) {
            decl.vertexNormalData = part.normals.data();
            decl.vertexNormalStride = sizeof(Vec3f);
        }
        decl.indexData = part.indices.data();
        decl.indexCount = uint32_t(part.indices.size());
        decl.indexFormat = xatlas::IndexFormat::UInt32;
        xatlas::AddMeshError err = xatlas::AddMesh(h.a, decl, uint32_t(parts.size()));
        check_interrupt();
        if (err != xatlas::AddMeshError::Success)
            throw Error(ErrorKind::Input, mesh.loc,
                        fmt::format("shape '{}': xatlas cannot unwrap it: {}", mesh.id, xatlas::StringForEnum(err)));
    }

    xatlas::ChartOptions co;
    // xatlas parameterises each chart as a whole; a smooth sheet becomes one huge chart whose
    // solve grows superlinearly (10k triangles: 8 s; 100k: 580 s, measured). Bound charts to
    // about `max_chart_triangles` triangles' worth of area unless the user set a limit.
    co.maxChartArea = float(double(o.max_chart_area) * unit2);
    if (co.maxChartArea <= 0 && o.max_chart_triangles > 0 && mesh.triangles.size() > std::size_t(o.max_chart_triangles))
        co.maxChartArea = float(mesh.area() * unit2 * double(o.max_chart_triangles) / double(mesh.triangles.size()));
    co.maxCost = o.max_cost;
    co.normalDeviationWeight = o.normal_deviation_weight;
    co.maxIterations = uint32_t(std::max(1, o.max_iterations));
    auto t_charts = std::chrono::steady_clock::now();
    xatlas::ComputeCharts(h.a, co);
    check_interrupt();
    const double charts_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_charts).count();

    // Charts are scaled (texelsPerUnit) as large as they can be while all of them still fit one
    // size × size atlas: xatlas packs into that exact resolution and opens a second atlas when
    // they do not fit, so the scale is searched on "one atlas". Every try is a whole pack (about
    // a second at 1M triangles), so the search starts from a model of the room the charts need.
    xatlas::PackOptions po;
    po.padding = uint32_t(std::max(0, o.padding));
    po.bilinear = true;
    po.bruteForce = o.brute_force;
    double area = std::max(mesh.area() * unit2, 1e-30);
    int packs = 0;
    // Every chart's uv bounding box (texels) after the last pack: {min u, min v, max u, max v}.
    auto chart_boxes = [&] {
        std::vector<std::array<float, 4>> boxes;
        for (uint32_t k = 0; k < h.a->meshCount; ++k) {
            const xatlas::Mesh& xm = h.a->meshes[k];
            std::vector<std::array<float, 4>> bb(xm.chartCount, {1e30f, 1e30f, -1e30f, -1e30f});
            for (uint32_t i = 0; i < xm.vertexCount; ++i) {
                const xatlas::Vertex& v = xm.vertexArray[i];
                if (v.chartIndex < 0 || uint32_t(v.chartIndex) >= xm.chartCount) continue;
                auto& b = bb[std::size_t(v.chartIndex)];
                b = {std::min(b[0], v.uv[0]), std::min(b[1], v.uv[1]), std::max(b[2], v.uv[0]), std::max(b[3], v.uv[1])};
            }
            for (const auto& b : bb)
                if (b[2] >= b[0]) boxes.push_back(b);
        }
        return boxes;
    };
    auto longest_side = [&] {
        double longest = 0.0;
        for (const auto& b : chart_boxes()) longest = std::max({longest, double(b[2] - b[0]), double(b[3] - b[1])});
        return longest;
    };
    // The longest chart side per unit of scale, from the model pack below (0 until then).
    double longest_per_scale = 0.0;
    // Set when a pack fitted only because xatlas shrank a chart to the atlas side (it does so to
    // every chart larger than the atlas, each on its own, and still reports one atlas).
    bool shrunk = false;
    double tpu_cap = INFINITY;  // the largest scale wanted (set once an atlas was raised for crowding)
    auto fits = [&](double tpu) {
        if (tpu > tpu_cap) return false;
        po.texelsPerUnit = float(tpu);
        auto t_pack = std::chrono::steady_clock::now();
        xatlas::PackCharts(h.a, po);
        check_interrupt();
        ++packs;
        // Only a chart longer than the atlas's room (xatlas: the side less 2·padding + 1) is shrunk.
        const double expected = longest_per_scale * tpu, room = double(po.resolution) - 2.0 * po.padding - 1.0;
        shrunk = h.a->atlasCount == 1 && longest_per_scale > 0.0 && expected >= 0.99 * room && longest_side() < 0.98 * expected;
        log::debug("shape '{}': packed at {:.5g} texels/unit into {} atlas(es){} in {:.3f} s", mesh.id, tpu, h.a->atlasCount,
                   shrunk ? ", a chart shrunk to fit" : "", std::chrono::duration<double>(std::chrono::steady_clock::now() - t_pack).count());
        // A shrunk chart among others would leave them a higher texel density than it: no fit.
        // A shape of one chart just fills its atlas that way (accepted; the search stops there).
        return h.a->atlasCount == 1 && (!shrunk || h.a->chartCount == 1);
    };

    // The model: one pack into a single atlas that grows as needed (resolution 0) at scale t0
    // gives every chart's packed box (w_i, h_i per unit of scale) and how densely xatlas packs
    // (eta: the boxes with their padding g over the atlas area). At scale t the charts need
    // A(t) = sum (w_i t + g)(h_i t + g) / eta texels; the scale for a side S solves A(t) = S².
    struct Box { double w = 0, h = 0; };
    std::vector<Box> boxes;
    double eta = 0.0;
    const double g = 2.0 * po.padding + 1.0;
    {
        const double t0 = std::sqrt(0.6 * double(size) * size / area);
        po.resolution = 0;
        po.texelsPerUnit = float(t0);
        auto t_pack = std::chrono::steady_clock::now();
        xatlas::PackCharts(h.a, po);
        check_interrupt();
        ++packs;
        for (const auto& b : chart_boxes()) boxes.push_back({double(b[2] - b[0]) / t0, double(b[3] - b[1]) / t0});
        for (const Box& b : boxes) longest_per_scale = std::max({longest_per_scale, b.w, b.h});
        double need = 0.0;
        for (const Box& b : boxes) need += (b.w * t0 + g) * (b.h * t0 + g);
        if (h.a->width > 0 && h.a->height > 0) eta = need / (double(h.a->width) * h.a->height);
        log::debug("shape '{}': {} charts in {:.3f} s; packed into one {}×{} atlas at {:.5g} texels/unit in {:.3f} s", mesh.id,
                   h.a->chartCount, charts_s, h.a->width, h.a->height, t0,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t_pack).count());
    }
    // The model's scale for a side; 0 where even points (every chart g × g) would not fit.
    auto model_scale = [&](int side) {
        if (!(eta > 0) || boxes.empty()) return -1.0;  // no model: the search starts from the area alone
        double qa = 0, qb = 0, qc = -eta * double(side) * side;
        for (const Box& b : boxes) { qa += b.w * b.h; qb += g * (b.w + b.h); qc += g * g; }
        if (qc >= 0) return 0.0;
        if (qa <= 0) return qb > 0 ? -qc / qb : -1.0;
        return (-qb + std::sqrt(qb * qb - 4 * qa * qc)) / (2 * qa);
    };

    auto pack = [&](int side) {
        po.resolution = uint32_t(side);
        const double tpu0 = std::sqrt(0.6 * double(side) * side / area);
        // The smallest scale the search tries: charts of about a texel. When they do not fit
        // there, no scale fits (one pack tells, instead of the whole search).
        const double floor_tpu = tpu0 / std::pow(1.25, 39);
        const double est = model_scale(side);
        if (tpu_cap < INFINITY && fits(tpu_cap)) return true;  // raised for crowding: the density asked for, if it fits
        if (est == 0.0 && !fits(floor_tpu)) return false;
        double lo = 0.0, hi = 0.0, tpu = est > 0 ? est : tpu0;
        // Bracket: grow or shrink until one side fits and the other does not; by 1.05× from the
        // model's scale (it is usually within a few per cent), 1.25× from the area guess or once
        // the model was clearly off.
        double step = est > 0 ? 1.05 : 1.25;
        bool floor_tested = false;
        for (int i = 0; i < 40 && (lo == 0.0 || hi == 0.0); ++i) {
            if (i == 3) step = 1.25;
            if (fits(tpu)) {
                if (shrunk) return true;  // one chart, filling the atlas: as large as it gets
                lo = tpu;
                tpu *= step;
            }
            else {
                hi = tpu;
                if (lo == 0.0 && !floor_tested && i >= 3) {
                    floor_tested = true;
                    if (!fits(floor_tpu)) return false;
                }
                tpu /= step;
            }
        }
        if (lo == 0.0) return false;
        // Bisection until the scale is within 1 % of the largest that fits.
        if (hi > 0.0)
            for (int i = 0; i < 6 && hi / lo > 1.01; ++i) {
                double mid = std::sqrt(lo * hi);
                const bool ok = fits(mid);
                if (ok && shrunk) return true;
                (ok ? lo : hi) = mid;
            }
        return po.texelsPerUnit == float(lo) || fits(lo);  // the last pack was at lo: it stands
    };
    // An adaptive size (no --texture-size) grows ×1.5 when the charts cannot fit it at any scale:
    // every chart needs at least (2 · padding + 1)² texels, so many charts need a bigger atlas
    // than the pixel density asks for (1M triangles, ~3300 charts: 620² is too small).
    // A fixed size (--texture-size) grows too, but only when the charts fit it at no scale at all
    // (a sphere's 47 charts at 64² with padding 4): one such shape stopped the whole run (exit 4).
    // It is warned; a fixed size never grows for crowding alone.
    const bool adaptive = o.texture_size == 0;
    const int largest = std::max(size, o.max_size);
    auto grow = [&](int side) { return std::min(largest, int(std::ceil(side * 1.5))); };
    const int asked = size;
    // It also grows when the charts fit only at a scale where their padding takes more room than
    // they do (many small charts: a 1M-triangle terrain with ~2000 charts fitted 620² at 46
    // texels per unit, 8 % of the atlas covered, against the 290 its views' pixel density asks
    // for), as long as the scale stays below that density: the padding's share falls as the
    // charts grow. An aspect ratio alone (a long strip fills a square atlas in one direction
    // only) does not make it grow.
    const double want_tpu = double(asked) / std::sqrt(area);
    auto padding_share = [&](double t) {  // room of the padded boxes over the charts' own
        double padded = 0.0, own = 0.0;
        for (const Box& b : boxes) {
            padded += (b.w * t + g) * (b.h * t + g);
            own += b.w * t * b.h * t;
        }
        return own > 0.0 ? padded / own : 1.0;
    };
    auto crowded_at = [&](int side, double tpu) {
        return o.grow_when_crowded && adaptive && side < largest && tpu > 0.0 && tpu < 0.8 * want_tpu && padding_share(tpu) > 2.0;
    };
    bool crowded = false;
    for (;;) {
        // The model tells crowding before any pack (a search at 1M triangles takes ~8 s).
        const double est = tpu_cap < INFINITY ? 0.0 : model_scale(size);
        bool ok = false;
        double tpu = est;
        if (crowded_at(size, est)) {
            crowded = true;
        } else {
            ok = pack(size);
            if (!ok && size >= largest)
                throw Error(ErrorKind::Solver, fmt::format("shape '{}': {} charts do not fit a {}² atlas{}", mesh.id, h.a->chartCount, size,
                                                           adaptive ? "" : " (--texture-size too small; try a larger one or a smaller --padding)"));
            tpu = double(po.texelsPerUnit);
            crowded = ok && crowded_at(size, tpu);
            if (ok && !crowded) break;
        }
        log::debug("shape '{}': {}² {} (padding share {:.2f} at {:.5g} texels/unit{}, {:.5g} asked)", mesh.id, size,
                   crowded ? "too crowded" : "too small", crowded ? padding_share(tpu) : 0.0, tpu, ok || !crowded ? "" : " by the model",
                   want_tpu);
        if (crowded) {
            // The side the model says the charts need at the density asked for (at least ×1.5),
            // and no more density than that.
            tpu_cap = want_tpu;
            double need = 0.0;
            for (const Box& b : boxes) need += (b.w * want_tpu + g) * (b.h * want_tpu + g);
            const int side = eta > 0.0 ? int(std::ceil(1.02 * std::sqrt(need / eta))) : 0;
            size = std::min(largest, std::max(grow(size), side));
        } else {
            size = grow(size);
        }
    }
    log::debug("shape '{}': {}² at {:.5g} texels/unit after {} packs", mesh.id, size, double(po.texelsPerUnit), packs);
    if (size != asked) {
        out.size = size;
        if (adaptive) {
            log::info("shape '{}': {} charts need more room than {}²: atlas {}²", mesh.id, h.a->chartCount, asked, size);
            out.size_reason = fmt::format("{} charts did not fit {}² at the views' texel density, raised to {}", h.a->chartCount, asked, size);
        } else {
            log::warn("shape '{}': its {} charts fit no {}² atlas with padding {}: its texture is {}² (a larger --texture-size or a "
                      "smaller --padding keeps the size asked)", mesh.id, h.a->chartCount, asked, o.padding, size);
            out.size_reason = fmt::format("{} charts fit no {}² atlas with padding {}, raised to {}", h.a->chartCount, asked, o.padding, size);
        }
    }

    out.chart_count = int(h.a->chartCount);
    out.packs = packs;
    out.triangles.resize(mesh.triangles.size());
    for (std::size_t k = 0; k < parts.size(); ++k) {
        const xatlas::Mesh& xm = h.a->meshes[k];
        const Part& part = parts[k];
        const uint32_t base = uint32_t(out.uvs.size());
        for (uint32_t i = 0; i < xm.vertexCount; ++i) {
            out.uvs.push_back({xm.vertexArray[i].uv[0] / float(size), xm.vertexArray[i].uv[1] / float(size)});
            out.xref.push_back(part.vertex_of[xm.vertexArray[i].xref]);
        }
        for (uint32_t t = 0; t < xm.indexCount / 3; ++t)
            out.triangles[part.triangle_of[t]] = {base + xm.indexArray[3 * t], base + xm.indexArray[3 * t + 1],
                                                  base + xm.indexArray[3 * t + 2]};
    }
    return out;
}

}  // namespace delight::atlas
