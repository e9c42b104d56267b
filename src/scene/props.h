#pragma once
// Internal to the scene loader: property values (locale-independent, whole-string parsing that
// throws nothing but Error) and Props, the children of one plugin element with a record of what
// the plugin read, so that anything left over is reported as Mitsuba reports it.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "delight/core/error.h"
#include "delight/core/log.h"
#include "delight/core/math.h"
#include "delight/scene/scene.h"
#include "spectrum.h"
#include "xml.h"

namespace delight::scene::props {

using xml::Document;
using xml::Record;

// ---------------------------------------------------------------------------------------------
// Value parsing: locale-independent, whole-string, never throwing anything but Error.

inline std::string trim(const std::string& s) {
    std::size_t a = s.find_first_not_of(" \t\r\n"), b = s.find_last_not_of(" \t\r\n");
    return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

inline std::optional<double> to_double(const std::string& text) {
    std::string s = trim(text);
    if (!s.empty() && s[0] == '+') s.erase(0, 1);
    double v = 0;
    auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
    return v;
}

inline double parse_double(const std::string& text, const Location& loc, const std::string& what) {
    auto v = to_double(text);
    if (!v) input_error(loc, "{}: '{}' is not a finite number", what, text);
    return *v;
}

inline std::vector<double> parse_list(const std::string& text, const Location& loc, const std::string& what) {
    std::vector<double> out;
    std::string cur;
    auto flush = [&] {
        if (!cur.empty()) out.push_back(parse_double(cur, loc, what));
        cur.clear();
    };
    for (char c : text) {
        if (c == ',' || std::isspace(static_cast<unsigned char>(c))) flush();
        else cur += c;
    }
    flush();
    return out;
}

inline Vec3d parse_vec3(const std::string& text, const Location& loc, const std::string& what) {
    auto v = parse_list(text, loc, what);
    if (v.size() == 1) return Vec3d{v[0]};
    if (v.size() != 3) input_error(loc, "{}: expected 3 values, got {} in '{}'", what, v.size(), text);
    return {v[0], v[1], v[2]};
}

/// A vector from `value="x, y, z"` or x/y/z attributes (missing components of a transform step take `fill`).
inline Vec3d vec3_of(const Record& r, const std::string& what, double fill) {
    const std::string* value = r.attr("value");
    bool xyz = r.attr("x") || r.attr("y") || r.attr("z");
    if (value && xyz) input_error(r.loc, "{}: give either 'value' or x/y/z, not both", what);
    if (value) return parse_vec3(*value, r.loc, what);
    Vec3d out{fill};
    const char* keys[3] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
        if (const std::string* s = r.attr(keys[i])) out[i] = parse_double(*s, r.loc, what + "." + keys[i]);
        // A <point> or <vector> is all there or an error (Mitsuba's too); transform steps take `fill`.
        else if (r.tag == "point" || r.tag == "vector")
            input_error(r.loc, "{}: <{}> needs a 'value' or all of x, y, z (no '{}')", what, r.tag, keys[i]);
    }
    return out;
}

/// The colour of a spectrum (wavelengths increasing, at least two) as Mitsuba 3's RGB variants
/// load it: a reflectance seen under D65 and clamped to [0, 1], an emission as it is with
/// negatives clamped to 0; a clamp is warned, as Mitsuba warns.
inline Color spectrum_color(const std::vector<double>& wavelengths, const std::vector<double>& values, const Location& loc,
                            const std::string& what, bool emission) {
    const Vec3d rgb = spectrum_to_linear_srgb(wavelengths, values, !emission);
    for (double x : {rgb.x, rgb.y, rgb.z})
        if (!(std::abs(x) <= double(std::numeric_limits<float>::max())))
            input_error(loc, "{}: the spectrum's colour is beyond the range of a float", what);
    const Color c(float(rgb.x), float(rgb.y), float(rgb.z));
    const Color clamped = emission ? vmax(c, Color{0.0f}) : vmin(vmax(c, Color{0.0f}), Color{1.0f});
    if (clamped.x != c.x || clamped.y != c.y || clamped.z != c.z)
        log::warn("{}: {}: the spectrum's sRGB ({:.6g}, {:.6g}, {:.6g}) is outside the gamut{}: clamped, as Mitsuba does", loc.str(), what,
                  c.x, c.y, c.z, emission ? "" : " of a reflectance");
    return clamped;
}

/// A colour property: <rgb>, <float>, or a <spectrum> (one value, or wavelength:value pairs, which
/// become the linear sRGB Mitsuba 3's RGB variants make of them: a reflectance (`emission`
/// false) seen under D65 and clamped to [0, 1], an emission as it is, negatives clamped to 0;
/// a clamp is warned, as Mitsuba warns).
inline Color parse_color(const Record& r, const std::string& what, bool emission = false) {
    static const std::string kNone;
    const std::string* value_attr = r.attr("value");
    const std::string& value = value_attr ? *value_attr : kNone;  // each kind below says when it is missing
    // Colours are floats: 1e39 would become inf (a light of infinite power, NaN pixels), silently.
    auto as_float = [&](double v) {
        if (!(std::abs(v) <= double(std::numeric_limits<float>::max())))
            input_error(r.loc, "{}: {} is beyond the range of a float", what, v);
        return float(v);
    };
    if (r.tag == "rgb") {
        auto v = parse_list(value, r.loc, what);
        if (v.size() == 1) return Color(as_float(v[0]));
        if (v.size() != 3) input_error(r.loc, "{}: <rgb> needs 1 or 3 values, got {}", what, v.size());
        return Color(as_float(v[0]), as_float(v[1]), as_float(v[2]));
    }
    if (r.tag == "spectrum") {
        if (r.attr("filename")) input_error(r.loc, "{}: a spectrum file is read by the scene builder", what);  // Builder::spectrum_file
        if (r.type == "blackbody")
            input_error(r.loc, "{}: a blackbody spectrum is not supported: Mitsuba 3 evaluates it only in its spectral variants (its RGB "
                        "variants fail on it when rendering), and delight works in RGB as they do; give an <rgb> instead",
                        what);
        if (!r.type.empty())
            input_error(r.loc, "{}: spectrum plugins ('{}') are not supported; give wavelength:value pairs, a file of them, or use <rgb>",
                        what, r.type);
        if (!r.attr("value")) input_error(r.loc, "{}: <spectrum> needs a 'value'", what);
        if (value.find(':') == std::string::npos) {
            auto v = parse_list(value, r.loc, what);
            if (v.size() != 1) input_error(r.loc, "{}: <spectrum> takes one value (or wavelength:value pairs)", what);
            return Color(as_float(v[0]));
        }
        // wavelength:value pairs, separated by commas (or spaces).
        std::string s = value;
        for (char& c : s)
            if (c == ':') c = ' ';
        auto v = parse_list(s, r.loc, what);
        if (v.size() < 4 || v.size() % 2 || std::count(value.begin(), value.end(), ':') != std::ptrdiff_t(v.size() / 2))
            input_error(r.loc, "{}: a spectrum needs at least two wavelength:value pairs", what);
        std::vector<double> wavelengths, values;
        for (std::size_t i = 0; i < v.size(); i += 2) {
            if (!std::isfinite(v[i]) || !std::isfinite(v[i + 1]))
                input_error(r.loc, "{}: pair {} of the spectrum is not finite", what, i / 2 + 1);
            if (!wavelengths.empty() && !(v[i] > wavelengths.back()))
                input_error(r.loc, "{}: the spectrum's wavelengths must increase ({} nm after {} nm)", what, v[i], wavelengths.back());
            wavelengths.push_back(v[i]);
            values.push_back(v[i + 1]);
        }
        return spectrum_color(wavelengths, values, r.loc, what, emission);
    }
    if (r.tag == "float" || r.tag == "integer") return Color(as_float(parse_double(value, r.loc, what)));
    input_error(r.loc, "{}: expected a colour (<rgb>, <spectrum> or <float>), got <{}>", what, r.tag);
}

inline Transform checked(const Transform& t, const Location& loc, const std::string& what) {
    bool ok = false;
    if (!t.matrix.finite()) input_error(loc, "{}: transform is not finite", what);
    t.matrix.inverse(&ok);
    if (!ok) input_error(loc, "{}: degenerate (singular) transform", what);
    return t;
}

/// Whether the linear part is not a rotation (or reflection), as Mitsuba's Transform::has_scale.
inline bool has_scale(const Transform& t) {
    for (int i = 0; i < 3; ++i)
        for (int j = i; j < 3; ++j) {
            double dot = 0;
            for (int k = 0; k < 3; ++k) dot += t.matrix(i, k) * t.matrix(j, k);
            if (std::abs(dot - (i == j ? 1.0 : 0.0)) > 1e-3) return true;
        }
    return false;
}

inline Transform parse_transform(const Record& rec, const std::string& what) {
    Transform acc;
    for (const Record& op : rec.children) {
        Transform t;
        std::string w = what + " <" + op.tag + ">";
        if (op.tag == "translate") {
            t = Transform::translate(vec3_of(op, w, 0.0));
        } else if (op.tag == "scale") {
            t = Transform::scale(vec3_of(op, w, 1.0));
        } else if (op.tag == "rotate") {
            Vec3d axis = vec3_of(op, w, 0.0);
            if (!(length(axis) > 0)) input_error(op.loc, "{}: the rotation axis is zero", w);
            const std::string* angle = op.attr("angle");
            t = Transform::rotate(axis, angle ? parse_double(*angle, op.loc, w + " angle") : 0.0);
        } else if (op.tag == "matrix") {
            auto v = parse_list(*op.attr("value"), op.loc, w);
            Mat4 m = Mat4::identity();
            if (v.size() == 16) {
                for (int i = 0; i < 16; ++i) m.m[i / 4][i % 4] = v[i];
            } else if (v.size() == 9) {
                for (int i = 0; i < 9; ++i) m.m[i / 3][i % 3] = v[i];
            } else {
                input_error(op.loc, "{}: expected 16 or 9 values, got {}", w, v.size());
            }
            t = checked(Transform(m), op.loc, w);
        } else if (op.tag == "lookat") {
            Vec3d o = parse_vec3(*op.attr("origin"), op.loc, w + " origin");
            Vec3d target = parse_vec3(*op.attr("target"), op.loc, w + " target");
            Vec3d dir = target - o;
            if (!(length(dir) > 0)) input_error(op.loc, "{}: origin and target coincide", w);
            Vec3d up;
            if (const std::string* u = op.attr("up")) {
                up = parse_vec3(*u, op.loc, w + " up");
            } else {  // Mitsuba picks any up perpendicular to the view direction
                Frame f(Vec3f(normalize(dir)));
                up = Vec3d(f.s);
            }
            if (!(length(cross(up, normalize(dir))) > 1e-12 * length(up)))
                input_error(op.loc, "{}: 'up' is zero or parallel to the viewing direction", w);
            t = Transform::look_at(o, target, up);
        } else {
            input_error(op.loc, "unexpected <{}> inside <transform>", op.tag);
        }
        if (!t.matrix.finite()) input_error(op.loc, "{}: transform is not finite", w);
        acc = t * acc;  // each child multiplies from the left: the first listed is applied first
    }
    return checked(acc, rec.loc, what);
}

// ---------------------------------------------------------------------------------------------
// Props: the children of one plugin element, with a record of what the plugin read.

inline const std::set<std::string>& property_tags() {
    static const std::set<std::string> s = {"float", "integer", "boolean", "string", "point",
                                            "vector", "rgb", "spectrum", "transform"};
    return s;
}

class Props {
public:
    struct Entry {
        const Record* site;    ///< the element in the plugin (a property, an object, or a <ref>)
        const Record* target;  ///< what it stands for (the referenced record for a <ref>)
        bool used = false;
    };

