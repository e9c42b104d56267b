#pragma once
/// File names made from scene ids (shapes, sensors): an id is the user's free text, a file name
/// must stay inside its folder.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace delight {

/// The id as a file name stem, one to one: bytes that a path or a common file system gives a
/// meaning to ('/', '\', ':', '*', '?', '"', '<', '>', '|', control characters), '%' itself and a
/// leading '.' (".", "..", hidden files) are written %XX; anything else is kept (spaces, UTF-8).
/// The empty id is "%". Stems longer than 160 bytes keep 160 and end in '~' and a hash of the id
/// (file names have 255 bytes at most).
inline std::string file_stem(std::string_view id) {
    if (id.empty()) return "%";
    static const char* hex = "0123456789ABCDEF";
    std::string s;
    s.reserve(id.size());
    for (std::size_t i = 0; i < id.size(); ++i) {
        const unsigned char c = static_cast<unsigned char>(id[i]);
        const bool special = c < 0x20 || c == 0x7f || c == '/' || c == '\\' || c == ':' || c == '*' || c == '?' || c == '"' ||
                             c == '<' || c == '>' || c == '|' || c == '%' || (i == 0 && c == '.');
        if (!special) {
            s += char(c);
            continue;
        }
        s += '%';
        s += hex[c >> 4];
        s += hex[c & 15];
    }
    if (s.size() > 160) {
        uint64_t h = 1469598103934665603ull;  // FNV-1a of the id
        for (char c : id) h = (h ^ uint64_t(static_cast<unsigned char>(c))) * 1099511628211ull;
        // Cut on a UTF-8 character boundary.
        std::size_t cut = 160;
        while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;
        s.resize(cut);
        s += '~';
        for (int k = 15; k >= 0; --k) s += hex[(h >> (4 * k)) & 15];
    }
    return s;
}

/// The path as the file system resolves it once its missing parts exist: absolute, links of the
/// existing prefix followed, "." and ".." folded ("A/missing/.." is A). Where even that fails,
/// the absolute path folded lexically.
inline std::filesystem::path resolved_path(const std::string& p) {
    std::error_code ec;
    std::filesystem::path r = std::filesystem::weakly_canonical(std::filesystem::absolute(p), ec);
    return ec ? std::filesystem::absolute(p).lexically_normal() : r;
}

}  // namespace delight
