// The "build" half: xml records → Scene. Every plugin reads its properties through Props, which
// remembers what was read, so that anything left over is reported as Mitsuba reports it.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <set>

#include "delight/core/log.h"
#include "delight/image/image.h"
#include "props.h"
#include "shapes.h"
#include "xml.h"

namespace delight::scene {

namespace {

using xml::Document;
using xml::Record;
using namespace props;

// ---------------------------------------------------------------------------------------------

class Builder {
public:
    Builder(const Document& doc, const LoadOptions& opt, const std::string& path) : m_doc(doc), m_opt(opt) {
        m_scene.path = path;
    }

    Scene build() {
        m_scene.files = m_doc.files;
        Props scene(m_doc.root, m_doc, "the scene");
        std::vector<const Record*> top_area;
        for (const Record& c : m_doc.root.children) {
            if (!c.name.empty() || c.tag == "ref") continue;  // reported by check() below
            if (c.tag == "bsdf") {
                bsdf_index(c);
            } else if (c.tag == "texture") {
                build_texture(c);  // validated even when unused, as Mitsuba instantiates it
            } else if (c.tag == "shape") {
                build_shape(c);
            } else if (c.tag == "emitter") {
                if (c.type == "area") {
                    top_area.push_back(&c);
                } else {
                    Emitter e = build_emitter(c);
                    if (e.type == Emitter::Type::Constant)
                        for (const Emitter& o : m_scene.emitters)
                            if (o.type == Emitter::Type::Constant)
                                input_error(c.loc, "only one environment emitter per scene (as Mitsuba); another is at {}", o.loc.str());
                    m_scene.emitters.push_back(std::move(e));
                }
            } else if (c.tag == "sensor") {
                m_scene.sensors.push_back(build_sensor(c));
            } else if (c.tag == "integrator") {
                if (m_scene.integrator.present) input_error(c.loc, "the scene has more than one <integrator>");
                m_scene.integrator = build_integrator(c);
                m_scene.integrator.present = true;
            } else if (c.tag == "medium" || c.tag == "phase" || c.tag == "volume") {
                input_error(c.loc, "<{}> is not supported (delight handles surfaces only)", c.tag);
            } else {
                continue;  // film, sampler, rfilter at scene level: reported by check()
            }
        }
        for (const char* tag : {"bsdf", "texture", "shape", "emitter", "sensor", "integrator"}) scene.objects(tag);
        scene.check();
        for (const Record* a : top_area)
            if (!m_used_area.count(a)) input_error(a->loc, "an area emitter must be attached to a shape");
        // A shape without an id is named type_index; where that is another shape's id (ids in the
        // file are unique already), it takes the first free type_index_k: one file per shape.
        std::set<std::string> taken;
        for (const Mesh& m : m_scene.meshes)
            if (m.has_id) taken.insert(m.id);
        for (Mesh& m : m_scene.meshes) {
            if (m.has_id) continue;
            const std::string base = m.id;
            for (int k = 2; taken.count(m.id); ++k) m.id = base + "_" + std::to_string(k);
            taken.insert(m.id);
        }
        return std::move(m_scene);
    }

private:
    /// A file the scene refers to (xml::resolve_file), recorded in Scene::files.
    std::string resolve(const std::string& filename, const Location& loc) {
        std::string path = xml::resolve_file(m_doc, filename, loc);
        if (std::find(m_scene.files.begin(), m_scene.files.end(), path) == m_scene.files.end()) m_scene.files.push_back(path);
        return path;
    }
    /// A colour property, a spectrum file (<spectrum filename>) read here (it needs the scene's
    /// folders), the rest by parse_color.
    Color colour_of(const Record& r, const std::string& what, bool emission) {
        if (r.tag != "spectrum" || !r.attr("filename")) return parse_color(r, what, emission);
        if (r.attr("value")) input_error(r.loc, "{}: a <spectrum> takes a 'value' or a 'filename', not both", what);
        const std::string path = resolve(*r.attr("filename"), r.loc);
        std::ifstream in(path);
        if (!in) throw Error(ErrorKind::IO, r.loc, fmt::format("{}: cannot read the spectrum file '{}'", what, path));
        // Mitsuba's spectrum files: a wavelength (nm) and a value per line; '#' starts a comment.
        std::vector<double> wavelengths, values;
        std::string line;
        for (int n = 1; std::getline(in, line); ++n) {
            if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
            for (char& c : line)
                if (c == '\t' || c == '\r' || c == ',') c = ' ';
            const Location at{path, n, 1};
            std::vector<double> v = parse_list(line, at, "spectrum file '" + path + "'");
            if (v.empty()) continue;
            if (v.size() != 2) input_error(at, "spectrum file '{}': line {}: expected a wavelength and a value, got {} numbers", path, n, v.size());
            if (!std::isfinite(v[0]) || !std::isfinite(v[1])) input_error(at, "spectrum file '{}': line {}: not finite", path, n);
            if (!wavelengths.empty() && !(v[0] > wavelengths.back()))
                input_error(at, "spectrum file '{}': line {}: the wavelengths must increase ({} nm after {} nm)", path, n, v[0],
                            wavelengths.back());
            wavelengths.push_back(v[0]);
            values.push_back(v[1]);
        }
        if (wavelengths.size() < 2) input_error(r.loc, "{}: the spectrum file '{}' holds {} wavelength(s), at least two are needed", what, path,
                                                wavelengths.size());
        return spectrum_color(wavelengths, values, r.loc, what, emission);
    }
    // --- textures and BSDFs ------------------------------------------------------------------
    /// A texture referenced from several places is read once.
    Texture build_texture(const Record& r) {
        auto it = m_texture_cache.find(&r);
        if (it != m_texture_cache.end()) return it->second;
        Texture t = read_texture(r);
        m_texture_cache.emplace(&r, t);
        return t;
    }

