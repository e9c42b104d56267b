#include "delight/core/progress.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <vector>

#include <fmt/format.h>

#include "delight/core/error.h"

namespace delight {

namespace {

std::atomic<int> g_signals{0};

// Registered temporary files, as fixed buffers so that the signal handler may unlink them.
constexpr int kSlots = 64;
constexpr std::size_t kPathMax = 4096;
char g_temp[kSlots][kPathMax];
std::atomic<bool> g_temp_used[kSlots];

extern "C" void on_signal(int) {
    if (g_signals.fetch_add(1) >= 1) {
        for (int i = 0; i < kSlots; ++i)
            if (g_temp_used[i].load()) unlink(g_temp[i]);
        const char msg[] = "\ndelight: interrupted twice, stopped\n";
        ssize_t ignored = write(STDERR_FILENO, msg, sizeof msg - 1);
        (void)ignored;
        _exit(130);
    }
    const char msg[] = "\ndelight: interrupt: finishing the running chunk, writing nothing more (again to stop now)\n";
    ssize_t ignored = write(STDERR_FILENO, msg, sizeof msg - 1);
    (void)ignored;
}

}  // namespace

void install_interrupt_handler() {
    static bool done = false;
    if (done) return;
    done = true;
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
}

bool interrupted() { return g_signals.load(std::memory_order_relaxed) > 0; }

void check_interrupt() {
    if (interrupted()) throw Error(ErrorKind::Interrupted, "interrupted; files already complete were kept, nothing is half-written");
}

TempFile::TempFile(const std::string& path) : m_path(path) {
    if (path.size() >= kPathMax) return;
    for (int i = 0; i < kSlots; ++i) {
        bool expected = false;
        if (g_temp_used[i].load() || !g_temp_used[i].compare_exchange_strong(expected, true)) continue;
        std::memcpy(g_temp[i], path.c_str(), path.size() + 1);
        m_slot = i;
        return;
    }
}

TempFile::~TempFile() {
    if (m_slot >= 0 && g_temp_used[m_slot].load()) {
        unlink(m_path.c_str());
        g_temp_used[m_slot].store(false);
    }
}

void TempFile::release() {
    if (m_slot >= 0) g_temp_used[m_slot].store(false);
    m_slot = -1;
}

// ------------------------------------------------------------------------------------------
// What the run created
// ------------------------------------------------------------------------------------------

namespace {
std::mutex g_created_mutex;
std::vector<std::string> g_created_files, g_created_folders;  // folders outermost first
}  // namespace

namespace output {

void created_file(const std::string& path) {
    std::lock_guard<std::mutex> lock(g_created_mutex);
    g_created_files.push_back(path);
}

void make_folders(const std::string& path) {
    namespace fs = std::filesystem;
    std::error_code ec;
    std::vector<std::string> missing;  // innermost first
    for (fs::path p = fs::absolute(fs::path(path), ec).lexically_normal(); !ec && !p.empty(); p = p.parent_path()) {
        std::error_code st_ec;  // set for a path that does not exist: not the loop's error
        if (fs::exists(fs::symlink_status(p, st_ec))) break;
        missing.push_back(p.string());
        if (p == p.parent_path()) break;
    }
    ec.clear();
    fs::create_directories(path, ec);
    if (ec) throw Error(ErrorKind::IO, Location{path}, "cannot create folder: " + ec.message());
    std::lock_guard<std::mutex> lock(g_created_mutex);
    for (auto it = missing.rbegin(); it != missing.rend(); ++it) g_created_folders.push_back(*it);
}

std::size_t remove_created() {
    namespace fs = std::filesystem;
    std::lock_guard<std::mutex> lock(g_created_mutex);
    std::size_t removed = 0;
    std::error_code ec;
    for (const std::string& f : g_created_files)
        if (fs::is_regular_file(fs::symlink_status(f, ec)) && fs::remove(f, ec)) ++removed;
    for (auto it = g_created_folders.rbegin(); it != g_created_folders.rend(); ++it)
        if (fs::is_directory(fs::symlink_status(*it, ec)) && fs::is_empty(*it, ec)) fs::remove(*it, ec);
    g_created_files.clear();
    g_created_folders.clear();
    return removed;
}

void remove_created_empty_folders() {
    namespace fs = std::filesystem;
    std::lock_guard<std::mutex> lock(g_created_mutex);
    std::error_code ec;
    for (auto it = g_created_folders.rbegin(); it != g_created_folders.rend(); ++it)
        if (fs::is_directory(fs::symlink_status(*it, ec)) && fs::is_empty(*it, ec)) fs::remove(*it, ec);
}

FolderLock::FolderLock(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) throw Error(ErrorKind::IO, Location{path}, std::string("cannot open folder: ") + std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        const int err = errno;
        ::close(fd);
        if (err == EWOULDBLOCK)
            throw Error(ErrorKind::Usage, fmt::format("output folder {} is in use by another delight run; wait for it to finish or "
                                                      "choose another -o", path));
        return;  // no locks on this file system (ENOLCK, EINVAL…): go on unlocked
    }
    m_fd = fd;
}

FolderLock::~FolderLock() {
    if (m_fd >= 0) ::close(m_fd);  // closing the descriptor releases the lock
}

Staging::Staging(const std::string& out) : m_out(out), m_path((std::filesystem::path(out) / kName).string()) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (fs::exists(fs::symlink_status(m_path, ec))) {
        fs::remove_all(m_path, ec);
        if (ec) throw Error(ErrorKind::IO, Location{m_path}, "cannot remove the staging folder a stopped run left: " + ec.message());
    }
    fs::create_directories(m_path, ec);
    if (ec) throw Error(ErrorKind::IO, Location{m_path}, "cannot create the staging folder: " + ec.message());
}

