#include "delight/export/mitsuba_xml.h"

#include <filesystem>

#include <fmt/format.h>

namespace delight::exporter {

namespace {

std::string rgb(const Color& c) { return fmt::format("{:.9g}, {:.9g}, {:.9g}", c.x, c.y, c.z); }

std::string matrix(const Transform& t) {
    std::string s;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) s += fmt::format("{}{:.17g}", s.empty() ? "" : " ", t.matrix(r, c));
    return fmt::format("<transform name=\"to_world\"><matrix value=\"{}\"/></transform>", s);
}

std::string xml_escape(const std::string& in) {
    std::string out;
    for (char c : in) {
        switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            default: out += c;
        }
    }
    return out;
}

const char* filter_name(scene::ReconstructionFilter::Type t) {
    switch (t) {
        case scene::ReconstructionFilter::Type::Box: return "box";
        case scene::ReconstructionFilter::Type::Tent: return "tent";
        case scene::ReconstructionFilter::Type::Gaussian: return "gaussian";
    }
    return "box";
}

std::string texture_xml(const scene::Texture& t, const std::string& name, const std::string& indent) {
    const char* wrap = t.wrap == scene::WrapMode::Repeat ? "repeat" : (t.wrap == scene::WrapMode::Mirror ? "mirror" : "clamp");
    std::string s = fmt::format("{}<texture type=\"bitmap\" name=\"{}\">\n", indent, name);
    s += fmt::format("{}    <string name=\"filename\" value=\"{}\"/>\n", indent,
                     xml_escape(std::filesystem::absolute(t.filename).string()));
    s += fmt::format("{}    <string name=\"filter_type\" value=\"{}\"/>\n", indent,
                     t.filter == scene::FilterType::Bilinear ? "bilinear" : "nearest");
    s += fmt::format("{}    <string name=\"wrap_mode\" value=\"{}\"/>\n", indent, wrap);
    if (t.raw) s += fmt::format("{}    <boolean name=\"raw\" value=\"true\"/>\n", indent);
    s += fmt::format("{}</texture>\n", indent);
    return s;
}

}  // namespace

