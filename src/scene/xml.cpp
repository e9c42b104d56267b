#include "xml.h"

#include <algorithm>
#include <cstring>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include <pugixml.hpp>

namespace fs = std::filesystem;

namespace delight::scene::xml {

const std::string* Record::attr(const std::string& key) const {
    for (const auto& [k, v] : attributes)
        if (k == key) return &v;
    return nullptr;
}

namespace {

/// Attributes each tag may carry; anything else is a typo of the author's (Mitsuba rejects them too).
const std::map<std::string, std::set<std::string>>& allowed_attributes() {
    static const std::map<std::string, std::set<std::string>> table = [] {
        std::map<std::string, std::set<std::string>> t;
        const std::set<std::string> object = {"type", "id", "name"};
        for (const char* tag : {"shape", "bsdf", "texture", "emitter", "sensor", "film", "rfilter", "sampler",
                                "integrator", "medium", "phase", "volume"})
            t[tag] = object;
        for (const char* tag : {"float", "integer", "boolean", "string"}) t[tag] = {"name", "value"};
        t["point"] = t["vector"] = {"name", "value", "x", "y", "z"};
        t["rgb"] = {"name", "value"};
        t["spectrum"] = {"name", "value", "filename", "type"};
        t["transform"] = {"name"};
        t["translate"] = {"value", "x", "y", "z"};
        t["scale"] = {"value", "x", "y", "z"};
        t["rotate"] = {"value", "x", "y", "z", "angle"};
        t["matrix"] = {"value"};
        t["lookat"] = {"origin", "target", "up"};
        t["ref"] = {"id", "name"};
        t["default"] = {"name", "value"};
        t["include"] = {"filename"};
        t["path"] = {"value"};
        t["scene"] = {"version"};
        return t;
    }();
    return table;
}

/// Maps byte offsets of one file to 1-based line:col.
class LineIndex {
public:
    explicit LineIndex(const std::string& text) {
        m_starts.push_back(0);
        for (std::size_t i = 0; i < text.size(); ++i)
            if (text[i] == '\n') m_starts.push_back(i + 1);
    }
    std::pair<int, int> line_col(std::ptrdiff_t offset) const {
        if (offset < 0) return {0, 0};
        auto it = std::upper_bound(m_starts.begin(), m_starts.end(), std::size_t(offset));
        std::size_t line = std::size_t(it - m_starts.begin());  // 1-based
        return {int(line), int(std::size_t(offset) - m_starts[line - 1] + 1)};
    }

private:
    std::vector<std::size_t> m_starts;
};

/// Offset of the first byte of `text` that is not part of well-formed UTF-8 (overlong forms,
/// surrogates and code points above U+10FFFF included), or npos.
std::size_t invalid_utf8(const std::string& text) {
    const auto* t = reinterpret_cast<const unsigned char*>(text.data());
    const std::size_t n = text.size();
    for (std::size_t i = 0; i < n;) {
        const unsigned c = t[i];
        if (c < 0x80) { ++i; continue; }
        std::size_t len;
        unsigned lo = 0x80, hi = 0xBF;  // the range of the second byte
        if (c >= 0xC2 && c <= 0xDF) len = 2;
        else if (c >= 0xE0 && c <= 0xEF) { len = 3; if (c == 0xE0) lo = 0xA0; if (c == 0xED) hi = 0x9F; }
        else if (c >= 0xF0 && c <= 0xF4) { len = 4; if (c == 0xF0) lo = 0x90; if (c == 0xF4) hi = 0x8F; }
        else return i;
        if (i + len > n) return i;
        if (t[i + 1] < lo || t[i + 1] > hi) return i;
        for (std::size_t k = 2; k < len; ++k)
            if (t[i + k] < 0x80 || t[i + k] > 0xBF) return i;
        i += len;
    }
    return std::string::npos;
}

/// The first numeric character reference (&#N; or &#xH;) to a code point that is not an XML
/// Char (#x9 | #xA | #xD | [#x20-#xD7FF] | [#xE000-#xFFFD] | [#x10000-#x10FFFF]): its offset and
/// code point, or npos. Comments and CDATA are not told apart (a reference there is rare).
std::pair<std::size_t, uint64_t> bad_char_reference(const std::string& text) {
    for (std::size_t i = text.find("&#"); i != std::string::npos; i = text.find("&#", i + 2)) {
        std::size_t k = i + 2;
        const bool hex = k < text.size() && (text[k] == 'x' || text[k] == 'X');
        if (hex) ++k;
        uint64_t v = 0;
        std::size_t digits = 0;
        for (; k < text.size(); ++k, ++digits) {
            const char c = text[k];
            int d = -1;
            if (c >= '0' && c <= '9') d = c - '0';
            else if (hex && c >= 'a' && c <= 'f') d = c - 'a' + 10;
            else if (hex && c >= 'A' && c <= 'F') d = c - 'A' + 10;
            if (d < 0) break;
            v = std::min<uint64_t>(v * (hex ? 16 : 10) + uint64_t(d), 0x200000);  // beyond U+10FFFF either way
        }
        if (digits == 0 || k >= text.size() || text[k] != ';') continue;  // not a reference: pugixml's to judge
        const bool ok = v == 0x9 || v == 0xA || v == 0xD || (v >= 0x20 && v <= 0xD7FF) || (v >= 0xE000 && v <= 0xFFFD) ||
                        (v >= 0x10000 && v <= 0x10FFFF);
        if (!ok) return {i, v};
    }
    return {std::string::npos, 0};
}

bool is_ident_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool is_ident_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

class Parser {
public:
    explicit Parser(const std::map<std::string, std::string>& defines) : m_params(defines), m_defines(defines) {}

