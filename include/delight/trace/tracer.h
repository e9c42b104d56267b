#pragma once
/// The one facade over Embree 3: every shape of a scene in one BVH; closest-hit and occlusion
/// queries, single and batched; thread-safe after construction.
#include <cstdint>
#include <memory>
#include <span>

#include "delight/core/math.h"
#include "delight/scene/scene.h"

namespace delight::trace {

/// A ray for the tracer (float, as Embree).
struct TRay {
    Vec3f o, d;             ///< origin, direction (need not be unit; t is in units of |d|)
    float tmin = 0.0f, tmax = INFINITY;
};

/// A closest hit.
struct Hit {
    bool valid = false;
    uint32_t shape = 0;     ///< index into Scene::meshes
    uint32_t triangle = 0;  ///< triangle within that mesh
    float t = INFINITY;
    float b1 = 0, b2 = 0;   ///< barycentrics: p = (1−b1−b2)·v0 + b1·v1 + b2·v2
    Vec3f p;                ///< position (interpolated on the triangle, not o + t·d)
    Vec3f ng;               ///< geometric normal, unit, from the winding (v1−v0)×(v2−v0)
    Vec3f ns;               ///< shading normal, unit (= ng for flat shapes)
    Vec2f uv;               ///< interpolated uv (0 when the mesh has none)
};

/// Built once from a scene; holds no reference to the scene's vertex arrays after construction
/// besides the scene itself, which must outlive it.
class Tracer {
public:
    explicit Tracer(const scene::Scene& scene);
    ~Tracer();
    Tracer(const Tracer&) = delete;
    Tracer& operator=(const Tracer&) = delete;

    /// Closest hit along the ray within [tmin, tmax]. With `full` false only shape, triangle, t,
    /// barycentrics and the geometric normal are filled (p, ns, uv are not): cheaper.
    Hit intersect(const TRay& ray, bool full = true) const;
    /// True when anything lies along the ray within [tmin, tmax].
    bool occluded(const TRay& ray) const;
    /// Batched closest hits (Embree streams); hits.size() must equal rays.size(). `full` as for
    /// one ray; `coherent`: the rays share an origin or direction (Embree packets them).
    void intersect(std::span<const TRay> rays, std::span<Hit> hits, bool full = true, bool coherent = false) const;
    /// Batched occlusion; result[i] = 1 when occluded. `coherent`: the rays share an origin or
    /// a direction (Embree then traces them as packets).
    void occluded(std::span<const TRay> rays, std::span<uint8_t> result, bool coherent = false) const;

    /// Fills shading normal, uv and position of a hit from (shape, triangle, b1, b2).
    void complete(Hit& hit) const;
    /// Offset origin for a ray leaving surface point p with geometric normal ng towards `dir`.
    static Vec3f offset_origin(const Vec3f& p, const Vec3f& ng, const Vec3f& dir);
    const scene::Scene& scene() const { return m_scene; }

private:
    struct Impl;
    std::unique_ptr<Impl> m_impl;
    const scene::Scene& m_scene;
};

}  // namespace delight::trace
