// Mesh files (obj through tinyobjloader, ply through assimp), read with Mitsuba 3's conventions.
#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string_view>
#include <tuple>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <tiny_obj_loader.h>

#include "shapes.h"

namespace delight::scene::shapes {

namespace {

std::string first_line(const std::string& s) {
    std::string out = s.substr(0, s.find('\n'));
    while (!out.empty() && (out.back() == '\r' || out.back() == ' ')) out.pop_back();
    return out;
}

/// The whole mesh file, for the checks below (and tinyobjloader, which parses it from memory).
std::string read_mesh_file(const std::string& path, const Location& loc) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    if (!in && !in.eof()) input_error(loc, "cannot read mesh '{}'", path);
    return ss.str();
}

/// tinyobjloader reads a number it cannot parse as 0 (a coordinate "nan", "1.#QNAN", "abc") and
/// an index beyond int's range as −1 (the last vertex): both are caught here first, by line.
/// Also: a vertex of fewer than 3 coordinates (read with zeros for the rest), a normal of other
/// than 3, a texture coordinate of fewer than 2, a face of fewer than 3 vertices (dropped), a
/// negative index counting back past the first element; and a comment after a face's indices,
/// which tinyobjloader cannot parse, is blanked out (the line numbers stay).
void check_obj_text(std::string& text, const std::string& path, const Location& loc) {
    char* p = text.data();
    char* const end = p + text.size();
    long long defined[3] = {0, 0, 0};  // v, vt, vn so far (negative indices count back from them)
    auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; };
    for (std::size_t line = 1; p < end; ++line) {
        char* eol = static_cast<char*>(std::memchr(p, '\n', std::size_t(end - p)));
        if (!eol) eol = end;
        char* q = p;
        while (q < eol && space(*q)) ++q;
        const char* kw = q;
        while (q < eol && !space(*q)) ++q;
        const std::string_view key(kw, std::size_t(q - kw));
        const bool coords = key == "v" || key == "vt" || key == "vn", face = key == "f";
        int tokens = 0;
        while ((coords || face) && q < eol) {
            while (q < eol && space(*q)) ++q;
            if (q == eol) break;
            if (*q == '#') {  // the rest of the line is a comment
                std::fill(q, eol, ' ');
                break;
            }
            const char* t = q;
            while (q < eol && !space(*q) && *q != '#') ++q;
            const std::string_view tok(t, std::size_t(q - t));
            ++tokens;
            if (coords) {
                float v = 0.0f;
                const char* first = tok.data() + (tok.size() > 1 && tok[0] == '+' ? 1 : 0);  // from_chars takes no '+'
                const auto r = std::from_chars(first, tok.data() + tok.size(), v);
                if (r.ec != std::errc() || r.ptr != tok.data() + tok.size() || !std::isfinite(v))
                    input_error(loc, "mesh '{}': line {}: '{}' is not a finite number", path, line, tok);
                continue;
            }
            // v, v/vt, v//vn or v/vt/vn: non-zero integers within int (negative ones count back).
            std::size_t start = 0;
            for (int part = 0; part < 3 && start <= tok.size(); ++part) {
                std::size_t slash = tok.find('/', start);
                if (slash == std::string_view::npos) slash = tok.size();
                const std::string_view num = tok.substr(start, slash - start);
                start = slash + 1;
                if (num.empty() && part > 0) continue;
                long long k = 0;
                const char* first = num.data() + (num.size() > 1 && num[0] == '+' ? 1 : 0);
                const auto r = std::from_chars(first, num.data() + num.size(), k);
                if (r.ec != std::errc() || r.ptr != num.data() + num.size() || k == 0 || k < INT_MIN + 1 || k > INT_MAX)
                    input_error(loc, "mesh '{}': line {}: '{}' is not a valid face index", path, line, tok);
                static constexpr const char* kWhat[3] = {"vertices", "texture coordinates", "normals"};
                if (k < 0 && -k > defined[part])
                    input_error(loc, "mesh '{}': line {}: '{}' counts back {} {}, but {} are defined before it", path, line, tok, -k,
                                kWhat[part], defined[part]);
            }
        }
        if (coords) {
            const int need = key == "vt" ? 2 : 3;
            const char* what = key == "v" ? "a vertex" : key == "vn" ? "a normal" : "a texture coordinate";
            if (tokens < need || (key == "vn" && tokens > 3))
                input_error(loc, "mesh '{}': line {}: {} needs {}{} numbers, got {}", path, line, what, key == "vn" ? "" : "at least ",
                            need, tokens);
            ++defined[key == "v" ? 0 : key == "vt" ? 1 : 2];
        }
        if (face && tokens < 3) input_error(loc, "mesh '{}': line {}: a face needs 3 or more vertices, got {}", path, line, tokens);
        p = eol + 1;
    }
}

