#include "delight/image/image.h"

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <new>

#include <OpenImageIO/imageio.h>

#include "delight/core/error.h"
#include "delight/core/progress.h"

namespace delight::image {

namespace fs = std::filesystem;

namespace {

/// For a file that starts with PNG's signature: what is wrong with its chunk structure (a
/// chunk running past the end of the file, no IEND), or "" (also for any other format).
std::string png_structure_error(const std::string& path) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return "";
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    unsigned char head[8];
    std::string why;
    if (std::fread(head, 1, 8, f) == 8 && std::memcmp(head, sig, 8) == 0) {
        std::fseek(f, 0, SEEK_END);
        const long size = std::ftell(f);
        long pos = 8;
        bool end = false;
        while (!end) {
            unsigned char c[8];
            if (std::fseek(f, pos, SEEK_SET) != 0 || std::fread(c, 1, 8, f) != 8) {
                why = fmt::format("PNG cut short: no IEND chunk (the file ends at byte {})", size);
                break;
            }
            const unsigned long length = (unsigned long)c[0] << 24 | (unsigned long)c[1] << 16 | (unsigned long)c[2] << 8 | c[3];
            const long next = pos + 12 + long(length);
            if (length > 0x7fffffffUL || next > size) {
                std::string type(reinterpret_cast<const char*>(c + 4), 4);
                for (char& ch : type)
                    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '?';
                why = fmt::format("PNG cut short or corrupt: chunk '{}' at byte {} needs {} bytes, the file ends at byte {}", type,
                                  pos, length + 12, size);
                break;
            }
            end = std::memcmp(c + 4, "IEND", 4) == 0;
            pos = next;
        }
    }
    std::fclose(f);
    return why;
}

/// A name or header text from a file, fit for a one-line message: at most 40 characters, control
/// and non-ASCII bytes as '?'.
std::string printable(std::string t) {
    if (t.size() > 40) t = t.substr(0, 40) + "…";
    for (char& c : t)
        if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
    return t;
}

/// For a .pfm or Radiance .hdr file that OIIO cannot open (or finds no pixels in): what is wrong
/// with its header, at its line, or "" (then OIIO's own message stands). OIIO says "could not
/// find a format reader" for any PFM header it does not like, and "no FORMAT specifier found"
/// for a Radiance file without its magic line.
std::string hdr_pfm_header_error(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return "";
    std::string head(4096, '\0');
    head.resize(std::fread(head.data(), 1, head.size(), f));
    std::fclose(f);
    auto positive_int = [](const std::string& t) {
        if (t.empty() || t.size() > 9) return false;
        for (char c : t)
            if (!std::isdigit(static_cast<unsigned char>(c))) return false;
        return std::stol(t) > 0;
    };
    if (ext == ".pfm") {
        // "PF" (colour) or "Pf" (grey), the width and height, the scale (its sign the byte order),
        // each ended by white space; then the pixels.
        std::size_t pos = 0;
        int line = 1;
        auto token = [&] {
            while (pos < head.size() && std::isspace(static_cast<unsigned char>(head[pos]))) line += head[pos++] == '\n';
            const std::size_t b = pos;
            while (pos < head.size() && !std::isspace(static_cast<unsigned char>(head[pos]))) ++pos;
            return head.substr(b, pos - b);
        };
        const std::string magic = token();
        if (magic != "PF" && magic != "Pf")
            return fmt::format("line 1: a PFM file starts with 'PF' (colour) or 'Pf' (grey), not '{}'", printable(magic));
        const std::string w = token(), h = token();
        const int size_line = line;
        if (!positive_int(w) || !positive_int(h))
            return fmt::format("line {}: PFM width and height must be positive whole numbers, got '{}' '{}'", size_line,
                               printable(w), printable(h));
        const std::string scale = token();
        char* end = nullptr;
        const double v = std::strtod(scale.c_str(), &end);
        if (scale.empty() || *end != '\0' || !std::isfinite(v) || v == 0.0)
            return fmt::format("line {}: PFM scale must be a non-zero number (negative: little-endian), got '{}'", line,
                               printable(scale));
        return "";
    }
    if (ext == ".hdr" || ext == ".rgbe" || ext == ".pic") {
        // "#?RADIANCE" (or "#?RGBE"), header lines up to a blank one with FORMAT=32-bit_rle_rgbe
        // among them, then the resolution line ("-Y H +X W" or another orientation).
        std::size_t pos = 0;
        int line = 0;
        auto next_line = [&] {
            ++line;
            const std::size_t e = head.find('\n', pos);
            std::string t = head.substr(pos, e == std::string::npos ? std::string::npos : e - pos);
            pos = e == std::string::npos ? head.size() : e + 1;
            return t;
        };
        const std::string first = next_line();
        if (!first.starts_with("#?"))
            return fmt::format("line 1: a Radiance HDR file starts with '#?RADIANCE', not '{}'", printable(first));
        std::string format;
        for (;;) {
            if (pos >= head.size()) return fmt::format("line {}: the header has no blank line before the image size", line + 1);
            const std::string t = next_line();
            if (t.empty()) break;
            if (t.starts_with("FORMAT=")) format = t.substr(7);
        }
        if (format.empty()) return fmt::format("lines 1-{}: the header has no FORMAT=32-bit_rle_rgbe line", line);
        if (format != "32-bit_rle_rgbe")
            return fmt::format("FORMAT={} is not supported{} (only 32-bit_rle_rgbe)", printable(format),
                               format == "32-bit_rle_xyze" ? " (CIE XYZ pixels)" : "");
        const std::string res = next_line();
        std::string a, b, c, d;
        {
            std::size_t q = 0;
            auto word = [&] {
                while (q < res.size() && res[q] == ' ') ++q;
                const std::size_t s0 = q;
                while (q < res.size() && res[q] != ' ') ++q;
                return res.substr(s0, q - s0);
            };
            a = word(), b = word(), c = word(), d = word();
        }
        const bool axes = ((a == "-Y" || a == "+Y") && (c == "+X" || c == "-X")) || ((a == "-X" || a == "+X") && (c == "+Y" || c == "-Y"));
        if (!axes || !positive_int(b) || !positive_int(d))
            return fmt::format("line {}: the image size must read like '-Y 256 +X 256' (positive sizes), got '{}'", line,
                               printable(res));
        return "";
    }
    return "";
}

/// The channels that hold the picture, by name, where the names say: the unlayered R, G, B (or
/// Y), with A after them; else the one layer ("diffuse.R", …) that has them. OIIO orders an EXR's
/// channels its own way: a file of Y and a layer aaa.{R,G,B} was read from the layer, one of
/// R, G, B and an AOV layer could be read from the AOV. Empty: the channels as they are (no
/// names to go by). Several layers and no unlayered picture: refused, naming them.
std::vector<int> chosen_channels(const OIIO::ImageSpec& spec, const std::string& path) {
    struct Layer {
        int r = -1, g = -1, b = -1, y = -1, a = -1;
        bool rgb() const { return r >= 0 && g >= 0 && b >= 0; }
        bool any() const { return rgb() || y >= 0; }
        std::vector<int> pick() const {
            std::vector<int> p = rgb() ? std::vector<int>{r, g, b} : std::vector<int>{y};
            if (a >= 0) p.push_back(a);
            return p;
        }
    };
    std::map<std::string, Layer> layers;  // "" is the unlayered one
    for (int c = 0; c < spec.nchannels; ++c) {
        const std::string name = spec.channel_name(c);
        const std::size_t dot = name.rfind('.');
        const std::string layer = dot == std::string::npos ? "" : name.substr(0, dot);
        std::string suffix = dot == std::string::npos ? name : name.substr(dot + 1);
        for (char& ch : suffix) ch = char(std::toupper(static_cast<unsigned char>(ch)));
        Layer& l = layers[layer];
        int* slot = suffix == "R" || suffix == "RED" ? &l.r : suffix == "G" || suffix == "GREEN" ? &l.g
                  : suffix == "B" || suffix == "BLUE" ? &l.b : suffix == "Y" ? &l.y : suffix == "A" || suffix == "ALPHA" ? &l.a : nullptr;
        if (slot && *slot < 0) *slot = c;
    }
    std::vector<int> pick;
    if (auto it = layers.find(""); it != layers.end() && it->second.any()) {
        pick = it->second.pick();
    } else {
        std::vector<std::string> candidates;
        for (const auto& [name, l] : layers)
            if (!name.empty() && l.any()) candidates.push_back(name);
        if (candidates.size() > 1)
            throw Error(ErrorKind::Input, Location{path},
                        fmt::format("its channels are layers '{}' and '{}'{} and none unlayered: which is the radiance is not "
                                    "known; keep that one alone (or as R, G, B)",
                                    printable(candidates[0]), printable(candidates[1]), candidates.size() > 2 ? " and more" : ""));
        if (candidates.size() == 1) pick = layers[candidates[0]].pick();
    }
    // The first channels in order already: nothing to do.
    bool identity = !pick.empty() && int(pick.size()) == spec.nchannels;
    for (std::size_t i = 0; identity && i < pick.size(); ++i) identity = pick[i] == int(i);
    return identity ? std::vector<int>{} : pick;
}

}  // namespace

