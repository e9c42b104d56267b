#pragma once
/// The scene as Mitsuba 3 reads it: triangle meshes (analytic shapes tessellated), diffuse BSDFs,
/// emitters, perspective sensors, render defaults.
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "delight/core/error.h"
#include "delight/core/math.h"
#include "delight/scene/camera.h"
#include "delight/scene/texture.h"

namespace delight::scene {

/// A BSDF. Only `diffuse` (optionally inside `twosided`) is modelled; other types are kept by
/// name so that a clear error can be given where they matter.
struct Bsdf {
    std::string id;          ///< the XML id ("" when inline)
    std::string type = "diffuse";  ///< innermost plugin type ("diffuse", "conductor", …)
    bool twosided = false;   ///< reflects on both sides
    Texture reflectance = Texture::constant(Color{0.5f});
    Location loc;
    bool is_diffuse() const { return type == "diffuse"; }
};

/// A triangle mesh in world space. Analytic shapes (rectangle, cube, disk, sphere) are turned
/// into meshes with Mitsuba's uv parameterisation.
struct Mesh {
    std::string id;                    ///< the XML id, or "<type>_<index>" when none was given
    bool has_id = false;               ///< the id came from the file
    std::string type;                  ///< obj, ply, rectangle, cube, disk, sphere
    std::string filename;              ///< resolved mesh file (obj/ply)
    std::vector<Vec3f> positions;      ///< world space
    std::vector<Vec3f> normals;        ///< per-vertex shading normals, world space (empty = flat)
    std::vector<Vec2f> uvs;            ///< per-vertex uv (empty = none)
    std::vector<std::array<uint32_t, 3>> triangles;
    bool face_normals = false;         ///< flat shading
    int bsdf = -1;                     ///< index into Scene::bsdfs
    int emitter = -1;                  ///< index into Scene::emitters of its area emitter, or -1
    Location loc;

    /// Surface area of triangle t (world space).
    float triangle_area(std::size_t t) const;
    /// Total surface area.
    double area() const;
    /// Geometric normal of triangle t (unit, after flip_normals: the winding already reflects it).
    Vec3f face_normal(std::size_t t) const;
    Bounds3 bounds() const;
};

/// A light source.
struct Emitter {
    enum class Type { Area, Point, Spot, Constant, Directional };
    Type type = Type::Area;
    std::string id;
    Color radiance{1.0f};       ///< area, constant: emitted radiance
    Color intensity{1.0f};      ///< point, spot: radiant intensity
    Color irradiance{1.0f};     ///< directional: irradiance on a surface facing the light
    Vec3d direction{0, 0, 1};   ///< directional: unit direction the light travels in (world)
    Transform to_world;         ///< point, spot: local frame (spot looks along local +z)
    double cutoff_angle = 20.0; ///< spot, degrees
    double beam_width = 15.0;   ///< spot, degrees (default 0.75 · cutoff)
    std::optional<Texture> texture;  ///< spot: projected texture
    int shape = -1;             ///< area: index into Scene::meshes
    Location loc;

    Vec3d position() const { return to_world.point(Vec3d{0, 0, 0}); }
    /// Spot falloff × texture for a direction in the spot's local frame (Mitsuba's spot.cpp).
    Color spot_factor(const Vec3d& local_dir) const;
};

/// Reconstruction filter of the film.
struct ReconstructionFilter {
    enum class Type { Box, Gaussian, Tent };
    Type type = Type::Gaussian;
    double radius = 2.0;  ///< support half-width in pixels (box 0.5, tent 1, gaussian 4·stddev)
    double stddev = 0.5;  ///< gaussian only
    /// Filter weight at offset x (pixels) from the pixel centre, one axis (the 2-D filter is separable).
    double eval(double x) const;
};

/// A perspective sensor with its film and sampler.
struct Sensor {
    std::string id;            ///< the XML id ("" when none)
    PerspectiveCamera camera;
    ReconstructionFilter rfilter;
    bool sample_border = false;
    int sample_count = 4;      ///< the sampler's sample_count (spp)
    Location loc;
    int width() const { return camera.film().crop_w; }
    int height() const { return camera.film().crop_h; }
};

/// Render defaults read from the scene's integrator.
struct IntegratorSettings {
    std::string type = "path";  ///< innermost integrator type (moment etc. unwrapped)
    int max_depth = -1;         ///< −1: unlimited; 1: emitters only; 2: direct light only
    bool hide_emitters = false;
    bool present = false;       ///< the scene declared one
};

/// A loaded scene.
struct Scene {
    std::string path;                     ///< the scene file
    /// Every file the scene was read from: its XML files (the scene and its includes), meshes and
    /// bitmaps (of BSDFs and emitters). What writes output refuses to write over any of them.
    std::vector<std::string> files;
    std::vector<Mesh> meshes;
    std::vector<Bsdf> bsdfs;
    std::vector<Emitter> emitters;
    std::vector<Sensor> sensors;
    IntegratorSettings integrator;

    /// Bounding box of every shape's vertices (invalid when there are none).
    Bounds3 bounds() const;

    /// Index of the sensor with that id, or that 0-based index written as a number; throws Usage.
    std::size_t find_sensor(const std::string& id_or_index) const;
    /// Throws Input naming the first shape whose BSDF is not diffuse (the method's assumption).
    void require_diffuse(const char* hint = nullptr) const;
    /// Makes every shape whose BSDF reflects without transmitting (conductors, plastics,
    /// principled, measured, bump and normal maps, blends, two different sides) diffuse (ρ 0.5,
    /// its sides kept) and returns the ids of the shapes changed; glass, null and masks stay
    /// (require_diffuse still refuses them).
    std::vector<std::string> make_opaque_diffuse();
    std::size_t triangle_count() const;
};

/// Options of the loader.
struct LoadOptions {
    std::map<std::string, std::string> defines;  ///< `-D name=value`: override `<default>`
    int sphere_segments = 256;                   ///< sphere tessellation (around; half of it from pole to pole)
    int disk_segments = 256;                     ///< disk tessellation (around)
};

/// Reads a Mitsuba 3 scene file. Throws Error(Input) as "file:line:col: what is wrong".
Scene load_scene(const std::string& path, const LoadOptions& options = {});

}  // namespace delight::scene
