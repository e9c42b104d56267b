#include "delight/core/parallel.h"

#include "delight/core/progress.h"

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#endif

namespace delight {

namespace {
/// Denormals flushed to zero (FTZ) and read as zero (DAZ) while a parallel body runs, as Embree
/// asks of the threads that call it (denormals slow its traversal down); the thread's own mode is
/// restored after each chunk, so code outside parallel loops keeps IEEE denormals. Every chunk
/// runs in the same mode whatever thread takes it: results stay thread-count independent.
struct FlushDenormals {
#if defined(__SSE__) || defined(__x86_64__)
    unsigned saved = _mm_getcsr();
    FlushDenormals() { _mm_setcsr(saved | 0x8040u); }  // FTZ (bit 15) | DAZ (bit 6)
    ~FlushDenormals() { _mm_setcsr(saved); }
#endif
};
}  // namespace

void parallel_for(std::size_t n, std::size_t grain, const std::function<void(std::size_t, std::size_t)>& body) {
    if (n == 0) return;
    check_interrupt();
    detail::progress_begin(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain == 0 ? 1 : grain), [&](const tbb::blocked_range<std::size_t>& r) {
        if (interrupted()) return;  // Ctrl-C: start nothing more
        const FlushDenormals ftz;
        body(r.begin(), r.end());
        detail::progress_advance(r.size());
    });
    detail::progress_end();
    check_interrupt();
}

ThreadLimit::ThreadLimit(int threads) {
    if (threads > 0)
        m_control = new tbb::global_control(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
}

ThreadLimit::~ThreadLimit() { delete static_cast<tbb::global_control*>(m_control); }

}  // namespace delight