    Props(const Record& rec, const Document& doc, std::string what) : m_rec(rec), m_what(std::move(what)) {
        for (const Record& c : rec.children) {
            const Record* target = &c;
            if (c.tag == "ref") target = doc.ids.at(c.id);
            if (property_tags().count(c.tag) && c.name.empty())
                input_error(c.loc, "<{}> inside {} needs a 'name' attribute", c.tag, m_what);
            if (c.name.empty()) {
                m_objects.push_back({&c, target});
                continue;
            }
            auto [it, fresh] = m_named.emplace(c.name, Entry{&c, target});
            if (!fresh) input_error(c.loc, "property '{}' of {} is given twice", c.name, m_what);
        }
    }

    const std::string& what() const { return m_what; }
    const Record& record() const { return m_rec; }
    bool has(const std::string& name) const { return m_named.count(name) != 0; }

    /// The element bound to `name` (refs resolved), marked as read; nullptr when absent.
    const Entry* find(const std::string& name) {
        auto it = m_named.find(name);
        if (it == m_named.end()) return nullptr;
        it->second.used = true;
        return &it->second;
    }

    std::optional<double> opt_float(const std::string& name) {
        const Entry* e = find(name);
        if (!e) return std::nullopt;
        expect(*e, name, {"float", "integer"}, "float");
        return parse_double(*e->target->attr("value"), e->site->loc, prop(name));
    }
    double get_float(const std::string& name, double def) { return opt_float(name).value_or(def); }