    Document parse(const std::string& path) {
        Document doc;
        fs::path p(path);
        doc.scene_dir = p.parent_path().empty() ? std::string(".") : p.parent_path().string();
        m_doc = &doc;
        std::vector<Record> roots = parse_one(path, Location{}, true);
        doc.root = std::move(roots.front());
        // A -D the scene never reads is a typo or the wrong scene; Mitsuba refuses it too.
        for (const auto& [key, value] : m_defines)
            if (!m_used.count(key))
                throw Error(ErrorKind::Usage, Location{path},
                            fmt::format("-D {}={}: the scene (and its includes) never uses '${}'", key, value, key));
        register_ids(doc.root, doc);
        check_refs(doc.root, doc);
        check_ref_chains(doc);
        return doc;
    }

private:
    /// Parses one file; the top-level file yields its `<scene>`, an included one the records to merge.
    std::vector<Record> parse_one(const std::string& path, const Location& from, bool top) {
        std::error_code ec;
        if (!fs::is_regular_file(path, ec)) {
            if (top) throw Error(ErrorKind::Input, Location{path}, "scene file not found: '" + path + "'");
            input_error(from, "included file not found: '{}'", path);
        }
        std::string canon = fs::weakly_canonical(path, ec).string();
        if (std::find(m_stack.begin(), m_stack.end(), canon) != m_stack.end())
            input_error(from, "'{}' includes itself (directly or through other files)", path);
        if (m_stack.size() > 64) input_error(from, "includes nested too deeply");

        m_doc->files.push_back(path);
        std::ifstream in(path, std::ios::binary);
        std::stringstream ss;
        ss << in.rdbuf();
        if (!in && !in.eof()) input_error(top ? Location{path} : from, "cannot read '{}'", path);
        std::string text = ss.str();
        LineIndex lines(text);
        // XML is Unicode text: a byte that is not part of valid UTF-8 (a file saved in Latin-1, or
        // damaged) would pass pugixml and end up in ids and file names.
        if (const std::size_t bad = invalid_utf8(text); bad != std::string::npos) {
            auto [l, c] = lines.line_col(std::ptrdiff_t(bad));
            throw Error(ErrorKind::Input, Location{path, l, c},
                        fmt::format("malformed XML: byte 0x{:02X} is not valid UTF-8 (save the file as UTF-8)",
                                    unsigned(static_cast<unsigned char>(text[bad]))));
        }

        // A character reference to what XML does not allow as a character: pugixml writes &#0; as
        // a NUL that silently ends the value there ("8&#0;0" read as 8), and a surrogate or a
        // number beyond U+10FFFF as bytes that are not UTF-8.
        if (const auto [at, code] = bad_char_reference(text); at != std::string::npos) {
            auto [l, c] = lines.line_col(std::ptrdiff_t(at));
            throw Error(ErrorKind::Input, Location{path, l, c},
                        fmt::format("malformed XML: character reference to U+{:04X}, which XML does not allow", code));
        }
        pugi::xml_document xdoc;
        pugi::xml_parse_result res = xdoc.load_buffer(text.data(), text.size(), pugi::parse_default, pugi::encoding_utf8);
        if (!res) {
            auto [l, c] = lines.line_col(res.offset);
            throw Error(ErrorKind::Input, Location{path, l, c}, std::string("malformed XML: ") + res.description());
        }
        std::vector<pugi::xml_node> elems;
        for (pugi::xml_node n : xdoc.children())
            if (n.type() == pugi::node_element) elems.push_back(n);
        if (elems.empty()) throw Error(ErrorKind::Input, Location{path, 1, 1}, "no root element");

        m_stack.push_back(canon);
        FileCtx ctx{path, &lines};
        std::vector<Record> out;
        // An included file is a scene of its own, as in Mitsuba: one <scene> root with a version.
        for (pugi::xml_node n : elems) {
            Location loc = location(ctx, n);
            if (elems.size() != 1 || std::string(n.name()) != "scene") {
                if (top) input_error(loc, "the root element must be a single <scene>, found <{}>", n.name());
                input_error(loc, "the root element of an included file must be a single <scene>, found <{}> (included at {})",
                            n.name(), from.str());
            }
            if (check_version(n, loc) < 2) upgrade_names(n);
            Record scene = convert(ctx, n);
            if (top) {
                out.push_back(std::move(scene));
            } else {
                for (auto& c : scene.children) out.push_back(std::move(c));
            }
        }
        m_stack.pop_back();
        return out;
    }