/// A PLY file's structure checked before assimp reads it: assimp loops forever on a header
/// without end_header and allocates whatever a count claims (a face list of 2·10^9 indices in a
/// 200-byte file took 14 GB). The header must end within 64 KB; every element's records and
/// every list must fit in what the file holds.
void check_ply_file(const std::string& path, const Location& loc) {
    const std::string data = read_mesh_file(path, loc);
    auto bad = [&](const std::string& what) { input_error(loc, "mesh '{}': {}", path, what); };
    if (data.compare(0, 3, "ply") != 0 || (data.size() > 3 && data[3] != '\n' && data[3] != '\r')) bad("not a PLY file (no 'ply' first line)");
    // The header ends at a line that reads end_header: not at the word inside a comment (the
    // checks then saw no elements), nor at "end_header/" (assimp crashed on the rest).
    std::size_t hend = std::string::npos, body = 0;
    for (std::size_t p = 0; p < data.size() && p <= 65536;) {
        std::size_t eol = data.find('\n', p);
        if (eol == std::string::npos) eol = data.size();
        std::string_view l(data.data() + p, eol - p);
        while (!l.empty() && (l.front() == ' ' || l.front() == '\t')) l.remove_prefix(1);
        while (!l.empty() && (l.back() == ' ' || l.back() == '\t' || l.back() == '\r')) l.remove_suffix(1);
        if (l == "end_header") {
            hend = p;
            body = eol + 1;
            break;
        }
        p = eol + 1;
    }
    if (hend == std::string::npos) bad("the PLY header has no end_header line (truncated?)");
    if (body > data.size()) bad("the PLY file ends after its header");
    struct Prop {
        std::string name;
        bool list = false;
        int count_size = 0, size = 0;  // bytes (binary)
        bool count_signed = false;
    };
    struct Elem {
        std::string name;
        uint64_t count = 0;
        std::vector<Prop> props;
    };
    auto type_size = [&](const std::string& t) {
        if (t == "char" || t == "int8" || t == "uchar" || t == "uint8") return 1;
        if (t == "short" || t == "int16" || t == "ushort" || t == "uint16") return 2;
        if (t == "int" || t == "int32" || t == "uint" || t == "uint32" || t == "float" || t == "float32") return 4;
        if (t == "double" || t == "float64") return 8;
        bad("unknown PLY property type '" + t + "'");
        return 0;
    };
    std::vector<Elem> elems;
    std::string format;
    std::istringstream header(data.substr(0, hend));
    std::string line;
    while (std::getline(header, line)) {
        std::istringstream ls(line);
        std::string key;
        ls >> key;
        if (key == "format") {
            ls >> format;
        } else if (key == "element") {
            Elem e;
            long long n = -1;
            ls >> e.name >> n;
            if (!ls || n < 0) bad("bad PLY element line '" + first_line(line) + "'");
            e.count = uint64_t(n);
            elems.push_back(e);
        } else if (key == "property") {
            if (elems.empty()) bad("a PLY property before any element");
            std::string t;
            ls >> t;
            Prop pr;
            if (t == "list") {
                std::string ct, it;
                ls >> ct >> it;
                pr.list = true;
                pr.count_size = type_size(ct);
                pr.count_signed = ct == "char" || ct == "int8" || ct == "short" || ct == "int16" || ct == "int" || ct == "int32";
                pr.size = type_size(it);
            } else {
                pr.size = type_size(t);
            }
            ls >> pr.name;
            elems.back().props.push_back(pr);
        }
    }
    // What delight reads (as Mitsuba does): vertices with x, y and z, and faces as lists of vertex
    // indices. A missing coordinate was read as 0, a file of triangle strips as one triangle.
    auto find_elem = [&](const char* name) -> const Elem* {
        for (const Elem& e : elems)
            if (e.name == name) return &e;
        return nullptr;
    };
    const Elem* vertex = find_elem("vertex");
    if (!vertex) bad("the PLY file has no 'vertex' element");
    for (const char* axis : {"x", "y", "z"})
        if (std::none_of(vertex->props.begin(), vertex->props.end(), [&](const Prop& pr) { return pr.name == axis && !pr.list; }))
            bad(fmt::format("its vertices have no '{}' property", axis));
    const Elem* faces = find_elem("face");
    const bool has_index_list = faces && std::any_of(faces->props.begin(), faces->props.end(), [](const Prop& pr) {
        return pr.list && (pr.name == "vertex_indices" || pr.name == "vertex_index");
    });
    if (!has_index_list)
        bad(faces ? "its 'face' element has no 'vertex_indices' list"
                  : "the PLY file has no 'face' element (triangle strips, edges or points are not read)");
    // Faces of fewer than 3 vertices were dropped without a word.
    auto face_size = [&](const Elem& e, const Prop& pr, uint64_t r, long long k) {
        if (&e == faces && pr.list && (pr.name == "vertex_indices" || pr.name == "vertex_index") && k < 3)
            bad(fmt::format("face {} has {} vertices; a face needs 3 or more", r + 1, k));
    };
    const std::size_t n = data.size();
    if (format == "ascii") {
        // Whitespace-separated tokens in order, whatever the lines.
        std::size_t pos = body;
        auto next = [&](std::string_view* tok) {
            while (pos < n && std::isspace(static_cast<unsigned char>(data[pos]))) ++pos;
            if (pos >= n) return false;
            const std::size_t a = pos;
            while (pos < n && !std::isspace(static_cast<unsigned char>(data[pos]))) ++pos;
            *tok = std::string_view(data.data() + a, pos - a);
            return true;
        };
        for (const Elem& e : elems) {
            if (e.props.empty()) continue;
            if (e.count > (n - body) / 2 + 1) bad(fmt::format("element '{}' claims {} records, more than the file holds", e.name, e.count));
            for (uint64_t r = 0; r < e.count; ++r)
                for (const Prop& pr : e.props) {
                    std::string_view tok;
                    if (!next(&tok)) bad(fmt::format("the file ends inside element '{}' (record {} of {})", e.name, r + 1, e.count));
                    if (!pr.list) continue;
                    long long k = -1;
                    const auto res = std::from_chars(tok.data(), tok.data() + tok.size(), k);
                    if (res.ec != std::errc() || k < 0 || uint64_t(k) > (n - pos) / 2 + 1)
                        bad(fmt::format("element '{}' record {}: a list of '{}' items, more than the file holds", e.name, r + 1, tok));
                    face_size(e, pr, r, k);
                    for (long long i = 0; i < k; ++i)
                        if (!next(&tok)) bad(fmt::format("the file ends inside element '{}' (record {} of {})", e.name, r + 1, e.count));
                }
        }
    } else if (format == "binary_little_endian" || format == "binary_big_endian") {
        const bool big = format == "binary_big_endian";
        std::size_t pos = body;
        for (const Elem& e : elems) {
            bool fixed = true;
            uint64_t rec = 0;  // a record's bytes (the least, lists counted empty)
            for (const Prop& pr : e.props) {
                fixed &= !pr.list;
                rec += uint64_t(pr.list ? pr.count_size : pr.size);
            }
            if (rec > 0 && e.count > (n - pos) / rec)
                bad(fmt::format("element '{}' claims {} records, more than the file holds", e.name, e.count));
            if (fixed) {
                pos += std::size_t(e.count * rec);
                continue;
            }
            for (uint64_t r = 0; r < e.count; ++r)
                for (const Prop& pr : e.props) {
                    if (!pr.list) {
                        pos += std::size_t(pr.size);
                        continue;
                    }
                    if (pos + std::size_t(pr.count_size) > n)
                        bad(fmt::format("the file ends inside element '{}' (record {} of {})", e.name, r + 1, e.count));
                    uint8_t b[4] = {0, 0, 0, 0};
                    for (int i = 0; i < pr.count_size; ++i) b[i] = uint8_t(data[pos + std::size_t(big ? pr.count_size - 1 - i : i)]);
                    pos += std::size_t(pr.count_size);
                    int64_t k = int64_t(uint64_t(b[0]) | uint64_t(b[1]) << 8 | uint64_t(b[2]) << 16 | uint64_t(b[3]) << 24);
                    if (pr.count_signed && pr.count_size < 8 && (b[pr.count_size - 1] & 0x80)) k -= int64_t(1) << (8 * pr.count_size);
                    if (k < 0 || uint64_t(k) > (n - pos) / uint64_t(pr.size))
                        bad(fmt::format("element '{}' record {}: a list of {} items, more than the file holds", e.name, r + 1, k));
                    face_size(e, pr, r, k);
                    pos += std::size_t(k) * std::size_t(pr.size);
                }
            if (pos > n) bad(fmt::format("the file ends inside element '{}'", e.name));
        }
        if (pos > n) bad("the file is shorter than its header says");
    } else {
        bad("unknown PLY format '" + format + "'");
    }
}

}  // namespace