std::string mitsuba_scene_xml(const scene::Scene& sc, const std::vector<ExportedShape>& shapes) {
    std::string s = "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n";
    s += "<!-- Written by delight: the recovered albedo textures on the input scene's geometry, lights and sensors. -->\n";
    s += "<scene version=\"3.0.0\">\n";
    s += fmt::format("    <integrator type=\"path\"><integer name=\"max_depth\" value=\"{}\"/></integrator>\n",
                     sc.integrator.max_depth);
    for (const auto& se : sc.sensors) {
        const auto& cam = se.camera;
        const auto& f = cam.film();
        s += se.id.empty() ? "    <sensor type=\"perspective\">\n" : fmt::format("    <sensor type=\"perspective\" id=\"{}\">\n", xml_escape(se.id));
        s += fmt::format("        <float name=\"fov\" value=\"{:.17g}\"/>\n        <string name=\"fov_axis\" value=\"x\"/>\n",
                         cam.x_fov_deg());
        s += fmt::format("        <float name=\"near_clip\" value=\"{:.9g}\"/>\n        <float name=\"far_clip\" value=\"{:.9g}\"/>\n",
                         cam.near_clip(), cam.far_clip());
        if (cam.ppo_x() != 0.0 || cam.ppo_y() != 0.0)
            s += fmt::format("        <float name=\"principal_point_offset_x\" value=\"{:.17g}\"/>\n"
                             "        <float name=\"principal_point_offset_y\" value=\"{:.17g}\"/>\n",
                             cam.ppo_x(), cam.ppo_y());
        s += "        " + matrix(cam.to_world()) + "\n";
        s += fmt::format("        <sampler type=\"independent\"><integer name=\"sample_count\" value=\"{}\"/></sampler>\n",
                         se.sample_count);
        s += "        <film type=\"hdrfilm\">\n";
        s += fmt::format("            <integer name=\"width\" value=\"{}\"/><integer name=\"height\" value=\"{}\"/>\n", f.width,
                         f.height);
        if (f.crop_w != f.width || f.crop_h != f.height || f.crop_x || f.crop_y)
            s += fmt::format("            <integer name=\"crop_offset_x\" value=\"{}\"/><integer name=\"crop_offset_y\" value=\"{}\"/>\n"
                             "            <integer name=\"crop_width\" value=\"{}\"/><integer name=\"crop_height\" value=\"{}\"/>\n",
                             f.crop_x, f.crop_y, f.crop_w, f.crop_h);
        if (se.sample_border) s += "            <boolean name=\"sample_border\" value=\"true\"/>\n";
        const auto& rf = se.rfilter;
        if (rf.type == scene::ReconstructionFilter::Type::Gaussian)
            s += fmt::format("            <rfilter type=\"gaussian\"><float name=\"stddev\" value=\"{:.9g}\"/></rfilter>\n", rf.stddev);
        else if (rf.type == scene::ReconstructionFilter::Type::Tent)
            s += fmt::format("            <rfilter type=\"tent\"><float name=\"radius\" value=\"{:.9g}\"/></rfilter>\n", rf.radius);
        else
            s += fmt::format("            <rfilter type=\"{}\"/>\n", filter_name(rf.type));
        s += "            <string name=\"pixel_format\" value=\"rgb\"/>\n        </film>\n    </sensor>\n";
    }
    for (const auto& e : sc.emitters) {
        std::string id = e.id.empty() ? "" : fmt::format(" id=\"{}\"", xml_escape(e.id));
        switch (e.type) {
            case scene::Emitter::Type::Area: break;  // written inside its shape
            case scene::Emitter::Type::Point:
                s += fmt::format("    <emitter type=\"point\"{}>\n        <rgb name=\"intensity\" value=\"{}\"/>\n        {}\n    </emitter>\n",
                                 id, rgb(e.intensity), matrix(e.to_world));
                break;
            case scene::Emitter::Type::Spot:
                s += fmt::format("    <emitter type=\"spot\"{}>\n        <rgb name=\"intensity\" value=\"{}\"/>\n"
                                 "        <float name=\"cutoff_angle\" value=\"{:.17g}\"/>\n        <float name=\"beam_width\" value=\"{:.17g}\"/>\n        {}\n",
                                 id, rgb(e.intensity), e.cutoff_angle, e.beam_width, matrix(e.to_world));
                if (e.texture && e.texture->is_bitmap) s += texture_xml(*e.texture, "texture", "        ");
                s += "    </emitter>\n";
                break;
            case scene::Emitter::Type::Constant:
                s += fmt::format("    <emitter type=\"constant\"{}>\n        <rgb name=\"radiance\" value=\"{}\"/>\n    </emitter>\n", id,
                                 rgb(e.radiance));
                break;
            case scene::Emitter::Type::Directional:
                s += fmt::format("    <emitter type=\"directional\"{}>\n        <rgb name=\"irradiance\" value=\"{}\"/>\n"
                                 "        <vector name=\"direction\" value=\"{:.17g}, {:.17g}, {:.17g}\"/>\n    </emitter>\n",
                                 id, rgb(e.irradiance), e.direction.x, e.direction.y, e.direction.z);
                break;
        }
    }
    for (const auto& es : shapes) {
        const scene::Mesh& m = sc.meshes[es.shape];
        s += fmt::format("    <shape type=\"obj\" id=\"{}\">\n", xml_escape(m.id));
        s += fmt::format("        <string name=\"filename\" value=\"{}\"/>\n", xml_escape(es.mesh_file));
        if (m.face_normals) s += "        <boolean name=\"face_normals\" value=\"true\"/>\n";
        const scene::Bsdf* b = m.bsdf >= 0 ? &sc.bsdfs[std::size_t(m.bsdf)] : nullptr;
        bool twosided = b && b->twosided;
        std::string ind = twosided ? "            " : "        ";
        if (twosided) s += "        <bsdf type=\"twosided\">\n";
        if (!es.texture_file.empty()) {
            s += ind + "<bsdf type=\"diffuse\">\n" + ind + "    <texture type=\"bitmap\" name=\"reflectance\">\n";
            s += fmt::format("{}        <string name=\"filename\" value=\"{}\"/>\n", ind, xml_escape(es.texture_file));
            s += ind + "        <boolean name=\"raw\" value=\"true\"/>\n";
            s += ind + "        <string name=\"filter_type\" value=\"bilinear\"/>\n";
            s += ind + "        <string name=\"wrap_mode\" value=\"clamp\"/>\n";
            s += ind + "    </texture>\n" + ind + "</bsdf>\n";
        } else if (b && b->reflectance.is_bitmap) {
            s += ind + "<bsdf type=\"diffuse\">\n" + texture_xml(b->reflectance, "reflectance", ind + "    ") + ind + "</bsdf>\n";
        } else {
            Color v = b ? b->reflectance.value : Color{m.emitter >= 0 ? 0.0f : 0.5f};
            s += fmt::format("{}<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"{}\"/></bsdf>\n", ind, rgb(v));
        }
        if (twosided) s += "        </bsdf>\n";
        if (m.emitter >= 0) {
            const auto& e = sc.emitters[std::size_t(m.emitter)];
            s += fmt::format("        <emitter type=\"area\"{}><rgb name=\"radiance\" value=\"{}\"/></emitter>\n",
                             e.id.empty() ? "" : fmt::format(" id=\"{}\"", xml_escape(e.id)), rgb(e.radiance));
        }
        s += "    </shape>\n";
    }
    s += "</scene>\n";
    return s;
}

}  // namespace delight::exporter