    struct FileCtx {
        std::string path;
        const LineIndex* lines;
    };

    static Location location(const FileCtx& ctx, const pugi::xml_node& n) {
        // offset_debug() is the offset of the element's name; its '<' is one byte before.
        auto [l, c] = ctx.lines->line_col(n.offset_debug() - 1);
        return Location{ctx.path, l, c};
    }

    /// Replaces every `$name` by its parameter, as Mitsuba 3 does: at each '$' the longest
    /// parameter name that follows it ("$xy" with only x defined reads x, then "y"); a '$' that
    /// no parameter follows is an error ("$", "${x}", "$1" included), as in Mitsuba.
    std::string substitute(const std::string& value, const Location& loc) const {
        if (value.find('$') == std::string::npos) return value;
        std::string out;
        for (std::size_t i = 0; i < value.size(); ++i) {
            if (value[i] != '$') {
                out += value[i];
                continue;
            }
            const std::string* best = nullptr;
            const std::string* best_value = nullptr;
            for (const auto& [key, v] : m_params)
                if ((!best || key.size() > best->size()) && value.compare(i + 1, key.size(), key) == 0) best = &key, best_value = &v;
            if (!best) {
                std::size_t j = i + 1;
                while (j < value.size() && is_ident_char(value[j])) ++j;
                const std::string key = value.substr(i + 1, j - i - 1);
                if (key.empty())
                    input_error(loc, "'$' not followed by a parameter name in \"{}\" (Mitsuba substitutes $name only)", value);
                input_error(loc, "undefined parameter '${}' (declare it with <default name=\"{}\" value=\"...\"/> or pass -D {}=...)",
                            key, key, key);
            }
            out += *best_value;
            m_used.insert(*best);
            i += best->size();
        }
        return out;
    }