Mesh load_obj(const std::string& path, bool flip_tex_coords, bool face_normals, const Location& loc) {
    tinyobj::ObjReaderConfig config;
    config.triangulate = false;  // fan-triangulated below, as Mitsuba does
    config.vertex_color = false;
    config.mtl_search_path = "";
    std::string text = read_mesh_file(path, loc);
    // A UTF-8 byte order mark (some Windows editors write one): tinyobjloader would read "\xEF\xBB\xBFv"
    // as an unknown keyword and drop the first line's vertex, shifting every index after it.
    if (text.size() >= 3 && text.compare(0, 3, "\xEF\xBB\xBF") == 0) text.erase(0, 3);
    check_obj_text(text, path, loc);
    tinyobj::ObjReader reader;
    if (!reader.ParseFromString(text, "", config)) {
        std::string err = first_line(reader.Error());
        input_error(loc, "cannot read mesh '{}': {}", path, err.empty() ? "parse error" : err);
    }
    const auto& attrib = reader.GetAttrib();
    const std::size_t nv = attrib.vertices.size() / 3, nt = attrib.texcoords.size() / 2, nn = attrib.normals.size() / 3;

    Mesh mesh;
    bool any_uv = false, all_n = true;
    std::map<std::tuple<int, int, int>, uint32_t> dedup;
    std::vector<int> uv_of, n_of;  // per output vertex: source indices (−1 = none)
    auto vertex = [&](const tinyobj::index_t& idx, std::size_t face) -> uint32_t {
        if (idx.vertex_index < 0 || std::size_t(idx.vertex_index) >= nv)
            input_error(loc, "mesh '{}': face {} refers to vertex {}, but the file has {} vertices", path, face,
                        idx.vertex_index + 1, nv);
        if (idx.texcoord_index >= 0 && std::size_t(idx.texcoord_index) >= nt)
            input_error(loc, "mesh '{}': face {} refers to texture coordinate {}, but the file has {}", path, face,
                        idx.texcoord_index + 1, nt);
        if (idx.normal_index >= 0 && std::size_t(idx.normal_index) >= nn)
            input_error(loc, "mesh '{}': face {} refers to normal {}, but the file has {}", path, face,
                        idx.normal_index + 1, nn);
        auto key = std::make_tuple(idx.vertex_index, idx.texcoord_index, idx.normal_index);
        auto [it, fresh] = dedup.emplace(key, uint32_t(mesh.positions.size()));
        if (fresh) {
            const float* p = &attrib.vertices[3 * std::size_t(idx.vertex_index)];
            mesh.positions.push_back({p[0], p[1], p[2]});
            uv_of.push_back(idx.texcoord_index);
            n_of.push_back(idx.normal_index);
            any_uv |= idx.texcoord_index >= 0;
            all_n &= idx.normal_index >= 0;
        }
        return it->second;
    };

    std::size_t face_no = 0;
    for (const auto& shape : reader.GetShapes()) {
        std::size_t offset = 0;
        for (std::size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f, ++face_no) {
            std::size_t k = shape.mesh.num_face_vertices[f];
            if (offset + k > shape.mesh.indices.size()) input_error(loc, "mesh '{}': truncated face list", path);
            const tinyobj::index_t* idx = &shape.mesh.indices[offset];
            offset += k;
            if (k < 3) continue;  // points and lines are not surfaces
            uint32_t v0 = vertex(idx[0], face_no + 1);
            uint32_t prev = vertex(idx[1], face_no + 1);
            for (std::size_t i = 2; i < k; ++i) {
                uint32_t cur = vertex(idx[i], face_no + 1);
                mesh.triangles.push_back({v0, prev, cur});
                prev = cur;
            }
        }
    }
    if (any_uv) {
        mesh.uvs.resize(mesh.positions.size(), Vec2f{0, 0});
        for (std::size_t i = 0; i < uv_of.size(); ++i) {
            if (uv_of[i] < 0) continue;
            const float* t = &attrib.texcoords[2 * std::size_t(uv_of[i])];
            mesh.uvs[i] = {t[0], flip_tex_coords ? 1.0f - t[1] : t[1]};
        }
    }
    // Normals from the file only when every vertex has one; otherwise they are recomputed.
    if (!face_normals && all_n && !mesh.positions.empty()) {
        mesh.normals.resize(mesh.positions.size());
        for (std::size_t i = 0; i < n_of.size(); ++i) {
            const float* n = &attrib.normals[3 * std::size_t(n_of[i])];
            mesh.normals[i] = {n[0], n[1], n[2]};
        }
    }
    if (mesh.triangles.empty()) input_error(loc, "mesh '{}' has no faces", path);
    return mesh;
}

