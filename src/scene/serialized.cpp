// Mitsuba's "serialized" mesh files: one or more meshes, each a 4-byte header (format 0x041C,
// version 3 or 4) and a zlib stream (flags, name in version 4, counts, positions, normals, uvs,
// colours, indices), and at the end of the file a table of where each mesh starts and their count.
// Layout as the format's documentation (Mitsuba 0.6 / 3 "serialized" plugin) describes it.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

#include <zlib.h>

#include "shapes.h"

namespace delight::scene::shapes {

namespace {

constexpr uint16_t kFormat = 0x041C;
enum : uint32_t {
    kHasNormals = 0x0001,
    kHasTexcoords = 0x0002,
    kHasColors = 0x0008,
    kSingle = 0x1000,
    kDouble = 0x2000,
};

template <class T> T little(const unsigned char* p) {
    T v{};
    std::memcpy(&v, p, sizeof v);  // the format is little-endian, as x86 and ARM here
    return v;
}

/// Reads a zlib stream field by field; every shortfall is an error naming the file.
class Inflater {
public:
    Inflater(const unsigned char* data, std::size_t n, const std::string& path, const Location& loc)
        : m_path(path), m_loc(loc) {
        m_z.next_in = const_cast<unsigned char*>(data);
        m_z.avail_in = uInt(std::min<std::size_t>(n, std::numeric_limits<uInt>::max()));
        if (inflateInit(&m_z) != Z_OK) input_error(m_loc, "mesh '{}': cannot start zlib", m_path);
    }
    ~Inflater() { inflateEnd(&m_z); }
    Inflater(const Inflater&) = delete;
    Inflater& operator=(const Inflater&) = delete;

