#include "delight/core/error.h"

namespace delight {

std::string Location::str() const {
    if (file.empty()) return {};
    if (line <= 0) return file;
    if (col <= 0) return fmt::format("{}:{}", file, line);
    return fmt::format("{}:{}:{}", file, line, col);
}

static std::string with_location(const Location& loc, const std::string& what) {
    std::string where = loc.str();
    const std::string raw = where.empty() ? what : where + ": " + what;
    // The message is one line of text, whatever the input contained: line breaks become spaces,
    // other control bytes (a NUL would end the printed message there) \xNN.
    std::string msg;
    msg.reserve(raw.size());
    for (char c : raw) {
        const unsigned char u = static_cast<unsigned char>(c);
        if (c == '\n' || c == '\r') msg += ' ';
        else if (u < 0x20 && c != '\t') msg += fmt::format("\\x{:02X}", unsigned(u));
        else if (u == 0x7f) msg += "\\x7F";
        else msg += c;
    }
    return msg;
}

Error::Error(ErrorKind kind, const Location& loc, const std::string& what)
    : std::runtime_error(with_location(loc, what)), m_kind(kind), m_loc(loc) {}

}  // namespace delight