    /// Converts one element (already known not to be default/include/path) to a record.
    Record convert(const FileCtx& ctx, const pugi::xml_node& n) {
        Record r;
        r.tag = n.name();
        r.loc = location(ctx, n);
        // Scenes nest a handful of levels; a runaway nesting would otherwise exhaust the stack.
        constexpr int kMaxDepth = 100;
        if (m_depth >= kMaxDepth) input_error(r.loc, "elements nested more than {} levels deep", kMaxDepth);
        struct Deeper {
            int& d;
            explicit Deeper(int& depth) : d(depth) { ++d; }
            ~Deeper() { --d; }
        } deeper(m_depth);
        const auto& table = allowed_attributes();
        auto allowed = table.find(r.tag);
        if (allowed == table.end()) input_error(r.loc, "unknown tag <{}>", r.tag);
        for (pugi::xml_attribute a : n.attributes()) {
            std::string key = a.name();
            if (!allowed->second.count(key)) input_error(r.loc, "unexpected attribute '{}' in <{}>", key, r.tag);
            for (pugi::xml_attribute b = a.next_attribute(); b; b = b.next_attribute())
                if (key == b.name()) input_error(r.loc, "attribute '{}' given twice in <{}>", key, r.tag);
            std::string value = substitute(a.value(), r.loc);
            if (key == "type") r.type = value;
            if (key == "name") r.name = value;
            if (key == "id") r.id = value;
            r.attributes.emplace_back(key, value);
        }
        for (pugi::xml_node c : n.children()) {
            if (c.type() == pugi::node_element) {
                process_child(ctx, c, r.children);
            } else if (c.type() == pugi::node_pcdata || c.type() == pugi::node_cdata) {
                std::string s = c.value();
                if (std::any_of(s.begin(), s.end(), [](char ch) { return !std::isspace(static_cast<unsigned char>(ch)); }))
                    input_error(r.loc, "unexpected text inside <{}>", r.tag);
            }
        }
        return r;
    }

    /// The `version` of a <scene> must read X.Y.Z (Mitsuba refuses a scene without one, or "3.0");
    /// returns its major number.
    int check_version(const pugi::xml_node& scene, const Location& loc) {
        pugi::xml_attribute a = scene.attribute("version");
        if (!a) input_error(loc, "<scene> needs a 'version' attribute, e.g. version=\"3.0.0\"");
        const std::string v = substitute(a.value(), loc);
        static const std::regex form(R"(\d{1,9}\.\d{1,9}\.\d{1,9})");
        if (!std::regex_match(v, form)) input_error(loc, "invalid scene version '{}' (expected X.Y.Z, e.g. \"3.0.0\")", v);
        return std::stoi(v.substr(0, v.find('.')));
    }

    /// Scenes older than 2.0.0 (Mitsuba 0.x) name properties in camelCase; Mitsuba 3 reads them
    /// after renaming to snake_case (toWorld → to_world, sampleCount → sample_count, fovAxis →
    /// fov_axis). Its rule, checked against Mitsuba 3.9: an upper-case letter after a lower-case
    /// one becomes '_' and its lower case, one after an upper-case letter its lower case
    /// (myABCValue → my_abcvalue), any other stays (value2X). <default> names are left alone.
    static void upgrade_names(pugi::xml_node node) {
        for (pugi::xml_node c : node.children()) {
            if (c.type() != pugi::node_element) continue;
            if (std::string(c.name()) != "default")
                if (pugi::xml_attribute a = c.attribute("name")) {
                    const std::string in = a.value();
                    std::string out;
                    for (std::size_t i = 0; i < in.size(); ++i) {
                        const unsigned char ch = static_cast<unsigned char>(in[i]);
                        const unsigned char prev = i ? static_cast<unsigned char>(in[i - 1]) : 0;
                        if (i && std::isupper(ch) && std::islower(prev)) {
                            out += '_';
                            out += char(std::tolower(ch));
                        } else if (i && std::isupper(ch) && std::isupper(prev)) {
                            out += char(std::tolower(ch));
                        } else {
                            out += char(ch);
                        }
                    }
                    a.set_value(out.c_str());
                }
            upgrade_names(c);
        }
    }

    const char* required(const pugi::xml_node& n, const char* key, const Location& loc) {
        pugi::xml_attribute a = n.attribute(key);
        if (!a) input_error(loc, "<{}> needs a '{}' attribute", n.name(), key);
        return a.value();
    }

    void check_attributes(const pugi::xml_node& n, const Location& loc) {
        const auto& allowed = allowed_attributes().at(n.name());
        for (pugi::xml_attribute a : n.attributes()) {
            if (!allowed.count(a.name())) input_error(loc, "unexpected attribute '{}' in <{}>", a.name(), n.name());
            // XML forbids an attribute twice in one element; pugixml keeps both and reads the first.
            for (pugi::xml_attribute b = a.next_attribute(); b; b = b.next_attribute())
                if (std::strcmp(a.name(), b.name()) == 0) input_error(loc, "attribute '{}' given twice in <{}>", a.name(), n.name());
        }
    }