    void read(void* out, std::size_t bytes, const char* what) {
        auto* o = static_cast<unsigned char*>(out);
        while (bytes > 0) {
            const std::size_t chunk = std::min<std::size_t>(bytes, 1u << 30);
            m_z.next_out = o;
            m_z.avail_out = uInt(chunk);
            const int rc = inflate(&m_z, Z_NO_FLUSH);
            const std::size_t got = chunk - m_z.avail_out;
            o += got;
            bytes -= got;
            if (bytes == 0) break;
            if (rc == Z_STREAM_END || (rc == Z_BUF_ERROR && m_z.avail_in == 0))
                input_error(m_loc, "mesh '{}': the file ends inside the {} (truncated?)", m_path, what);
            if (rc != Z_OK && rc != Z_BUF_ERROR)
                input_error(m_loc, "mesh '{}': corrupt compressed data in the {} ({})", m_path, what, m_z.msg ? m_z.msg : "zlib error");
        }
    }
    template <class T> T get(const char* what) {
        T v{};
        read(&v, sizeof v, what);
        return v;
    }

private:
    z_stream m_z{};
    const std::string& m_path;
    const Location& m_loc;
};

}  // namespace

Mesh load_serialized(const std::string& path, int shape_index, bool face_normals, const Location& loc) {
    std::ifstream in(path, std::ios::binary);
    if (!in) input_error(loc, "cannot open mesh '{}'", path);
    std::stringstream ss;
    ss << in.rdbuf();
    if (!in && !in.eof()) input_error(loc, "cannot read mesh '{}'", path);
    const std::string file = ss.str();
    const auto* bytes = reinterpret_cast<const unsigned char*>(file.data());
    const std::size_t size = file.size();
    auto bad = [&](const std::string& what) { input_error(loc, "mesh '{}': {}", path, what); };
    if (size < 8 || little<uint16_t>(bytes) != kFormat)
        bad("not a Mitsuba serialized mesh (no 0x041C header)");
    const uint16_t version = little<uint16_t>(bytes + 2);
    if (version != 3 && version != 4) bad(fmt::format("unsupported serialized version {} (3 or 4)", version));
    if (shape_index < 0) bad(fmt::format("shape_index {} is negative", shape_index));

    // The table at the end: per mesh its offset (64 bits in version 4, 32 in version 3), then the count.
    const uint32_t count = little<uint32_t>(bytes + size - 4);
    const std::size_t entry = version == 4 ? 8 : 4;
    if (count == 0 || uint64_t(count) * entry + 4 > size - 4)
        bad(fmt::format("its table of meshes (count {}) does not fit the file (truncated?)", count));
    if (uint32_t(shape_index) >= count)
        bad(fmt::format("shape_index {} is out of range: the file holds {} mesh{}", shape_index, count, count == 1 ? "" : "es"));
    const std::size_t table = size - 4 - std::size_t(count) * entry;
    const unsigned char* at = bytes + table + std::size_t(shape_index) * entry;
    const uint64_t offset = version == 4 ? little<uint64_t>(at) : little<uint32_t>(at);
    // The mesh's data runs to the next mesh's start (or the table).
    uint64_t end = table;
    if (uint32_t(shape_index) + 1 < count) {
        const unsigned char* nx = at + entry;
        end = version == 4 ? little<uint64_t>(nx) : little<uint32_t>(nx);
    }
    if (offset > end || end - offset < 4 || end > table) bad(fmt::format("mesh {} lies outside the file (offset {})", shape_index, offset));
    if (little<uint16_t>(bytes + offset) != kFormat || little<uint16_t>(bytes + offset + 2) != version)
        bad(fmt::format("mesh {} has no 0x041C header at offset {}", shape_index, offset));

    Inflater z(bytes + offset + 4, std::size_t(end - offset - 4), path, loc);
    const uint32_t flags = z.get<uint32_t>("flags");
    if (version == 4) {  // the mesh's name, UTF-8, NUL-terminated: not used
        for (int k = 0;; ++k) {
            if (k > 65536) bad("the mesh name has no end");
            if (z.get<char>("name") == '\0') break;
        }
    }
    const uint64_t nv = z.get<uint64_t>("vertex count"), nf = z.get<uint64_t>("triangle count");
    const bool dbl = (flags & kDouble) != 0;
    if (dbl == ((flags & kSingle) != 0)) bad(fmt::format("flags 0x{:x} give neither single nor double precision", flags));
    const std::size_t real = dbl ? 8 : 4, index = 4;  // 64-bit indices only past 2^32 vertices, refused below
    const uint64_t per_vertex = 3 + ((flags & kHasNormals) ? 3 : 0) + ((flags & kHasTexcoords) ? 2 : 0) + ((flags & kHasColors) ? 3 : 0);
    // Deflate expands at most ~1032:1: counts the compressed bytes cannot hold are refused
    // before anything is allocated for them.
    const long double need = (long double)nv * per_vertex * real + (long double)nf * 3 * index;
    if (nv == 0 || nf == 0) bad(fmt::format("mesh {} has {} vertices and {} triangles", shape_index, nv, nf));
    if (need > (long double)(end - offset) * 1100.0L || nv >= (1ull << 32) || nf >= (1ull << 32))
        bad(fmt::format("mesh {} claims {} vertices and {} triangles, more than its {} bytes can hold", shape_index, nv, nf,
                        end - offset));

    auto reals = [&](std::size_t n, const char* what) {
        std::vector<float> out(n);
        if (dbl) {
            std::vector<double> d(n);
            z.read(d.data(), n * 8, what);
            for (std::size_t i = 0; i < n; ++i) out[i] = float(d[i]);
        } else {
            z.read(out.data(), n * 4, what);
        }
        return out;
    };
    Mesh mesh;
    const std::vector<float> p = reals(std::size_t(nv) * 3, "positions");
    for (std::size_t i = 0; i < p.size(); ++i)
        if (!std::isfinite(p[i])) bad(fmt::format("vertex {} of mesh {} is not finite", i / 3, shape_index));
    mesh.positions.resize(std::size_t(nv));
    for (std::size_t v = 0; v < nv; ++v) mesh.positions[v] = {p[3 * v], p[3 * v + 1], p[3 * v + 2]};
    if (flags & kHasNormals) {
        const std::vector<float> n = reals(std::size_t(nv) * 3, "normals");
        if (!face_normals) {  // the file's own face-normal flag is ignored, as Mitsuba 3 does
            mesh.normals.resize(std::size_t(nv));
            for (std::size_t v = 0; v < nv; ++v) mesh.normals[v] = {n[3 * v], n[3 * v + 1], n[3 * v + 2]};
        }
    }
    if (flags & kHasTexcoords) {
        const std::vector<float> t = reals(std::size_t(nv) * 2, "texture coordinates");
        mesh.uvs.resize(std::size_t(nv));
        for (std::size_t v = 0; v < nv; ++v) mesh.uvs[v] = {t[2 * v], t[2 * v + 1]};
    }
    if (flags & kHasColors) (void)reals(std::size_t(nv) * 3, "vertex colours");  // not used
    mesh.triangles.resize(std::size_t(nf));
    z.read(mesh.triangles.data(), std::size_t(nf) * 12, "triangles");
    for (std::size_t f = 0; f < nf; ++f)
        for (uint32_t v : mesh.triangles[f])
            if (v >= nv) bad(fmt::format("triangle {} of mesh {} refers to vertex {}, but it has {}", f, shape_index, v, nv));
    return mesh;
}

}  // namespace delight::scene::shapes
