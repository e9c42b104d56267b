#include "delight/export/obj.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "delight/core/error.h"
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
    fs::rename(tmp, target, ec);
    if (ec) throw Error(ErrorKind::IO, Location{path}, "cannot rename temporary file");  // guard removes tmp
    guard.release();
}

void write_obj(const std::string& path, const scene::Mesh& mesh, const atlas::Atlas& at) {
    std::string s;
    s.reserve(at.uvs.size() * 96 + at.triangles.size() * 40);
    s += fmt::format("# delight: shape '{}' with its texture atlas ({}², {} charts)\n", mesh.id, at.size, at.chart_count);
    s += "# vt = (u, 1 - v): Mitsuba flips OBJ texture coordinates on load\n";
    for (uint32_t src : at.xref) {
        const Vec3f& p = mesh.positions[src];
        s += fmt::format("v {:.9g} {:.9g} {:.9g}\n", p.x, p.y, p.z);
    }
    for (const Vec2f& uv : at.uvs) s += fmt::format("vt {:.9g} {:.9g}\n", uv.x, 1.0f - uv.y);
    bool normals = !mesh.normals.empty() && !mesh.face_normals;
    if (normals)
        for (uint32_t src : at.xref) {
            const Vec3f& n = mesh.normals[src];
            s += fmt::format("vn {:.7g} {:.7g} {:.7g}\n", n.x, n.y, n.z);
        }
    for (const auto& t : at.triangles) {
        if (normals)
            s += fmt::format("f {0}/{0}/{0} {1}/{1}/{1} {2}/{2}/{2}\n", t[0] + 1, t[1] + 1, t[2] + 1);
        else
            s += fmt::format("f {0}/{0} {1}/{1} {2}/{2}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    write_atomically(path, s);
}

}  // namespace delight::exporter
