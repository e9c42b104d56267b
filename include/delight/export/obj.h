#pragma once
/// Meshes with their atlas uvs as Wavefront OBJ, readable by Mitsuba 3 as they are.
#include <string>

#include "delight/atlas/atlas.h"
#include "delight/scene/scene.h"

namespace delight::exporter {

/// Writes the mesh (world space) with the atlas's vertices and uvs. Mitsuba flips OBJ texture
/// coordinates on load (flip_tex_coords defaults to true), so vt = (u, 1 − v) here: the texture
/// row y of the atlas is what Mitsuba's bitmap lookup reads. Written to a temporary file, renamed.
void write_obj(const std::string& path, const scene::Mesh& mesh, const atlas::Atlas& atlas);

/// Writes `contents` to a temporary file beside `path`, then renames it over `path`.
void write_atomically(const std::string& path, const std::string& contents);

}  // namespace delight::exporter
