#pragma once
/// The human-readable report of a recovery: OUT/report.html, one self-contained file (images as
/// data URIs, SVG plots, no scripts, no network), built from what OUT holds.
#include <string>

namespace delight::report {

/// How the report is drawn.
struct ReportOptions {
    int max_image_side = 512;  ///< textures and views larger than this are downscaled for display
    int max_map_side = 256;    ///< the per-shape diagnostic maps (radiance, coverage, error, atlas)
    std::string shown_dir;     ///< the output folder the report names (empty: the one it reads; recover writes into a staging folder)
};

/// The HTML of the report of OUT: reads OUT/report.json (required), OUT/evaluation.json,
/// OUT/{textures,maps,meshes}/, the input images named in report.json, OUT/eval/ and OUT/views/
/// (all optional: a missing part is said to be missing). Throws Error(Input) when report.json is
/// missing or not JSON.
std::string report_html(const std::string& out_dir, const ReportOptions& options = {});

/// Writes report_html(out_dir) to OUT/report.html through a temporary file and a rename, so an
/// older report is never left half-overwritten. Throws Error(Input / IO).
void write_report_html(const std::string& out_dir, const ReportOptions& options = {});

}  // namespace delight::report