Image read(const std::string& path, ImageInfo* info) {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw Error(ErrorKind::Input, Location{path}, "file not found");  // as a missing scene, mesh or bitmap
    // Opening a named pipe blocks until someone writes to it (TERM cannot end that): read files only.
    if (!fs::is_regular_file(path, ec)) throw Error(ErrorKind::IO, Location{path}, "not a file (a folder, a pipe or a device)");
    // A PNG cut short makes libpng print its own line on stderr before OIIO reports it: walk the
    // chunks first (length, type, data, CRC … up to IEND) and say it in one line.
    if (const std::string why = png_structure_error(path); !why.empty()) throw Error(ErrorKind::Input, Location{path}, why);
    // Mitsuba reads colour and alpha as stored: ask OIIO not to premultiply (PNG, TIFF…).
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    if (std::FILE* f = std::fopen(path.c_str(), "rb")) std::fclose(f);
    else throw Error(ErrorKind::IO, Location{path}, std::string("cannot open: ") + std::strerror(errno));
    auto in = OIIO::ImageInput::open(path, &config);
    // The file opens: what OIIO cannot read in it (an unknown format, a corrupt header) is bad input.
    if (!in) {
        const std::string oiio = OIIO::geterror();  // read (and cleared) whatever the header says
        const std::string why = hdr_pfm_header_error(path);
        throw Error(ErrorKind::Input, Location{path}, why.empty() ? "cannot read image: " + oiio : why);
    }
    // Several images in one file (a multi-part EXR, a multi-page TIFF): the first was read
    // whatever it held (a part of zeros read as black radiance). Which one is the radiance is the
    // user's to say.
    const bool several = in->seek_subimage(1, 0);
    (void)in->geterror();  // a reader with one image may record the failed seek as an error: not the file's
    if (!several) in->seek_subimage(0, 0);
    if (several) {
        std::vector<std::string> names;
        int parts = 1;
        while (parts < 1000 && in->seek_subimage(parts, 0)) {
            if (names.size() < 4) names.push_back(in->spec().get_string_attribute("oiio:subimagename"));
            ++parts;
        }
        in->seek_subimage(0, 0);
        names.insert(names.begin(), in->spec().get_string_attribute("oiio:subimagename"));
        std::string listed;
        for (std::size_t i = 0; i < names.size() && i < 4; ++i) listed += (i ? ", '" : "'") + printable(names[i]) + "'";
        throw Error(ErrorKind::Input, Location{path},
                    fmt::format("holds {} images (parts {}{}); delight reads a file of one: write the radiance alone", parts, listed,
                                parts > 4 ? ", …" : ""));
    }
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) {
        const std::string why = hdr_pfm_header_error(path);
        throw Error(ErrorKind::Input, Location{path}, why.empty() ? std::string("image has no pixels") : why);
    }
    // Pixels stored for part of the picture only, or shifted (an EXR data window unlike its display
    // window): read as they are, they would sit at the wrong pixels.
    if (spec.x != 0 || spec.y != 0 || spec.full_x != 0 || spec.full_y != 0 || spec.full_width != spec.width ||
        spec.full_height != spec.height)
        throw Error(ErrorKind::Input, Location{path},
                    fmt::format("its pixels cover {}x{} at ({}, {}) of a {}x{} picture at ({}, {}) (data window unlike the display "
                                "window); store the whole picture, from its top-left pixel",
                                spec.width, spec.height, spec.x, spec.y, spec.full_width, spec.full_height, spec.full_x, spec.full_y));
    // CIE XYZ (Mitsuba's pixel_format "xyz") read as RGB would be wrong colours, silently.
    if (spec.nchannels >= 3 && spec.channel_name(0) == "X" && spec.channel_name(1) == "Y" && spec.channel_name(2) == "Z")
        throw Error(ErrorKind::Input, Location{path},
                    "its channels are X, Y, Z (CIE XYZ); delight reads linear RGB: write it as RGB (Mitsuba's hdrfilm: "
                    "pixel_format \"rgb\")");
    // Two channels are grey and alpha (Y, A; a PNG's grey+alpha); two colour channels (an EXR of
    // R and G alone) would be read as grey from the first, silently.
    if (spec.nchannels == 2 && spec.alpha_channel != 1)
        throw Error(ErrorKind::Input, Location{path},
                    fmt::format("its two channels are {}, {}: delight reads RGB, grey, or grey and alpha", spec.channel_name(0),
                                spec.channel_name(1)));
    // A header can claim any size: refuse what cannot be a picture before allocating for it
    // (2^31 floats, 8 GiB: a 23k × 23k RGBA image), and report memory running out as such.
    const double floats = double(spec.width) * double(spec.height) * double(spec.nchannels);
    if (floats > 2147483648.0)
        throw Error(ErrorKind::Input, Location{path},
                    fmt::format("image claims {}×{} pixels × {} channels ({:.0f} GiB as float): too large", spec.width, spec.height,
                                spec.nchannels, floats * 4.0 / 1073741824.0));
    Image img;
    try {
        img = Image(spec.width, spec.height, spec.nchannels);
    } catch (const std::bad_alloc&) {
        throw Error(ErrorKind::IO, Location{path},
                    fmt::format("not enough memory for its {}×{} pixels × {} channels ({:.1f} GiB as float)", spec.width, spec.height,
                                spec.nchannels, floats * 4.0 / 1073741824.0));
    }
    const bool read_ok = in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.data().data());
    // A decoder may finish and still have recorded trouble: libjpeg fills a truncated JPEG's
    // missing rows with grey and only notes "Premature end of JPEG file".
    const std::string why = in->geterror();
    if (!read_ok || !why.empty())
        // The file opened and its header was read: what follows is bad input, not a failing disk.
        throw Error(ErrorKind::Input, Location{path}, "cannot decode image: " + (why.empty() ? std::string("truncated or corrupt pixel data") : why));
    // Pixels stored in another order than top-down, left to right (a Radiance file's "+Y H +X W"
    // is bottom-up; EXIF orientations): OIIO reads them as stored and says so in "Orientation".
    // Mirrored and turned pictures are put upright; transposed ones (5-8) are refused.
    if (const int orientation = spec.get_int_attribute("Orientation", 1); orientation != 1) {
        if (orientation < 2 || orientation > 4)
            throw Error(ErrorKind::Input, Location{path},
                        fmt::format("its pixels are stored transposed (orientation {}); store them top-down, left to right",
                                    orientation));
        const int w = img.width(), h = img.height(), nc = img.channels();
        const bool flip_x = orientation == 2 || orientation == 3, flip_y = orientation == 3 || orientation == 4;
        Image upright(w, h, nc);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int c = 0; c < nc; ++c) upright.at(x, y, c) = img.at(flip_x ? w - 1 - x : x, flip_y ? h - 1 - y : y, c);
        img = std::move(upright);
    }
    if (const std::vector<int> pick = chosen_channels(spec, path); !pick.empty()) {
        Image chosen(img.width(), img.height(), int(pick.size()));
        const std::size_t pixels = std::size_t(img.width()) * std::size_t(img.height());
        const std::size_t from = std::size_t(img.channels()), to = pick.size();
        const float* a = img.data().data();
        float* b = chosen.data().data();
        for (std::size_t i = 0; i < pixels; ++i)
            for (std::size_t c = 0; c < to; ++c) b[i * to + c] = a[i * from + std::size_t(pick[c])];
        img = std::move(chosen);
    }
    if (info) {
        info->bits = int(spec.format.size() * 8);
        bool is_int = spec.format.basetype == OIIO::TypeDesc::UINT8 || spec.format.basetype == OIIO::TypeDesc::UINT16 ||
                      spec.format.basetype == OIIO::TypeDesc::INT8 || spec.format.basetype == OIIO::TypeDesc::INT16;
        std::string cs = spec.get_string_attribute("oiio:ColorSpace");
        info->srgb_encoded = is_int && cs != "Linear" && cs != "linear";
    }
    in->close();
    return img;
}