    Texture read_texture(const Record& r) {
        if (r.type != "bitmap") input_error(r.loc, "unsupported texture type '{}' (only 'bitmap')", r.type);
        Props p(r, m_doc, "texture '" + (r.id.empty() ? r.type : r.id) + "'");
        Texture t;
        t.is_bitmap = true;
        t.loc = r.loc;
        auto filename = p.opt_string("filename");
        if (!filename) input_error(r.loc, "bitmap texture needs a 'filename'");
        t.filename = resolve(*filename, p.find("filename")->site->loc);
        std::string filter = p.get_choice("filter_type", "bilinear", {"bilinear", "nearest"});
        t.filter = filter == "nearest" ? FilterType::Nearest : FilterType::Bilinear;
        std::string wrap = p.get_choice("wrap_mode", "repeat", {"repeat", "mirror", "clamp"});
        t.wrap = wrap == "mirror" ? WrapMode::Mirror : wrap == "clamp" ? WrapMode::Clamp : WrapMode::Repeat;
        t.raw = p.get_bool("raw", false);
        t.to_uv = p.get_transform("to_uv");
        p.accept({"format", "accel"});  // storage details of Mitsuba's, no effect on values
        p.check();

        image::ImageInfo info;
        image::Image img;
        try {
            img = image::read(t.filename, &info);
        } catch (const Error& e) {
            input_error(r.loc, "cannot read texture '{}': {}", t.filename, e.what());
        }
        if (img.empty() || img.channels() < 1) input_error(r.loc, "texture '{}' is empty", t.filename);
        // Keep RGB only: grey is replicated, alpha dropped (Mitsuba's reflectance ignores alpha).
        image::Image rgb(img.width(), img.height(), 3);
        std::size_t bad = 0;  // NaN, ±inf or negative texels: 0 here, with a warning
        for (int y = 0; y < img.height(); ++y)
            for (int x = 0; x < img.width(); ++x) {
                int c = img.channels();
                Color v = c >= 3 ? Color{img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2)} : Color{img.at(x, y, 0)};
                if (!(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) && v.x >= 0 && v.y >= 0 && v.z >= 0)) {
                    ++bad;
                    v = Color{0.0f};
                }
                rgb.set_rgb(x, y, v);
            }
        if (bad)
            log::warn("{}: texture '{}': {} texel(s) NaN, infinite or negative, read as 0", r.loc.str(), t.filename, bad);
        if (!t.raw && info.srgb_encoded) image::srgb_to_linear(rgb);
        t.bitmap = std::make_shared<const image::Image>(std::move(rgb));
        return t;
    }

