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
    std::string msg = where.empty() ? what : where + ": " + what;
    for (char& c : msg)  // the message is one line, whatever the input contained
        if (c == '\n' || c == '\r') c = ' ';
    return msg;
}

Error::Error(ErrorKind kind, const Location& loc, const std::string& what)
    : std::runtime_error(with_location(loc, what)), m_kind(kind), m_loc(loc) {}

}  // namespace delight
