#pragma once
/// Per-shape UV atlases (xatlas) and texel maps: which surface point every texel stands for.
#include <cstdint>
#include <string>
#include <vector>

#include "delight/core/math.h"
#include "delight/scene/scene.h"

namespace delight::atlas {

/// How atlases are made (the chart and pack options of xatlas that matter, and the size rule).
struct AtlasOptions {
    int padding = 4;                  ///< texels between charts
    int texture_size = 0;             ///< fixed side length of every texture (0: adaptive, METHOD step 2)
    int min_size = 256;               ///< adaptive size clamp, lower end
    int max_size = 4096;              ///< adaptive size clamp, upper end
    bool keep_uvs = false;            ///< use the shape's own uvs when it has them and they do not overlap
    float max_chart_area = 0.0f;      ///< xatlas: do not grow charts beyond this world area (0: see below)
    int max_chart_triangles = 2000;   ///< without max_chart_area: charts of about this many triangles' area at most (0: no limit)
    /// With an adaptive size (texture_size 0): also grow the atlas (×1.5 or to the side the
    /// charts need) when they fit only at a scale where their padding takes more room than they
    /// do and that scale is under 0.8 × the density the size asks for (size / √area); the charts
    /// then get that density. recover turns it on; off, an explicit size is only grown when no
    /// scale fits at all.
    bool grow_when_crowded = false;
    int part_triangles = 20000;       ///< meshes are unwrapped in spatial parts of at most this many triangles (in parallel; see atlas.cpp)
    float max_cost = 2.0f;            ///< xatlas: lower gives more, flatter charts
    float normal_deviation_weight = 2.0f;  ///< xatlas: cost of bending a chart
    int max_iterations = 1;           ///< xatlas: chart growing iterations (more: better charts, slower)
    bool brute_force = false;         ///< xatlas: slower, tighter packing
};

/// A mesh's atlas: new vertices (a vertex is split where a chart seam passes), one uv each.
struct Atlas {
    int size = 0;                              ///< texture side length in texels (square)
    std::vector<Vec2f> uvs;                    ///< per new vertex, in [0,1]², Mitsuba's convention (v down)
    std::vector<uint32_t> xref;                ///< new vertex → the mesh's vertex it came from
    std::vector<std::array<uint32_t, 3>> triangles;  ///< same order as Mesh::triangles, new vertex indices
    int chart_count = 0;
    bool kept_own_uvs = false;
    std::string size_reason;                   ///< why this size was chosen (for the log)
    int packs = 0;                             ///< xatlas packs the scale search took (diagnostics)
};

/// Texture side length for a mesh: sqrt(area · max over sensors of the pixel density at the
/// bounding-box centre), clamped (METHOD step 2); or the fixed size. Sensors that see none of
/// the bounding box's corners and centre do not count. `reason` explains the choice.
int choose_texture_size(const scene::Mesh& mesh, const std::vector<scene::Sensor>& sensors, const AtlasOptions& options,
                        std::string* reason = nullptr);

/// Unwraps `mesh` with xatlas into one square atlas of side `size` (charts scaled to fit), or
/// keeps its uvs (options.keep_uvs) after checking that they lie in [0,1]² and do not overlap;
/// throws Error(Input) naming the shape when they overlap.
Atlas build_atlas(const scene::Mesh& mesh, int size, const AtlasOptions& options);

/// What a texel is.
enum class TexelKind : uint8_t {
    Empty = 0,    ///< no triangle near it
    Inside = 1,   ///< its centre lies in a triangle
    Border = 2,   ///< a triangle covers part of it but not its centre: its point is clamped into the triangle
    Gutter = 3,   ///< no triangle covers it, but one lies within the padding (dilated into, never solved)
};

/// For every texel: the surface point it stands for.
struct TexelMap {
    int size = 0;
    std::vector<TexelKind> kind;           ///< size² entries, row 0 = v in [0, 1/size)
    std::vector<int32_t> triangle;         ///< mesh triangle, −1 where none
    std::vector<Vec2f> bary;               ///< (b1, b2): p = (1−b1−b2)·v0 + b1·v1 + b2·v2
    std::vector<Vec3f> position;           ///< world position
    std::vector<Vec3f> normal;             ///< shading normal (unit)
    std::vector<float> area;               ///< world-space area the texel covers on the surface
    /// Two-sided shapes: `normal` marks the side each texel is recovered on (bake::choose_sides),
    /// and only the light arriving on that side is its irradiance. False: the front (E_d, the
    /// gather), and the light tracer counts both sides.
    bool sided = false;
    std::size_t index(int x, int y) const { return std::size_t(y) * size + x; }
    /// Number of texels of that kind.
    std::size_t count(TexelKind k) const;
};

/// The texels a bilinear lookup on the surface can read: inside and border texels and their
/// 8-neighbours (the first gutter ring); 1 there, 0 elsewhere. As the `needed` mask of
/// image::inpaint it spares the gutter and empty space of an atlas of many small charts.
std::vector<uint8_t> lookup_texels(const TexelMap& texels);

/// Rasterises the atlas: texel centres inside triangles, partly covered border texels, gutters
/// within `gutter` texels of a chart.
TexelMap build_texel_map(const scene::Mesh& mesh, const Atlas& atlas, int gutter);

}  // namespace delight::atlas