    std::optional<long long> opt_int(const std::string& name) {
        const Entry* e = find(name);
        if (!e) return std::nullopt;
        expect(*e, name, {"integer"}, "integer");
        std::string s = trim(*e->target->attr("value"));
        long long v = 0;
        auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
        if (s.empty() || ec != std::errc() || end != s.data() + s.size())
            input_error(e->site->loc, "{}: '{}' is not an integer", prop(name), s);
        return v;
    }
    long long get_int(const std::string& name, long long def) { return opt_int(name).value_or(def); }
    int get_int_range(const std::string& name, long long def, long long lo, long long hi) {
        long long v = get_int(name, def);
        if (v < lo || v > hi) input_error(find(name)->site->loc, "{}: {} is out of range [{}, {}]", prop(name), v, lo, hi);
        return int(v);
    }

    bool get_bool(const std::string& name, bool def) {
        const Entry* e = find(name);
        if (!e) return def;
        expect(*e, name, {"boolean"}, "boolean");
        std::string s = trim(*e->target->attr("value"));
        std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
        if (s == "true" || s == "1") return true;
        if (s == "false" || s == "0") return false;
        input_error(e->site->loc, "{}: '{}' is not a boolean (true or false)", prop(name), s);
    }

    std::optional<std::string> opt_string(const std::string& name) {
        const Entry* e = find(name);
        if (!e) return std::nullopt;
        expect(*e, name, {"string"}, "string");
        return *e->target->attr("value");
    }
    std::string get_string(const std::string& name, const std::string& def) { return opt_string(name).value_or(def); }
    /// A string that must be one of `choices`.
    std::string get_choice(const std::string& name, const std::string& def, std::initializer_list<const char*> choices) {
        std::string v = get_string(name, def), list;
        for (const char* c : choices) {
            if (v == c) return v;
            list += (list.empty() ? "" : ", ") + std::string(c);
        }
        input_error(find(name)->site->loc, "{}: '{}' is not one of {}", prop(name), v, list);
    }

