#pragma once
/// A Mitsuba 3 scene of the recovered result: the same sensors, emitters and shape ids; each
/// recovered shape as its exported mesh with a diffuse BSDF whose reflectance is its texture.
#include <string>
#include <vector>

#include "delight/scene/scene.h"

namespace delight::exporter {

/// How one shape appears in the exported scene.
struct ExportedShape {
    std::size_t shape = 0;       ///< index into Scene::meshes
    std::string mesh_file;       ///< relative to the scene file, e.g. meshes/floor.obj
    std::string texture_file;    ///< relative, e.g. textures/floor.exr; empty: keep the shape's own BSDF value
};

/// The XML text (Mitsuba 3, version 3.0.0). Bitmap textures are read raw (linear EXR) with
/// bilinear filtering and clamp wrapping, so that Mitsuba samples exactly the recovered texels.
std::string mitsuba_scene_xml(const scene::Scene& scene, const std::vector<ExportedShape>& shapes);

}  // namespace delight::exporter