    /// Handles the directives (default, include, path) in document order; other elements are converted.
    void process_child(const FileCtx& ctx, const pugi::xml_node& c, std::vector<Record>& out) {
        std::string tag = c.name();
        Location loc = location(ctx, c);
        if (tag == "default") {
            check_attributes(c, loc);
            std::string name = substitute(required(c, "name", loc), loc);
            std::string value = substitute(required(c, "value", loc), loc);
            if (name.empty() || !is_ident_start(name[0]) ||
                !std::all_of(name.begin(), name.end(), is_ident_char))
                input_error(loc, "invalid parameter name '{}'", name);
            m_params.emplace(name, value);  // an existing entry (-D or earlier default) wins
        } else if (tag == "include") {
            check_attributes(c, loc);
            std::string file = substitute(required(c, "filename", loc), loc);
            fs::path p(file);
            if (p.is_relative()) p = fs::path(ctx.path).parent_path() / p;
            std::vector<Record> recs = parse_one(p.lexically_normal().string(), loc, false);
            for (auto& r : recs) out.push_back(std::move(r));
        } else if (tag == "path") {
            check_attributes(c, loc);
            fs::path p(substitute(required(c, "value", loc), loc));
            if (p.is_relative()) p = fs::path(m_doc->scene_dir) / p;
            std::error_code ec;
            if (!fs::is_directory(p, ec)) input_error(loc, "path: folder '{}' not found", p.string());
            m_doc->search_paths.push_back(p.lexically_normal().string());
        } else if (tag == "scene") {
            input_error(loc, "<scene> may only be the root element");
        } else {
            Record r = convert(ctx, c);
            if (r.tag == "ref" && !r.attr("id")) input_error(r.loc, "<ref> needs an 'id' attribute");
            static const std::set<std::string> needs_value = {"float", "integer", "boolean", "string", "rgb", "matrix"};
            if (needs_value.count(r.tag) && !r.attr("value")) input_error(r.loc, "<{}> needs a 'value' attribute", r.tag);
            if (r.tag == "lookat")
                for (const char* k : {"origin", "target"})
                    if (!r.attr(k)) input_error(r.loc, "<lookat> needs an '{}' attribute", k);
            static const std::set<std::string> objects = {"shape", "bsdf", "texture", "emitter", "sensor", "film",
                                                          "rfilter", "sampler", "integrator", "medium", "phase", "volume"};
            if (objects.count(r.tag) && !r.attr("type")) input_error(r.loc, "<{}> needs a 'type' attribute", r.tag);
            // Values and transform steps are leaves; anything nested in them would be silently lost.
            // A spectrum plugin (<spectrum type="blackbody"> and its <float>s) is an object: the
            // builder says it is not supported, and why.
            const bool spectrum_plugin = r.tag == "spectrum" && r.attr("type");
            if (!objects.count(r.tag) && r.tag != "transform" && !spectrum_plugin && !r.children.empty())
                input_error(r.children.front().loc, "<{}> cannot contain <{}>", r.tag, r.children.front().tag);
            out.push_back(std::move(r));
        }
    }

    static void register_ids(const Record& r, Document& doc) {
        if (r.tag != "ref" && r.attr("id")) {
            if (r.id.empty()) input_error(r.loc, "empty id");
            auto [it, fresh] = doc.ids.emplace(r.id, &r);
            if (!fresh) input_error(r.loc, "duplicate id '{}' (first declared at {})", r.id, it->second->loc.str());
        }
        for (const auto& c : r.children) register_ids(c, doc);
    }

    static void check_refs(const Record& r, const Document& doc) {
        if (r.tag == "ref" && !doc.ids.count(r.id)) input_error(r.loc, "reference to undefined id '{}'", r.id);
        for (const auto& c : r.children) check_refs(c, doc);
    }

