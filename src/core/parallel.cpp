#include "delight/core/parallel.h"

#include "delight/core/progress.h"

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

namespace delight {

void parallel_for(std::size_t n, std::size_t grain, const std::function<void(std::size_t, std::size_t)>& body) {
    if (n == 0) return;
    check_interrupt();
    detail::progress_begin(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain == 0 ? 1 : grain), [&](const tbb::blocked_range<std::size_t>& r) {
        if (interrupted()) return;  // Ctrl-C: start nothing more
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
