#pragma once
/// Internal: analytic shapes as meshes, mesh files, and the per-mesh steps every shape shares.
#include <string>

#include "delight/scene/scene.h"

namespace delight::scene::shapes {

/// [−1,1]² at z = 0, normal +z, uv = ((x+1)/2, (y+1)/2), two triangles (local space).
Mesh make_rectangle();
/// [−1,1]³ with 4 vertices per face, outward normals and Mitsuba's per-face uv layout (local space).
Mesh make_cube();
/// Unit disk at z = 0, normal +z, uv = (r, φ/2π), `segments` triangles around (local space).
Mesh make_disk(int segments);
/// Unit UV sphere: `segments` around, segments/2 from pole to pole; uv = (φ/2π, θ/π) (local space).
Mesh make_sphere(int segments);
/// Mitsuba's cylinder in its own space: radius 1 about z, z in [0, 1], open ends.
Mesh make_cylinder(int segments);

/// A mesh file read as Mitsuba reads it: faces fan-triangulated, vertices deduplicated by their
/// (position, uv, normal) index triple, uv flipped (v → 1 − v) when `flip_tex_coords`.
/// Normals are dropped when `face_normals`. Throws Error(Input) at `loc` naming the file.
Mesh load_obj(const std::string& path, bool flip_tex_coords, bool face_normals, const Location& loc);
/// PLY through assimp, same conventions as load_obj.
Mesh load_ply(const std::string& path, bool flip_tex_coords, bool face_normals, const Location& loc);

/// Mesh `shape_index` of a Mitsuba serialized file (version 3 or 4), uvs as stored. Normals are
/// dropped when `face_normals` (the file's own face-normal flag is ignored, as Mitsuba 3 does).
Mesh load_serialized(const std::string& path, int shape_index, bool face_normals, const Location& loc);

/// Mitsuba's own reading of an analytic shape's to_world (rectangle, disk, sphere, cylinder),
/// applied before finish_mesh: a sphere stays a sphere (radius |to_world·x|, warned under shear or
/// non-uniform scale), a disk or cylinder is drawn through to_world's stored inverse, and a
/// reflecting to_world keeps Mitsuba's normal (the winding turned back; a sphere's normals inwards).
void place_analytic(const std::string& type, Transform& to_world, Mesh& mesh, bool& flip_normals, const Location& loc);

/// Moves a local-space mesh to world space (points by point(), normals by normal(), renormalised),
/// applies flip_normals (winding and normals), and computes smooth normals when the mesh has none
/// and `face_normals` is false. Checks finiteness and index ranges; throws Error(Input) at `loc`.
void finish_mesh(Mesh& mesh, const Transform& to_world, bool flip_normals, bool face_normals,
                 const std::string& what, const Location& loc);

/// Angle-weighted vertex normals as Mitsuba 3's Mesh::recompute_vertex_normals.
void recompute_vertex_normals(Mesh& mesh);

}  // namespace delight::scene::shapes
