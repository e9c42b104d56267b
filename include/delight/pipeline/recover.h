#pragma once
/// `recover`: the one entry point the CLI (and later the Python module) shares — scene and
/// images in, albedo textures, maps, meshes, a Mitsuba scene and a report out.
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "delight/atlas/atlas.h"
#include "delight/bake/bake.h"
#include "delight/solve/solve.h"

namespace delight::pipeline {

/// Everything `recover` needs.
struct RecoverOptions {
    std::string scene;                                           ///< Mitsuba 3 scene file
    std::map<std::string, std::string> defines;                  ///< -D name=value
    std::string images;                                          ///< DIR/<sensor id>.<ext>
    std::vector<std::pair<std::string, std::string>> image_overrides;  ///< --image ID=FILE
    std::string out;                                             ///< output folder
    bool force = false;                                          ///< write into an existing, non-empty folder
    bool as_diffuse = false;                                     ///< opaque non-diffuse BSDFs read as diffuse (warned)
    double max_memory_gb = 0.0;                                  ///< --max-memory (0: what is available)
    int max_depth = -2;  ///< longest path of the images in segments (Mitsuba's max_depth; −1: unlimited); −2: the scene integrator's
    atlas::AtlasOptions atlas;
    bake::BakeOptions bake;
    solve::SolveOptions solve;
};

/// Per shape, what came out.
struct ShapeSummary {
    std::string id;
    int texture_size = 0;
    std::string size_reason;
    std::size_t texels = 0, observed = 0, holes = 0;
};

/// What `recover` did.
struct RecoverResult {
    std::vector<ShapeSummary> shapes;
    solve::SolveReport report;
    std::map<std::string, double> timings;  ///< seconds per stage
    std::string report_error;               ///< why OUT/report.html was not written (empty: it was)
};

/// Runs the whole job and writes OUT/{textures,maps,meshes}/…, OUT/scene.xml, OUT/report.json and,
/// last, OUT/report.html. Throws delight::Error (input, I/O, usage) before anything is written where
/// it can. A failure of report.html alone does not throw: it is logged and named in
/// `report_error` (the CLI then exits 3), since every other output is complete by then.
RecoverResult recover(const RecoverOptions& options);

/// Only METHOD steps 1–4: writes OUT/maps/<shape>_{radiance,variance,count,coverage}.exr and
/// OUT/meshes/<shape>.obj for every shape that is not an emitter (the solve options are unused).
std::vector<ShapeSummary> bake(const RecoverOptions& options);

}  // namespace delight::pipeline