    /// A colour or a texture bound to `name` (default `def`).
    Texture texture_or_color(Props& p, const std::string& name, const Color& def) {
        const Props::Entry* e = p.find(name);
        if (!e) return Texture::constant(def);
        if (e->target->tag == "texture") return build_texture(*e->target);
        const Color c = colour_of(*e->target, "property '" + name + "' of " + p.what(), false);
        // A reflectance below 0 is no material (a bitmap's negative texels are read as 0, with a
        // warning; a constant is one number the user wrote).
        if (c.x < 0.0f || c.y < 0.0f || c.z < 0.0f)
            input_error(e->site->loc, "property '{}' of {}: ({}, {}, {}) has a negative component", name, p.what(), c.x, c.y, c.z);
        Texture t = Texture::constant(c);
        t.loc = e->site->loc;
        return t;
    }

    /// An emitter's colour (spectra as emission: not weighted by D65, not bounded by 1).
    Color color(Props& p, const std::string& name, const Color& def) {
        const Props::Entry* e = p.find(name);
        if (!e) return def;
        if (e->target->tag == "texture")
            input_error(e->site->loc, "property '{}' of {}: a texture is not supported here", name, p.what());
        return colour_of(*e->target, "property '" + name + "' of " + p.what(), true);
    }
    /// A light's radiance or intensity: no component may be negative.
    Color emission(Props& p, const std::string& name) {
        const Color c = color(p, name, Color{1.0f});
        if (c.x < 0.0f || c.y < 0.0f || c.z < 0.0f) {
            const Props::Entry* e = p.find(name);
            input_error(e ? e->site->loc : Location{}, "property '{}' of {}: ({}, {}, {}) has a negative component", name, p.what(),
                        c.x, c.y, c.z);
        }
        return c;
    }

    Bsdf build_bsdf(const Record& r) {
        Bsdf b;
        b.id = r.id;
        b.loc = r.loc;
        b.type = r.type;
        Props p(r, m_doc, "bsdf '" + (r.id.empty() ? r.type : r.id) + "'");
        static const std::set<std::string> others = {
            "conductor", "roughconductor", "plastic", "roughplastic", "dielectric", "thindielectric",
            "roughdielectric", "principled", "principledthin", "blendbsdf", "mask", "bumpmap", "normalmap",
            "measured", "pplastic", "hair", "polarizer", "retarder", "circular", "null", "measured_polarized"};
        if (r.type == "diffuse") {
            b.reflectance = texture_or_color(p, "reflectance", Color{0.5f});
        } else if (r.type == "twosided") {
            auto inner = p.objects("bsdf");
            if (inner.empty()) input_error(r.loc, "twosided needs a nested <bsdf>");
            if (inner.size() > 2) input_error(inner[2]->site->loc, "twosided takes one or two <bsdf>");
            Bsdf in = build_bsdf(*inner[0]->target);
            if (inner.size() == 2) {
                // Different front and back materials: not a diffuse model delight can recover.
                b.type = "twosided";
            } else {
                if (in.twosided) input_error(inner[0]->site->loc, "twosided inside twosided");
                b.type = in.type;
                b.reflectance = in.reflectance;
            }
            b.twosided = true;
        } else if (others.count(r.type)) {
            p.accept_all();  // parsed leniently: require_diffuse() reports the type where it matters
        } else {
            input_error(r.loc, "unknown bsdf type '{}'", r.type);
        }
        p.check();
        return b;
    }

    int bsdf_index(const Record& r) {
        auto it = m_bsdf_cache.find(&r);
        if (it != m_bsdf_cache.end()) return it->second;
        Bsdf b = build_bsdf(r);
        m_scene.bsdfs.push_back(std::move(b));
        int idx = int(m_scene.bsdfs.size()) - 1;
        m_bsdf_cache[&r] = idx;
        return idx;
    }

    int default_bsdf(bool emitter) {
        int& slot = emitter ? m_default_black : m_default_grey;
        if (slot < 0) {
            Bsdf b;  // Mitsuba: diffuse 0.5, or 0 when the shape is an emitter
            b.reflectance = Texture::constant(Color{emitter ? 0.0f : 0.5f});
            m_scene.bsdfs.push_back(b);
            slot = int(m_scene.bsdfs.size()) - 1;
        }
        return slot;
    }