Mesh load_ply(const std::string& path, bool flip_tex_coords, bool face_normals, const Location& loc) {
    check_ply_file(path, loc);
    Assimp::Importer importer;
    // Only the file's own data: no triangulation (fanned below), no vertex joining, no generated normals.
    const aiScene* sc = importer.ReadFile(path, 0);
    if (!sc || !sc->mRootNode) input_error(loc, "cannot read mesh '{}': {}", path, first_line(importer.GetErrorString()));
    Mesh mesh;
    bool any_uv = false, all_n = true;
    for (unsigned mi = 0; mi < sc->mNumMeshes; ++mi) {
        const aiMesh* am = sc->mMeshes[mi];
        any_uv |= am->HasTextureCoords(0);
        all_n &= am->HasNormals();
    }
    std::size_t face_no = 0;
    for (unsigned mi = 0; mi < sc->mNumMeshes; ++mi) {
        const aiMesh* am = sc->mMeshes[mi];
        uint32_t base = uint32_t(mesh.positions.size());
        for (unsigned v = 0; v < am->mNumVertices; ++v) {
            const aiVector3D& p = am->mVertices[v];
            mesh.positions.push_back({p.x, p.y, p.z});
            if (any_uv) {
                Vec2f uv{0, 0};
                if (am->HasTextureCoords(0)) uv = {am->mTextureCoords[0][v].x, am->mTextureCoords[0][v].y};
                if (flip_tex_coords) uv.y = 1.0f - uv.y;
                mesh.uvs.push_back(uv);
            }
            if (all_n && !face_normals) {
                const aiVector3D& n = am->mNormals[v];
                mesh.normals.push_back({n.x, n.y, n.z});
            }
        }
        for (unsigned f = 0; f < am->mNumFaces; ++f, ++face_no) {
            const aiFace& face = am->mFaces[f];
            for (unsigned i = 0; i < face.mNumIndices; ++i)
                if (face.mIndices[i] >= am->mNumVertices)
                    input_error(loc, "mesh '{}': face {} refers to vertex {}, but the file has {} vertices", path, face_no + 1,
                                int64_t(int32_t(face.mIndices[i])), am->mNumVertices);  // a stored −1 reads as 2^32 − 1
            for (unsigned i = 2; i < face.mNumIndices; ++i)
                mesh.triangles.push_back({base + face.mIndices[0], base + face.mIndices[i - 1], base + face.mIndices[i]});
        }
    }
    if (mesh.triangles.empty()) input_error(loc, "mesh '{}' has no faces", path);
    return mesh;
}

}  // namespace delight::scene::shapes