Staging::~Staging() {
    if (m_done) return;
    std::error_code ec;
    std::filesystem::remove_all(m_path, ec);  // on the way out: errors ignored
}

std::vector<std::string> Staging::commit(const std::vector<std::string>& last, const std::vector<std::string>& stale) {
    namespace fs = std::filesystem;
    std::error_code ec;
    std::vector<std::string> files, tail;  // relative to the staging folder
    for (auto it = fs::recursive_directory_iterator(m_path, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
        if (!it->is_regular_file(ec)) continue;
        const std::string rel = fs::relative(it->path(), m_path, ec).generic_string();
        (std::find(last.begin(), last.end(), rel) != last.end() ? tail : files).push_back(rel);
    }
    if (ec) throw Error(ErrorKind::IO, Location{m_path}, "cannot list the staging folder: " + ec.message());
    std::sort(files.begin(), files.end());
    std::sort(tail.begin(), tail.end(), [&](const std::string& a, const std::string& b) {
        return std::find(last.begin(), last.end(), a) < std::find(last.begin(), last.end(), b);
    });
    files.insert(files.end(), tail.begin(), tail.end());
    // Everything that could stop the moves half way, checked first.
    for (const std::string& rel : files) {
        const fs::path target = fs::path(m_out) / rel;
        for (fs::path p = target.parent_path(); p != fs::path(m_out) && !p.empty(); p = p.parent_path()) {
            const fs::file_status st = fs::symlink_status(p, ec);
            if (fs::exists(st) && !fs::is_directory(fs::status(p, ec)))
                throw Error(ErrorKind::IO, Location{p.string()}, "is in the way of the output (a folder is needed there); nothing was replaced");
        }
        const fs::file_status st = fs::symlink_status(target, ec);
        if (fs::exists(st) && !fs::is_regular_file(st))
            throw Error(ErrorKind::IO, Location{target.string()}, "is in the way of the output (not a plain file); nothing was replaced");
    }
    for (const std::string& rel : stale) {
        fs::remove(fs::path(m_out) / rel, ec);
        if (ec) throw Error(ErrorKind::IO, Location{(fs::path(m_out) / rel).string()}, "cannot remove: " + ec.message());
    }
    for (const std::string& rel : files) {
        const fs::path from = fs::path(m_path) / rel, to = fs::path(m_out) / rel;
        if (to.has_parent_path()) make_folders(to.parent_path().string());
        const bool existed = fs::exists(fs::symlink_status(to, ec));
        fs::rename(from, to, ec);
        if (ec) throw Error(ErrorKind::IO, Location{to.string()}, "cannot move the new file into place: " + ec.message());
        if (!existed) created_file(to.string());
    }
    m_done = true;
    fs::remove_all(m_path, ec);
    return files;
}

}  // namespace output