static bool ext_is(const std::string& path, std::initializer_list<const char*> exts) {
    std::string e = fs::path(path).extension().string();
    for (auto& ch : e) ch = char(std::tolower(ch));
    for (const char* x : exts)
        if (e == x) return true;
    return false;
}

void write(const Image& img, const std::string& path, bool half) {
    bool ldr = ext_is(path, {".png", ".jpg", ".jpeg"});
    const Image* src = &img;
    Image encoded;
    if (ldr) {
        encoded = img;
        for (int y = 0; y < img.height(); ++y)
            for (int x = 0; x < img.width(); ++x)
                for (int c = 0; c < std::min(3, img.channels()); ++c)
                    encoded.at(x, y, c) = linear_to_srgb(std::clamp(img.at(x, y, c), 0.0f, 1.0f));
        src = &encoded;
    }
    fs::path target(path);
    fs::path tmp = target.parent_path() / (".tmp-" + target.filename().string());
    if (!target.parent_path().empty() && !fs::exists(target.parent_path()))
        throw Error(ErrorKind::IO, Location{path}, "folder does not exist");
    {
        auto out = OIIO::ImageOutput::create(path);
        if (!out) throw Error(ErrorKind::IO, Location{path}, "unsupported image format: " + OIIO::geterror());
        OIIO::TypeDesc fmt = ldr ? OIIO::TypeDesc::UINT8 : (half ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::FLOAT);
        if (ext_is(path, {".hdr", ".pfm"})) fmt = OIIO::TypeDesc::FLOAT;
        OIIO::ImageSpec spec(img.width(), img.height(), img.channels(), fmt);
        // RLE: float data with noise in its low bits (renders, recovered maps) gains ~4 % from zlib
        // at 5× RLE's time (a 285² RGB map: 70 vs 14 ms, 945 vs 980 KB); RLE still packs what
        // is constant (gutters, unlit maps, coverage).
        if (ext_is(path, {".exr"})) spec.attribute("compression", "rle");
        // OIIO stamps EXRs (and TIFFs) with the time of writing when the spec has no date: the same
        // run then gave other bytes each time. An empty date is written as none.
        spec.attribute("DateTime", "");
        // OIIO picks the writer from the file name, so the temporary name keeps the extension.
        tmp = target.parent_path() / (".tmp-" + target.stem().string() + target.extension().string());
        check_interrupt();  // after Ctrl-C nothing more is written
        TempFile guard(tmp.string());
        if (!out->open(tmp.string(), spec))
            throw Error(ErrorKind::IO, Location{path}, "cannot write image: " + out->geterror());
        bool ok = out->write_image(OIIO::TypeDesc::FLOAT, src->data().data());
        ok = out->close() && ok;
        if (!ok) throw Error(ErrorKind::IO, Location{path}, "cannot write image: " + out->geterror());  // guard removes tmp
        std::error_code ec;
        const bool existed = fs::exists(fs::symlink_status(target, ec));
        fs::rename(tmp, target, ec);
        if (ec) throw Error(ErrorKind::IO, Location{path}, "cannot rename temporary file: " + ec.message());
        guard.release();
        if (!existed) output::created_file(path);
    }
}

float srgb_to_linear(float v) {
    return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

float linear_to_srgb(float v) {
    return v <= 0.0031308f ? v * 12.92f : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

void srgb_to_linear(Image& img) {
    int nc = std::min(3, img.channels());
    for (int y = 0; y < img.height(); ++y)
        for (int x = 0; x < img.width(); ++x)
            for (int c = 0; c < nc; ++c) img.at(x, y, c) = srgb_to_linear(img.at(x, y, c));
}

}  // namespace delight::image
