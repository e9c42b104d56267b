#pragma once
/// Captures: which image belongs to which sensor, read and checked.
#include <cstdint>
#include <string>
#include <vector>

#include "delight/image/image.h"
#include "delight/scene/scene.h"

namespace delight::bake {

/// One sensor's image, linear RGB, with the pixels that are usable.
struct Capture {
    std::size_t sensor = 0;        ///< index into Scene::sensors
    std::string name;              ///< sensor id, or its index when it has none
    std::string file;
    image::Image image;            ///< RGB, linear
    std::vector<uint8_t> valid;    ///< per pixel: 0 where a channel was NaN, Inf or negative
    std::size_t masked = 0;        ///< number of invalid pixels
};

/// Where the images come from.
struct CaptureOptions {
    std::string dir;                                  ///< DIR/<sensor id>.<ext>, or DIR/<index>.<ext> without id
    std::vector<std::pair<std::string, std::string>> overrides;  ///< --image ID=FILE (id or index)
    double max_memory_gb = 0.0;  ///< --max-memory: a budget below the memory available (0: what is available)
};

/// Bytes of memory available to this process: MemAvailable of /proc/meminfo, or less where a
/// cgroup (v2 memory.max, v1 limit_in_bytes) limits it; 0 when unknown.
double available_memory_bytes();

/// Finds, reads and checks the images (exr, hdr, pfm linear; png, jpg decoded from sRGB with a
/// warning). Errors (Input): a file that matches no sensor, no images at all, a size that is not
/// the film's (crop included), two files for one sensor. A sensor without a file: warning.
/// Before reading, the memory the images will hold (17 bytes a pixel: colour, mask and pixel
/// owners) is checked against what is available (or --max-memory): more is an error (IO) that
/// says how much, rather than a run the system kills halfway.
std::vector<Capture> load_captures(const scene::Scene& scene, const CaptureOptions& options);

}  // namespace delight::bake