// ------------------------------------------------------------------------------------------
// Progress bars
// ------------------------------------------------------------------------------------------

namespace {

using Clock = std::chrono::steady_clock;

struct State {
    std::mutex mutex;
    bool enabled = false;
    int depth = 0;
    std::string label, unit;
    Clock::time_point stage_start, loop_start, last_draw;
    std::size_t total = 0;
    std::atomic<std::size_t> done{0};
    bool drawn = false;
};

State& state() {
    static State s;
    return s;
}

std::string duration(double s) {
    if (!(s >= 0) || s > 360000) return "?";
    int t = int(s + 0.5);
    return t >= 3600 ? fmt::format("{}h{:02}m", t / 3600, t / 60 % 60) : t >= 60 ? fmt::format("{}m{:02}s", t / 60, t % 60)
                                                                               : fmt::format("{}s", t);
}

std::string rate(double per_s) {
    if (per_s >= 1e6) return fmt::format("{:.1f} M", per_s / 1e6);
    if (per_s >= 1e3) return fmt::format("{:.1f} k", per_s / 1e3);
    return fmt::format("{:.0f} ", per_s);
}

void draw(State& s, bool final) {
    auto now = Clock::now();
    double since_stage = std::chrono::duration<double>(now - s.stage_start).count();
    if (!final && since_stage < 1.0) return;  // short stages draw nothing
    if (!final && std::chrono::duration<double>(now - s.last_draw).count() < 0.1) return;
    s.last_draw = now;
    std::size_t done = std::min(s.done.load(), s.total);
    double frac = s.total ? double(done) / double(s.total) : 1.0;
    double el = std::chrono::duration<double>(now - s.loop_start).count();
    double per_s = el > 0 ? double(done) / el : 0.0;
    double left = frac > 0 ? el * (1.0 - frac) / frac : -1.0;
    const int width = 28;
    int full = int(frac * width + 0.5);
    std::string bar(std::size_t(full), '#');
    bar.resize(width, '.');
    std::string line = fmt::format("\r\033[K{:<24.24} [{}] {:3.0f}%  {}{}/s  {} left", s.label, bar, 100.0 * frac, rate(per_s),
                                   s.unit, done >= s.total ? "0s" : duration(left));
    std::fputs(line.c_str(), stderr);
    std::fflush(stderr);
    s.drawn = true;
}

void clear(State& s) {
    if (s.drawn) {
        std::fputs("\r\033[K", stderr);
        std::fflush(stderr);
    }
    s.drawn = false;
}

}  // namespace

namespace progress {
void enable(bool on) {
    State& s = state();
    std::lock_guard<std::mutex> lock(s.mutex);
    s.enabled = on;
}
bool enabled() { return state().enabled; }
}  // namespace progress

ProgressScope::ProgressScope(std::string label, std::string unit) {
    State& s = state();
    std::lock_guard<std::mutex> lock(s.mutex);
    clear(s);
    ++s.depth;
    s.label = std::move(label);
    s.unit = std::move(unit);
    s.stage_start = s.loop_start = Clock::now();
    s.total = 0;
    s.done = 0;
}

ProgressScope::~ProgressScope() {
    State& s = state();
    std::lock_guard<std::mutex> lock(s.mutex);
    clear(s);
    --s.depth;
}

namespace detail {

void progress_begin(std::size_t n) {
    State& s = state();
    if (!s.enabled || s.depth == 0) return;
    std::lock_guard<std::mutex> lock(s.mutex);
    s.loop_start = Clock::now();
    s.total = n;
    s.done = 0;
}

void progress_advance(std::size_t n) {
    State& s = state();
    if (!s.enabled || s.depth == 0) return;
    s.done += n;
    std::unique_lock<std::mutex> lock(s.mutex, std::try_to_lock);
    if (lock.owns_lock()) draw(s, false);
}

void progress_end() {
    State& s = state();
    if (!s.enabled || s.depth == 0) return;
    std::lock_guard<std::mutex> lock(s.mutex);
    if (s.drawn) draw(s, true);
}

}  // namespace detail

}  // namespace delight
