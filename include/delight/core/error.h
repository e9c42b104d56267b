#pragma once
/// Errors carrying the input's location; `main` maps their kind to an exit code.
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace delight {

/// Where in an input file something is (line and column 1-based; 0 = unknown).
struct Location {
    std::string file;
    int line = 0;
    int col = 0;
    /// "file:line:col", "file:line" or "file", whatever is known.
    std::string str() const;
};

/// What went wrong, which decides the exit code (usage 1, input 2, I/O 3, solver 4, interrupted 130).
enum class ErrorKind { Usage = 1, Input = 2, IO = 3, Solver = 4, Interrupted = 130 };

/// The one exception type of the library: a one-line message, prefixed with the location.
class Error : public std::runtime_error {
public:
    Error(ErrorKind kind, const Location& loc, const std::string& what);
    Error(ErrorKind kind, const std::string& what) : Error(kind, Location{}, what) {}
    ErrorKind kind() const { return m_kind; }
    const Location& location() const { return m_loc; }
    int exit_code() const { return static_cast<int>(m_kind); }

private:
    ErrorKind m_kind;
    Location m_loc;
};

/// Throws an input error at `loc` with a fmt-formatted message.
template <class... Args>
[[noreturn]] void input_error(const Location& loc, fmt::format_string<Args...> f, Args&&... args) {
    throw Error(ErrorKind::Input, loc, fmt::format(f, std::forward<Args>(args)...));
}

}  // namespace delight
