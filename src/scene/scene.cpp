#include "delight/scene/scene.h"

#include <set>

#include <charconv>

namespace delight::scene {

float Mesh::triangle_area(std::size_t t) const {
    const auto& tri = triangles[t];
    Vec3d a(positions[tri[0]]), b(positions[tri[1]]), c(positions[tri[2]]);
    return float(0.5 * length(cross(b - a, c - a)));
}

double Mesh::area() const {
    double sum = 0.0;
    for (std::size_t t = 0; t < triangles.size(); ++t) {
        const auto& tri = triangles[t];
        Vec3d a(positions[tri[0]]), b(positions[tri[1]]), c(positions[tri[2]]);
        sum += 0.5 * length(cross(b - a, c - a));  // in double: a large mesh's sum stays exact
    }
    return sum;
}

Vec3f Mesh::face_normal(std::size_t t) const {
    const auto& tri = triangles[t];
    Vec3d a(positions[tri[0]]), b(positions[tri[1]]), c(positions[tri[2]]);
    Vec3d n = cross(b - a, c - a);
    double len = length(n);
    return len > 0 ? Vec3f(n / len) : Vec3f{0, 0, 1};  // degenerate: any unit vector, never NaN
}

Bounds3 Mesh::bounds() const {
    Bounds3 b;
    for (const auto& p : positions) b.expand(p);
    return b;
}

Bounds3 Scene::bounds() const {
    Bounds3 b;
    for (const Mesh& m : meshes)
        for (const auto& p : m.positions) b.expand(p);
    return b;
}

std::size_t Scene::find_sensor(const std::string& id_or_index) const {
    if (sensors.empty()) throw Error(ErrorKind::Usage, fmt::format("{}: the scene has no sensor", path));
    for (std::size_t i = 0; i < sensors.size(); ++i)
        if (!sensors[i].id.empty() && sensors[i].id == id_or_index) return i;
    std::size_t idx = 0;
    const char* b = id_or_index.data();
    const char* e = b + id_or_index.size();
    auto [end, ec] = std::from_chars(b, e, idx);
    if (!id_or_index.empty() && ec == std::errc() && end == e && idx < sensors.size()) return idx;
    std::string ids;
    for (std::size_t i = 0; i < sensors.size(); ++i)
        ids += fmt::format("{}{}", i ? ", " : "", sensors[i].id.empty() ? std::to_string(i) : sensors[i].id);
    throw Error(ErrorKind::Usage, fmt::format("no sensor '{}' in {} (sensors: {})", id_or_index, path, ids));
}

void Scene::require_diffuse(const char* hint) const {
    for (const auto& m : meshes) {
        if (m.bsdf < 0 || std::size_t(m.bsdf) >= bsdfs.size()) continue;
        const Bsdf& b = bsdfs[std::size_t(m.bsdf)];
        if (!b.is_diffuse())
            input_error(m.loc, "shape '{}' has a '{}' BSDF; delight recovers diffuse surfaces only{}", m.id, b.type,
                        hint ? hint : "");
    }
}

std::vector<std::string> Scene::make_opaque_diffuse() {
    static const std::set<std::string> opaque = {"conductor", "roughconductor", "plastic", "roughplastic", "pplastic",
                                                 "principled", "measured", "measured_polarized", "bumpmap", "normalmap",
                                                 "blendbsdf", "twosided"};
    std::vector<std::string> changed;
    std::vector<int> diffuse_of(bsdfs.size(), -1);  // one diffuse copy per BSDF changed
    for (auto& m : meshes) {
        if (m.bsdf < 0 || std::size_t(m.bsdf) >= bsdfs.size()) continue;
        const std::size_t k = std::size_t(m.bsdf);
        if (bsdfs[k].is_diffuse() || !opaque.count(bsdfs[k].type)) continue;
        if (diffuse_of[k] < 0) {
            Bsdf d;
            d.id = bsdfs[k].id;
            d.loc = bsdfs[k].loc;
            d.twosided = bsdfs[k].twosided || bsdfs[k].type == "twosided";
            bsdfs.push_back(d);
            diffuse_of[k] = int(bsdfs.size()) - 1;
        }
        m.bsdf = diffuse_of[k];
        changed.push_back(m.id);
    }
    return changed;
}

std::size_t Scene::triangle_count() const {
    std::size_t n = 0;
    for (const auto& m : meshes) n += m.triangles.size();
    return n;
}

}  // namespace delight::scene