    std::optional<Vec3d> opt_point(const std::string& name) {
        const Entry* e = find(name);
        if (!e) return std::nullopt;
        expect(*e, name, {"point", "vector"}, "point");
        return vec3_of(*e->target, prop(name), 0.0);
    }

    std::optional<Transform> opt_transform(const std::string& name) {
        const Entry* e = find(name);
        if (!e) return std::nullopt;
        expect(*e, name, {"transform"}, "transform");
        return parse_transform(*e->target, prop(name));
    }
    Transform get_transform(const std::string& name) { return opt_transform(name).value_or(Transform{}); }

    /// Unnamed object children (refs resolved) with the given tag, marked as read.
    std::vector<const Entry*> objects(const std::string& tag) {
        std::vector<const Entry*> out;
        for (auto& e : m_objects)
            if (e.target->tag == tag) {
                e.used = true;
                out.push_back(&e);
            }
        return out;
    }
    /// At most one unnamed object of `tag`.
    const Entry* one_object(const std::string& tag) {
        auto v = objects(tag);
        if (v.size() > 1) input_error(v[1]->site->loc, "{} has more than one <{}>", m_what, tag);
        return v.empty() ? nullptr : v.front();
    }

    /// Marks properties as read that delight accepts but does not use.
    void accept(std::initializer_list<const char*> names) {
        for (const char* n : names) find(n);
    }
    void accept_all() {
        for (auto& [k, e] : m_named) e.used = true;
        for (auto& e : m_objects) e.used = true;
    }

    /// Throws at the first element nothing read.
    void check() const {
        const Entry* first = nullptr;
        auto consider = [&](const Entry& e) {
            if (!e.used && (!first || e.site->loc.line < first->site->loc.line ||
                            (e.site->loc.line == first->site->loc.line && e.site->loc.col < first->site->loc.col)))
                first = &e;
        };
        for (const auto& [k, e] : m_named) consider(e);
        for (const auto& e : m_objects) consider(e);
        if (!first) return;
        if (first->site->name.empty())
            input_error(first->site->loc, "unexpected <{}> inside {}", first->target->tag, m_what);
        input_error(first->site->loc, "unused property '{}' in {} (not a parameter of this plugin)", first->site->name, m_what);
    }

private:
    std::string prop(const std::string& name) const { return "property '" + name + "' of " + m_what; }
    void expect(const Entry& e, const std::string& name, std::initializer_list<const char*> tags, const char* want) const {
        for (const char* t : tags)
            if (e.target->tag == t) return;
        input_error(e.site->loc, "{} has the wrong type: expected <{}>, got <{}>", prop(name), want, e.target->tag);
    }

    const Record& m_rec;
    std::string m_what;
    std::map<std::string, Entry> m_named;
    std::vector<Entry> m_objects;
};

inline std::string describe(const Record& r) { return r.tag + " '" + (r.id.empty() ? r.type : r.id) + "'"; }

}  // namespace delight::scene::props