    /// The builder follows a <ref> into what it names: a cycle of refs made it recurse until the
    /// stack overflowed (a segfault), and so did a long chain of them. Both are errors at the <ref>
    /// (Mitsuba: "circular reference detected"); no plugin nests anywhere near kMaxChain deep.
    static void check_ref_chains(const Document& doc) {
        constexpr std::size_t kMaxChain = 32;
        std::map<const Record*, std::vector<const Record*>> refs_in;  // element with an id → the <ref>s inside it
        for (const auto& [id, rec] : doc.ids) {
            auto& refs = refs_in[rec];
            std::vector<const Record*> todo{rec};
            while (!todo.empty()) {
                const Record* r = todo.back();
                todo.pop_back();
                for (const Record& c : r->children) {
                    if (c.tag == "ref") refs.push_back(&c);
                    else todo.push_back(&c);
                }
            }
        }
        // Depth-first along the refs, without recursion; `chain`: the longest run of refs from a finished element.
        std::map<const Record*, std::size_t> chain;
        struct Step {
            const Record* rec;
            std::size_t next = 0, longest = 0;
        };
        for (const auto& [id, root] : doc.ids) {
            if (chain.count(root)) continue;
            std::vector<Step> path{{root}};
            while (!path.empty()) {
                Step& step = path.back();
                const auto& refs = refs_in[step.rec];
                if (step.next == refs.size()) {
                    const std::size_t longest = step.longest;
                    chain[step.rec] = longest;
                    path.pop_back();
                    if (!path.empty()) path.back().longest = std::max(path.back().longest, longest + 1);
                    continue;
                }
                const Record* ref = refs[step.next++];
                const Record* target = doc.ids.at(ref->id);
                auto on_path = std::find_if(path.begin(), path.end(), [&](const Step& s) { return s.rec == target; });
                if (on_path != path.end()) {
                    std::string cycle;
                    for (auto it = on_path; it != path.end(); ++it) cycle += "'" + it->rec->id + "' -> ";
                    input_error(ref->loc, "circular reference: {}'{}'", cycle, target->id);
                }
                auto done = chain.find(target);
                if (path.size() + (done == chain.end() ? 0 : done->second) > kMaxChain)
                    input_error(ref->loc, "references chained more than {} deep, from '{}' (an object referring to one that refers on...)",
                                kMaxChain, path.front().rec->id);
                if (done != chain.end()) step.longest = std::max(step.longest, done->second + 1);
                else path.push_back({target});
            }
        }
    }

    std::map<std::string, std::string> m_params;
    std::map<std::string, std::string> m_defines;  ///< the caller's -D, each of which must be used
    mutable std::set<std::string> m_used;           ///< parameters some `$name` has read
    std::vector<std::string> m_stack;
    int m_depth = 0;  ///< elements open in convert (all files)
    Document* m_doc = nullptr;
};

}  // namespace

Document parse_file(const std::string& path, const std::map<std::string, std::string>& defines) {
    return Parser(defines).parse(path);
}

std::string resolve_file(const Document& doc, const std::string& filename, const Location& loc) {
    if (filename.empty()) input_error(loc, "empty filename");
    fs::path p(filename);
    std::error_code ec;
    // Something by that name that is no file (a folder, a pipe, a device such as /dev/zero).
    auto not_a_file = [&](const fs::path& c) {
        input_error(loc, "'{}' is not a regular file (a folder, a pipe or a device)", c.string());
    };
    if (p.is_absolute()) {
        if (fs::is_regular_file(p, ec)) return p.string();
        if (fs::exists(p, ec)) not_a_file(p);
        input_error(loc, "file not found: '{}'", filename);
    }
    std::vector<std::string> dirs{doc.scene_dir};
    dirs.insert(dirs.end(), doc.search_paths.begin(), doc.search_paths.end());
    for (const auto& d : dirs) {
        fs::path candidate = (fs::path(d) / p).lexically_normal();
        if (fs::is_regular_file(candidate, ec)) return candidate.string();
        if (fs::exists(candidate, ec)) not_a_file(candidate);
    }
    std::string searched;
    for (const auto& d : dirs) searched += (searched.empty() ? "" : ", ") + d;
    input_error(loc, "file not found: '{}' (searched {})", filename, searched);
}

}  // namespace delight::scene::xml