    // --- shapes -------------------------------------------------------------------------------
    void build_shape(const Record& r) {
        std::size_t index = m_scene.meshes.size();
        Props p(r, m_doc, describe(r));
        Mesh mesh;
        Transform to_world = p.get_transform("to_world");
        bool flip_normals = p.get_bool("flip_normals", false);
        bool face_normals = false;
        std::string what = "shape '" + (r.id.empty() ? r.type : r.id) + "'";
        if (r.type == "obj" || r.type == "ply") {
            auto filename = p.opt_string("filename");
            if (!filename) input_error(r.loc, "{} needs a 'filename'", what);
            std::string path = resolve(*filename, p.find("filename")->site->loc);
            face_normals = p.get_bool("face_normals", false);
            bool flip_tc = p.get_bool("flip_tex_coords", r.type == "obj");
            mesh = r.type == "obj" ? shapes::load_obj(path, flip_tc, face_normals, r.loc)
                                   : shapes::load_ply(path, flip_tc, face_normals, r.loc);
            mesh.filename = path;
            what = "mesh '" + path + "'";
        } else if (r.type == "serialized") {
            auto filename = p.opt_string("filename");
            if (!filename) input_error(r.loc, "{} needs a 'filename'", what);
            std::string path = resolve(*filename, p.find("filename")->site->loc);
            face_normals = p.get_bool("face_normals", false);
            const int index = p.get_int_range("shape_index", 0, 0, 2147483647);
            mesh = shapes::load_serialized(path, index, face_normals, r.loc);
            mesh.filename = path;
            what = "mesh '" + path + "'";
        } else if (r.type == "rectangle") {
            mesh = shapes::make_rectangle();
        } else if (r.type == "cube") {
            mesh = shapes::make_cube();
        } else if (r.type == "disk") {
            mesh = shapes::make_disk(m_opt.disk_segments);
        } else if (r.type == "sphere") {
            Vec3d center = p.opt_point("center").value_or(Vec3d{0, 0, 0});
            double radius = p.get_float("radius", 1.0);
            if (!(radius > 0)) input_error(p.find("radius")->site->loc, "sphere radius must be positive");
            to_world = to_world * Transform::translate(center) * Transform::scale(Vec3d{radius});
            mesh = shapes::make_sphere(m_opt.sphere_segments);
        } else if (r.type == "cylinder") {
            // As Mitsuba: to_world · translate(p0) · frame(p1 − p0) · scale(radius, radius, |p1 − p0|).
            const Vec3d p0 = p.opt_point("p0").value_or(Vec3d{0, 0, 0}), p1 = p.opt_point("p1").value_or(Vec3d{0, 0, 1});
            const double radius = p.get_float("radius", 1.0);
            if (!(radius > 0) || !std::isfinite(radius))
                input_error(p.find("radius") ? p.find("radius")->site->loc : r.loc, "cylinder radius must be positive");
            const Vec3d d = p1 - p0;
            const double len = length(d);
            if (!(len > 0) || !std::isfinite(len)) input_error(r.loc, "cylinder: p0 and p1 must be distinct points");
            const Frame f(Vec3f(d / len));
            Mat4 frame = Mat4::identity();
            for (int row = 0; row < 3; ++row) {
                frame.m[row][0] = double(f.s[row]);
                frame.m[row][1] = double(f.t[row]);
                frame.m[row][2] = d[row] / len;
            }
            to_world = to_world * Transform::translate(p0) * Transform(frame) * Transform::scale(Vec3d{radius, radius, len});
            mesh = shapes::make_cylinder(m_opt.sphere_segments);
        } else {
            input_error(r.loc, "unsupported shape type '{}' (obj, ply, serialized, rectangle, cube, disk, sphere, cylinder)", r.type);
        }
        mesh.type = r.type;
        mesh.loc = r.loc;
        mesh.has_id = !r.id.empty();
        mesh.id = mesh.has_id ? r.id : r.type + "_" + std::to_string(index);

        const Props::Entry* bsdf = p.one_object("bsdf");
        const Props::Entry* em = p.one_object("emitter");
        int emitter = -1;
        if (em) {
            const Record& er = *em->target;
            if (er.type != "area")
                input_error(em->site->loc, "a shape can only carry an 'area' emitter, not '{}'", er.type);
            m_used_area.insert(&er);
            Emitter e = build_emitter(er);
            e.shape = int(index);
            m_scene.emitters.push_back(std::move(e));
            emitter = int(m_scene.emitters.size()) - 1;
        }
        p.check();
        if (r.type == "rectangle" || r.type == "disk" || r.type == "sphere" || r.type == "cylinder")
            shapes::place_analytic(r.type, to_world, mesh, flip_normals, r.loc);
        shapes::finish_mesh(mesh, to_world, flip_normals, face_normals, what, r.loc);
        mesh.bsdf = bsdf ? bsdf_index(*bsdf->target) : default_bsdf(emitter >= 0);
        mesh.emitter = emitter;
        m_scene.meshes.push_back(std::move(mesh));
    }

