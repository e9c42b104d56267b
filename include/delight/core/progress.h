#pragma once
#include <utility>
/// Progress bars for long stages (stderr, only when it is a terminal) and Ctrl-C handling.
///
/// A `ProgressScope` names what runs; every `parallel_for` inside it advances the bar by the
/// share of its range done, with the rate and the time left. Nothing is drawn for stages shorter
/// than a second, nor when stderr is not a terminal, nor with `--quiet`.
///
/// Interrupts: after `install_interrupt_handler`, the first SIGINT / SIGTERM only sets a flag;
/// `parallel_for` stops starting work and throws Error(Interrupted) once its running chunks end,
/// so no output file is being written when the job unwinds (files are written to a temporary
/// name and renamed; registered temporaries are removed). A second signal exits at once (130).
#include <cstdint>
#include <string>
#include <vector>

namespace delight {

/// Installs the SIGINT / SIGTERM handler (idempotent).
void install_interrupt_handler();
/// True once an interrupt arrived.
bool interrupted();
/// Throws Error(ErrorKind::Interrupted) when an interrupt arrived.
void check_interrupt();

/// A temporary file being written: removed by the second-signal exit path and by the destructor
/// unless `release()`d (after the rename).
class TempFile {
public:
    explicit TempFile(const std::string& path);
    ~TempFile();
    TempFile(const TempFile&) = delete;
    TempFile& operator=(const TempFile&) = delete;
    void release();  ///< the file was renamed: nothing to remove
    const std::string& path() const { return m_path; }

private:
    std::string m_path;
    int m_slot = -1;
};

/// What this run created on disk: the files it wrote under names that did not exist before and
/// the folders it made. A run that fails removes these again (`remove_created`) and nothing
/// else: not a file it overwrote (with --force), not a file someone else put into its folder.
namespace output {
/// The writers (image::write, exporter::write_atomically) call this after renaming a new file
/// into place.
void created_file(const std::string& path);
/// create_directories(path), recording every folder of the path that did not exist before.
/// Throws Error(IO) naming the path.
void make_folders(const std::string& path);
/// Removes the files recorded, then the recorded folders that are left empty (deepest first);
/// returns how many files it removed. Errors are ignored (it runs on the way out).
std::size_t remove_created();
/// Removes only the recorded folders that are empty (an interrupted run keeps its complete files
/// but leaves no empty folder it made).
void remove_created_empty_folders();
/// An exclusive advisory lock (flock) on a folder while it lives, so that two runs cannot write
/// into one output folder at once (with --force they mixed their files). Throws Error(Usage)
/// naming the folder when another holder has it (another process, or another lock of this
/// one); a file system without locks is not an error.
class FolderLock {
public:
    FolderLock() = default;
    explicit FolderLock(const std::string& path);
    FolderLock(FolderLock&& o) noexcept : m_fd(o.m_fd) { o.m_fd = -1; }
    FolderLock& operator=(FolderLock&& o) noexcept {
        std::swap(m_fd, o.m_fd);
        return *this;
    }
    FolderLock(const FolderLock&) = delete;
    FolderLock& operator=(const FolderLock&) = delete;
    ~FolderLock();

private:
    int m_fd = -1;
};

/// A run's new files, written first into OUT/.delight-writing and moved into OUT only once all
/// are complete (commit), so that a run that fails or is interrupted half way leaves OUT as it
/// was: with --force, the earlier result whole rather than a mix of old and new files. Moving is
/// a rename per file (the same file system). Needs the room of both results while it writes.
class Staging {
public:
    /// Makes OUT/.delight-writing afresh (a leftover of a killed run is removed first). Throws
    /// Error(IO) naming it.
    explicit Staging(const std::string& out);
    /// Not committed: removes the staging folder with everything in it.
    ~Staging();
    Staging(const Staging&) = delete;
    Staging& operator=(const Staging&) = delete;
    /// Where the files go until commit.
    const std::string& path() const { return m_path; }
    /// Moves every file under path() to the same place under OUT (its folders made as needed),
    /// the names in `last` (relative, e.g. "report.json") after all others; first removes the
    /// files of `stale` (relative to OUT: what would describe the files replaced). Checks
    /// before moving anything that no target is a folder or other non-file, and throws
    /// Error(IO) naming it. Returns the files moved, relative to OUT.
    std::vector<std::string> commit(const std::vector<std::string>& last, const std::vector<std::string>& stale = {});
    /// The staging folder's name inside OUT.
    static constexpr const char* kName = ".delight-writing";

private:
    std::string m_out, m_path;
    bool m_done = false;
};
}  // namespace output

namespace progress {
/// Whether bars are drawn at all (set from the CLI: a terminal and not --quiet).
void enable(bool on);
bool enabled();
}  // namespace progress

/// Names the stage that runs while it lives; nested scopes replace the label.
class ProgressScope {
public:
    explicit ProgressScope(std::string label, std::string unit = "items");
    ~ProgressScope();
    ProgressScope(const ProgressScope&) = delete;
    ProgressScope& operator=(const ProgressScope&) = delete;
};

namespace detail {
/// Called by parallel_for: a loop of n items starts / `done` more items finished.
void progress_begin(std::size_t n);
void progress_advance(std::size_t done);
void progress_end();
}  // namespace detail

}  // namespace delight
