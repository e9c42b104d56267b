#include "delight/bake/captures.h"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <map>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "delight/core/error.h"
#include "delight/core/file_name.h"
#include "delight/core/log.h"

namespace delight::bake {

namespace fs = std::filesystem;

namespace {

std::string lower_ext(const fs::path& p) {
    std::string e = p.extension().string();
    for (auto& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
    return e;
}

bool is_linear_ext(const std::string& e) { return e == ".exr" || e == ".hdr" || e == ".pfm"; }
bool is_ldr_ext(const std::string& e) { return e == ".png" || e == ".jpg" || e == ".jpeg"; }

std::string sensor_name(const scene::Scene& s, std::size_t i) { return s.sensors[i].id.empty() ? std::to_string(i) : s.sensors[i].id; }

/// The largest pixel value read as radiance: 10^30, eight orders of magnitude below float's
/// largest (3.4·10^38), so that sums over thousands of pixels and views, and their weights, stay
/// finite (recover on 32² views of 10^38 wrote NaN maps and black textures).
constexpr float kMaxRadiance = 1e30f;

Capture read_capture(const scene::Scene& scene, std::size_t sensor, const std::string& file) {
    Capture c;
    c.sensor = sensor;
    c.name = sensor_name(scene, sensor);
    c.file = file;
    image::ImageInfo info;
    image::Image raw = image::read(file, &info);
    const auto& se = scene.sensors[sensor];
    if (raw.width() != se.width() || raw.height() != se.height())
        throw Error(ErrorKind::Input, Location{file},
                    fmt::format("image is {}x{} but sensor '{}' renders {}x{}{}", raw.width(), raw.height(), c.name, se.width(),
                                se.height(),
                                se.width() != se.camera.film().width || se.height() != se.camera.film().height
                                    ? fmt::format(" (its crop of a {}x{} film)", se.camera.film().width, se.camera.film().height)
                                    : std::string()));
    std::string ext = lower_ext(file);
    if (is_ldr_ext(ext) || info.srgb_encoded) {
        log::warn("{}: 8/16-bit image decoded from sRGB; delight expects linear HDR (EXR, HDR, PFM) radiance", file);
        image::srgb_to_linear(raw);
    }
    c.image = image::Image(raw.width(), raw.height(), 3);
    c.valid.assign(std::size_t(raw.width()) * raw.height(), 1);
    for (int y = 0; y < raw.height(); ++y)
        for (int x = 0; x < raw.width(); ++x) {
            Color v = raw.rgb(x, y);
            // Above kMaxRadiance a value is no radiance but damage (or a sentinel): sums of such
            // values over pixels and views would overflow float to Inf and NaN.
            bool ok = all_finite(v) && v.x >= 0 && v.y >= 0 && v.z >= 0 && max_component(v) <= kMaxRadiance;
            if (!ok) {
                c.valid[std::size_t(y) * raw.width() + x] = 0;
                ++c.masked;
                v = Color{0.0f};
            }
            c.image.set_rgb(x, y, v);
        }
    if (c.masked)
        log::warn("{}: {} pixel(s) with NaN, Inf, negative or huge (> {:g}) values are not used", file, c.masked, kMaxRadiance);
    return c;
}

}  // namespace

double available_memory_bytes() {
    double avail = 0.0;
    if (std::FILE* f = std::fopen("/proc/meminfo", "r")) {
        char line[256];
        while (std::fgets(line, sizeof line, f)) {
            unsigned long long kb = 0;
            if (std::sscanf(line, "MemAvailable: %llu kB", &kb) == 1) {
                avail = double(kb) * 1024.0;
                break;
            }
        }
        std::fclose(f);
    }
    // A cgroup's limit less what it already uses (v2, then v1); "max" or absurdly large: none.
    auto read_number = [](const char* path, double* v) {
        std::FILE* f = std::fopen(path, "r");
        if (!f) return false;
        unsigned long long x = 0;
        const bool ok = std::fscanf(f, "%llu", &x) == 1;
        std::fclose(f);
        if (ok) *v = double(x);
        return ok;
    };
    for (const auto& [limit_path, usage_path] : {std::pair{"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"},
                                                 std::pair{"/sys/fs/cgroup/memory/memory.limit_in_bytes",
                                                           "/sys/fs/cgroup/memory/memory.usage_in_bytes"}}) {
        double limit = 0.0, used = 0.0;
        if (!read_number(limit_path, &limit) || !(limit > 0.0) || limit > 1e18) continue;
        read_number(usage_path, &used);
        const double left = std::max(0.0, limit - used);
        avail = avail > 0.0 ? std::min(avail, left) : left;
        break;
    }
    return avail;
}

std::vector<Capture> load_captures(const scene::Scene& scene, const CaptureOptions& o) {
    std::map<std::string, std::size_t> by_name;
    for (std::size_t i = 0; i < scene.sensors.size(); ++i) by_name[sensor_name(scene, i)] = i;
    // Files are also matched by the name `delight render` gives them (ids with '/', ':'… encoded).
    std::map<std::string, std::size_t> by_stem;
    for (std::size_t i = 0; i < scene.sensors.size(); ++i) by_stem[file_stem(sensor_name(scene, i))] = i;
    std::map<std::size_t, std::string> files;

    if (!o.dir.empty()) {
        if (!fs::is_directory(o.dir))
            throw Error(ErrorKind::Input, Location{o.dir}, fs::exists(o.dir) ? "--images: not a folder" : "image folder not found");
        std::vector<fs::path> entries;
        std::error_code ec;
        for (fs::directory_iterator it(o.dir, ec), end; !ec && it != end; it.increment(ec)) entries.push_back(it->path());
        if (ec) throw Error(ErrorKind::IO, Location{o.dir}, "cannot list the image folder: " + ec.message());
        std::sort(entries.begin(), entries.end());
        for (const fs::path& p : entries) {
            std::string ext = lower_ext(p), stem = p.stem().string();
            if (!is_linear_ext(ext) && !is_ldr_ext(ext)) continue;  // not an image: notes, scripts…
            // Named like an image but a folder, a pipe or a broken link: it was skipped, so its
            // sensor went unused with only a warning.
            if (!fs::is_regular_file(p, ec))
                throw Error(ErrorKind::Input, Location{p.string()}, "named like an image but not a readable file (a folder, a "
                                                                     "pipe or a broken link)");
            auto it = by_name.find(stem);
            const auto its = by_stem.find(stem);
            // `delight render --variance` side files, unless a sensor has that very name.
            if (stem.size() > 9 && stem.ends_with("_variance") && it == by_name.end() && its == by_stem.end()) continue;
            if (it == by_name.end() && its == by_stem.end())
                throw Error(ErrorKind::Input, Location{p.string()},
                            fmt::format("image matches no sensor of {} (expected <sensor id>.<ext>, or <index>.<ext> for "
                                        "sensors without id)", scene.path));
            const std::size_t sensor = it != by_name.end() ? it->second : its->second;
            auto [prev, fresh] = files.emplace(sensor, p.string());
            if (!fresh)
                throw Error(ErrorKind::Input, Location{p.string()},
                            fmt::format("sensor '{}' already has an image: {}", stem, prev->second));
        }
    }
    // --image ID=FILE: ID is a sensor's id or its 0-based index (sensors with an id too).
    std::map<std::string, std::size_t> by_key = by_name;
    for (std::size_t i = 0; i < scene.sensors.size(); ++i) by_key.emplace(std::to_string(i), i);  // an id "3" wins over index 3
    std::map<std::size_t, std::string> overridden;
    for (const auto& [key, file] : o.overrides) {
        auto it = by_key.find(key);
        if (it == by_key.end())
            throw Error(ErrorKind::Usage, fmt::format("--image {}={}: no sensor with id or index '{}'", key, file, key));
        if (auto [prev, fresh] = overridden.emplace(it->second, file); !fresh)
            throw Error(ErrorKind::Usage, fmt::format("--image {}={}: sensor '{}' already has --image {}", key, file,
                                                      sensor_name(scene, it->second), prev->second));
        files[it->second] = file;
    }
    if (files.empty())
        throw Error(ErrorKind::Input, Location{o.dir.empty() ? scene.path : o.dir}, "no images for any sensor");

    // What the images will hold, known from the films before any is read: colour (12 bytes a
    // pixel), mask (1) and the pixel owners of mixed-pixel rejection (4).
    double need = 0.0;
    for (const auto& [i, file] : files) need += 17.0 * double(scene.sensors[i].width()) * double(scene.sensors[i].height());
    double have = available_memory_bytes();
    const bool budget = o.max_memory_gb > 0.0 && (have <= 0.0 || o.max_memory_gb * 1e9 < have);
    if (budget) have = o.max_memory_gb * 1e9;
    auto gb = [](double bytes) { return bytes >= 1e8 ? fmt::format("{:.2f} GB", bytes * 1e-9) : fmt::format("{:.3g} MB", bytes * 1e-6); };
    if (have > 0.0 && need > have)
        throw Error(ErrorKind::IO, Location{o.dir.empty() ? scene.path : o.dir},
                    fmt::format("the {} images need {} held at once (17 bytes a pixel) but {} {}: use fewer or smaller views{}",
                                files.size(), gb(need), gb(have), budget ? "are allowed (--max-memory)" : "are available",
                                budget ? " or a larger --max-memory" : ""));
    if (have > 0.0 && need > 0.5 * have)
        log::warn("the images need {} of the {} {}: atlases and maps come on top", gb(need), gb(have), budget ? "allowed" : "available");

    std::vector<Capture> out;
    std::vector<std::string> unused;  // sensors without an image: one warning for all of them
    for (std::size_t i = 0; i < scene.sensors.size(); ++i) {
        auto it = files.find(i);
        if (it == files.end()) {
            unused.push_back(sensor_name(scene, i));
            continue;
        }
        out.push_back(read_capture(scene, i, it->second));
    }
    if (unused.size() == 1) log::warn("sensor '{}' has no image: it is not used", unused[0]);
    else if (!unused.empty())
        log::warn("{} sensors have no image and are not used: {}{}", unused.size(),
                  fmt::join(unused.begin(), unused.begin() + std::ptrdiff_t(std::min<std::size_t>(unused.size(), 5)), ", "),
                  unused.size() > 5 ? ", …" : "");
    // Images that hold no usable pixel at all (every one NaN, Inf, negative or huge) leave nothing
    // to recover from: every texture would be a guess.
    std::size_t usable = 0;
    for (const Capture& c : out) usable += c.valid.size() - c.masked;
    if (!out.empty() && usable == 0)
        throw Error(ErrorKind::Input, Location{o.dir.empty() ? out.front().file : o.dir},
                    fmt::format("none of the {} images has a usable pixel (NaN, Inf, negative or huge values only)", out.size()));
    return out;
}

}  // namespace delight::bake