    // --- emitters -----------------------------------------------------------------------------
    Emitter build_emitter(const Record& r) {
        Emitter e;
        e.id = r.id;
        e.loc = r.loc;
        Props p(r, m_doc, describe(r));
        if (r.type == "area") {
            e.type = Emitter::Type::Area;
            e.radiance = emission(p, "radiance");
        } else if (r.type == "constant") {
            e.type = Emitter::Type::Constant;
            e.radiance = emission(p, "radiance");
        } else if (r.type == "point" || r.type == "spot") {
            e.type = r.type == "point" ? Emitter::Type::Point : Emitter::Type::Spot;
            e.intensity = emission(p, "intensity");
            auto pos = p.opt_point("position");
            auto tw = p.opt_transform("to_world");
            if (pos && tw) input_error(r.loc, "{}: give either 'position' or 'to_world', not both", describe(r));
            e.to_world = pos ? Transform::translate(*pos) : tw.value_or(Transform{});
            if (r.type == "spot") {
                e.cutoff_angle = p.get_float("cutoff_angle", 20.0);
                e.beam_width = p.get_float("beam_width", 0.75 * e.cutoff_angle);
                if (!(e.cutoff_angle > 0 && e.cutoff_angle <= 180))
                    input_error(r.loc, "spot: cutoff_angle must lie in (0, 180] degrees");
                if (!(e.beam_width >= 0 && e.beam_width <= e.cutoff_angle))
                    input_error(r.loc, "spot: beam_width must lie in [0, cutoff_angle]");
                if (const Props::Entry* t = p.find("texture")) {
                    if (t->target->tag != "texture")
                        input_error(t->site->loc, "spot: 'texture' must be a <texture>, got <{}>", t->target->tag);
                    e.texture = build_texture(*t->target);
                }
            }
        } else if (r.type == "directional") {
            // Mitsuba: light travelling along `direction`, or along local +z of `to_world`.
            e.type = Emitter::Type::Directional;
            e.irradiance = emission(p, "irradiance");
            auto dir = p.opt_point("direction");
            auto tw = p.opt_transform("to_world");
            if (dir && tw) input_error(r.loc, "{}: give either 'direction' or 'to_world', not both", describe(r));
            const Vec3d d = dir ? *dir : tw ? tw->vector(Vec3d{0, 0, 1}) : Vec3d{0, 0, 1};
            if (!(length(d) > 0.0) || !std::isfinite(length(d))) input_error(r.loc, "{}: the direction is zero or not finite", describe(r));
            e.direction = d / length(d);
        } else {
            input_error(r.loc, "unsupported emitter type '{}' (area, point, spot, constant, directional)", r.type);
        }
        p.check();
        return e;
    }

