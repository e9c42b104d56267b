#include "delight/export/obj.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <fmt/format.h>

#include "delight/core/error.h"
#include "delight/core/parallel.h"
#include "delight/core/progress.h"

namespace delight::exporter {

namespace fs = std::filesystem;

void write_atomically(const std::string& path, const std::string& contents) {
    fs::path target(path);
    fs::path tmp = target.parent_path() / (".tmp-" + target.filename().string());
    check_interrupt();  // after Ctrl-C nothing more is written
    TempFile guard(tmp.string());
    {
        std::ofstream f(tmp, std::ios::binary);
        if (!f) throw Error(ErrorKind::IO, Location{path}, "cannot write file");
        f.write(contents.data(), std::streamsize(contents.size()));
        if (!f.good()) throw Error(ErrorKind::IO, Location{path}, "write failed");
    }
    std::error_code ec;
    const bool existed = fs::exists(fs::symlink_status(target, ec));
    fs::rename(tmp, target, ec);
    if (ec) throw Error(ErrorKind::IO, Location{path}, "cannot rename temporary file");  // guard removes tmp
    guard.release();
    if (!existed) output::created_file(path);
}

void write_obj(const std::string& path, const scene::Mesh& mesh, const atlas::Atlas& at) {
    // Floats in their shortest form that reads back to the same float (fmt's default), lines
    // formatted in place, in chunks side by side: a 1M-triangle terrain's 118 MB took 1.75 s
    // one line after another with {:.9g}.
    const bool normals = !mesh.normals.empty() && !mesh.face_normals;
    const std::size_t nv = at.xref.size(), nt = at.uvs.size(), nn = normals ? nv : 0, nf = at.triangles.size();
    const std::size_t lines = nv + nt + nn + nf;
    constexpr std::size_t kChunk = 1 << 16;
    std::vector<std::string> chunks((lines + kChunk - 1) / kChunk);
    parallel_for(chunks.size(), 1, [&](std::size_t c0, std::size_t c1) {
        for (std::size_t c = c0; c < c1; ++c) {
            std::string& s = chunks[c];
            s.reserve(kChunk * 40);
            auto out = std::back_inserter(s);
            for (std::size_t l = c * kChunk; l < std::min(lines, (c + 1) * kChunk); ++l) {
                if (l < nv) {
                    const Vec3f& p = mesh.positions[at.xref[l]];
                    fmt::format_to(out, "v {} {} {}\n", p.x, p.y, p.z);
                } else if (l < nv + nt) {
                    const Vec2f& uv = at.uvs[l - nv];
                    fmt::format_to(out, "vt {} {}\n", uv.x, 1.0f - uv.y);
                } else if (l < nv + nt + nn) {
                    const Vec3f& n = mesh.normals[at.xref[l - nv - nt]];
                    fmt::format_to(out, "vn {} {} {}\n", n.x, n.y, n.z);
                } else {
                    const auto& t = at.triangles[l - nv - nt - nn];
                    if (normals)
                        fmt::format_to(out, "f {0}/{0}/{0} {1}/{1}/{1} {2}/{2}/{2}\n", t[0] + 1, t[1] + 1, t[2] + 1);
                    else
                        fmt::format_to(out, "f {0}/{0} {1}/{1} {2}/{2}\n", t[0] + 1, t[1] + 1, t[2] + 1);
                }
            }
        }
    });
    std::string s = fmt::format("# delight: shape '{}' with its texture atlas ({}², {} charts)\n", mesh.id, at.size, at.chart_count);
    s += "# vt = (u, 1 - v): Mitsuba flips OBJ texture coordinates on load\n";
    std::size_t total = s.size();
    for (const std::string& c : chunks) total += c.size();
    s.reserve(total);
    for (const std::string& c : chunks) s += c;
    write_atomically(path, s);
}

}  // namespace delight::exporter