    // --- sensors ------------------------------------------------------------------------------
    ReconstructionFilter build_rfilter(const Record& r) {
        Props p(r, m_doc, describe(r));
        ReconstructionFilter f;
        if (r.type == "box") {
            f.type = ReconstructionFilter::Type::Box;
            f.radius = 0.5;
        } else if (r.type == "tent") {
            f.type = ReconstructionFilter::Type::Tent;
            f.radius = p.get_float("radius", 1.0);
            if (!(f.radius > 0)) input_error(r.loc, "tent radius must be positive");
        } else if (r.type == "gaussian") {
            f.type = ReconstructionFilter::Type::Gaussian;
            f.stddev = p.get_float("stddev", 0.5);
            if (!(f.stddev > 0)) input_error(r.loc, "gaussian stddev must be positive");
            f.radius = 4.0 * f.stddev;
        } else {
            input_error(r.loc, "unsupported rfilter type '{}' (box, tent, gaussian)", r.type);
        }
        p.check();
        return f;
    }

    Sensor build_sensor(const Record& r) {
        if (r.type == "thinlens")
            log::warn("{}: thinlens sensor treated as a pinhole perspective camera", r.loc.str());
        else if (r.type != "perspective")
            input_error(r.loc, "unsupported sensor type '{}' (perspective only)", r.type);
        Props p(r, m_doc, describe(r));
        Sensor s;
        s.id = r.id;
        s.loc = r.loc;

        FilmRect film;
        film.width = 768;
        film.height = 576;
        if (const Props::Entry* fe = p.one_object("film")) {
            const Record& fr = *fe->target;
            if (fr.type != "hdrfilm") input_error(fr.loc, "unsupported film type '{}' (hdrfilm only)", fr.type);
            Props fp(fr, m_doc, describe(fr));
            film.width = fp.get_int_range("width", 768, 1, 1 << 20);
            film.height = fp.get_int_range("height", 576, 1, 1 << 20);
            film.crop_x = fp.get_int_range("crop_offset_x", 0, 0, film.width - 1);
            film.crop_y = fp.get_int_range("crop_offset_y", 0, 0, film.height - 1);
            film.crop_w = fp.get_int_range("crop_width", film.width - film.crop_x, 1, film.width - film.crop_x);
            film.crop_h = fp.get_int_range("crop_height", film.height - film.crop_y, 1, film.height - film.crop_y);
            s.sample_border = fp.get_bool("sample_border", false);
            if (const auto pf = fp.opt_string("pixel_format"); pf && *pf != "rgb" && *pf != "rgba")
                log::warn("{}: film pixel_format '{}': delight renders and reads RGB", fp.find("pixel_format")->site->loc.str(), *pf);
            fp.accept({"component_format", "file_format", "banner", "high_quality_edges", "compensate"});
            if (const Props::Entry* rf = fp.one_object("rfilter")) s.rfilter = build_rfilter(*rf->target);
            fp.check();
        } else {
            film.crop_w = film.width;
            film.crop_h = film.height;
        }
        if (const Props::Entry* se = p.one_object("sampler")) {
            const Record& sr = *se->target;
            static const std::set<std::string> samplers = {"independent", "stratified", "multijitter", "ldsampler", "orthogonal"};
            if (!samplers.count(sr.type)) input_error(sr.loc, "unknown sampler type '{}'", sr.type);
            Props sp(sr, m_doc, describe(sr));
            s.sample_count = sp.get_int_range("sample_count", 4, 1, (1LL << 31) - 1);
            sp.accept({"seed", "jitter", "strength"});
            sp.check();
        }

        Transform to_world = p.get_transform("to_world");
        if (has_scale(to_world))  // Mitsuba's test: the rows of the 3x3 part orthonormal within 1e-3
            input_error(p.find("to_world")->site->loc,
                        "property 'to_world' of {}: a camera transform may not scale (Mitsuba refuses it); "
                        "use lookat, rotate and translate", describe(r));
        if (p.has("fov") && p.has("focal_length"))
            input_error(r.loc, "{}: give either 'fov' or 'focal_length', not both", describe(r));
        double fov = 0;
        FovAxis axis = FovAxis::X;
        if (p.has("fov")) {
            fov = p.get_float("fov", 0);
            std::string a = p.get_choice("fov_axis", "x", {"x", "y", "diagonal", "smaller", "larger"});
            axis = a == "y" ? FovAxis::Y : a == "diagonal" ? FovAxis::Diagonal : a == "smaller" ? FovAxis::Smaller
                 : a == "larger" ? FovAxis::Larger : FovAxis::X;
            if (!(fov > 0 && fov < 180)) input_error(p.find("fov")->site->loc, "fov must lie in (0, 180) degrees");
        } else {
            double f = 50.0;
            if (const Props::Entry* fe = p.find("focal_length")) {
                const Location& loc = fe->site->loc;
                if (fe->target->tag == "string") {
                    std::string v = trim(*fe->target->attr("value"));
                    if (v.size() > 2 && v.substr(v.size() - 2) == "mm") v = v.substr(0, v.size() - 2);
                    auto d = to_double(v);
                    if (!d) input_error(loc, "focal_length '{}' does not parse (expected e.g. \"50mm\")", *fe->target->attr("value"));
                    f = *d;
                } else {
                    f = p.get_float("focal_length", 50.0);
                }
                if (!(f > 0)) input_error(loc, "focal_length must be positive");
            }
            fov = PerspectiveCamera::fov_from_focal_length(f);
            axis = FovAxis::Diagonal;
        }
        double near_clip = p.get_float("near_clip", 0.01), far_clip = p.get_float("far_clip", 1e4);
        if (!(near_clip > 0)) input_error(r.loc, "near_clip must be greater than zero");
        if (!(near_clip < far_clip)) input_error(r.loc, "near_clip must be smaller than far_clip");
        double ppo_x = p.get_float("principal_point_offset_x", 0.0), ppo_y = p.get_float("principal_point_offset_y", 0.0);
        p.accept({"focus_distance", "aperture_radius", "shutter_open", "shutter_close", "srf"});
        p.check();
        s.camera = PerspectiveCamera(to_world, fov, axis, film, near_clip, far_clip, ppo_x, ppo_y);
        return s;
    }

    // --- integrator ---------------------------------------------------------------------------
    IntegratorSettings build_integrator(const Record& r) {
        static const std::set<std::string> known = {
            "path", "direct", "ptracer", "prb", "prb_basic", "prbvolpath", "volpath", "volpathmis", "aov",
            "moment", "depth", "stokes", "direct_projective", "prb_projective", "prb_reparam", "volprim_rf"};
        if (!known.count(r.type)) input_error(r.loc, "unknown integrator type '{}'", r.type);
        Props p(r, m_doc, describe(r));
        IntegratorSettings s;
        s.type = r.type;
        // Wrappers (moment, aov, …) render with their nested integrator: take the innermost.
        std::vector<const Record*> nested;
        for (const Props::Entry* e : p.objects("integrator")) nested.push_back(e->target);
        for (const Record& c : r.children)
            if (!c.name.empty() && c.tag == "integrator") {
                p.find(c.name);
                nested.push_back(&c);
            }
        if (!nested.empty()) {
            s = build_integrator(*nested.front());
            for (std::size_t i = 1; i < nested.size(); ++i) build_integrator(*nested[i]);  // validated
            p.accept({"aovs"});
            p.check();
            return s;
        }
        if (r.type == "direct") {
            s.max_depth = 2;
            p.accept({"emitter_samples", "bsdf_samples", "shading_samples"});
        } else {
            s.max_depth = p.get_int_range("max_depth", -1, -1, 1LL << 30);
        }
        s.hide_emitters = p.get_bool("hide_emitters", false);
        p.accept({"rr_depth", "samples_per_pass", "timeout", "aovs", "sppc", "sppp", "sppi", "guiding",
                  "guiding_proj", "guiding_rounds", "proj_seed_spp", "reparam_rays", "reparam_kappa",
                  "reparam_exp", "reparam_antithetic", "reparam_unroll", "emitter_samples", "bsdf_samples"});
        p.check();
        return s;
    }

    const Document& m_doc;
    const LoadOptions& m_opt;
    Scene m_scene;
    std::map<const Record*, int> m_bsdf_cache;
    std::map<const Record*, Texture> m_texture_cache;
    std::set<const Record*> m_used_area;
    int m_default_grey = -1, m_default_black = -1;
};

}  // namespace

Scene load_scene(const std::string& path, const LoadOptions& options) {
    Document doc = xml::parse_file(path, options.defines);
    return Builder(doc, options, path).build();
}

}  // namespace delight::scene
