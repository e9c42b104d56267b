#pragma once
/// Parallel loops over TBB; results never depend on the thread count.
#include <cstddef>
#include <functional>

namespace delight {

/// Calls body(begin, end) on disjoint sub-ranges of [0, n) in parallel, chunks of `grain` items.
void parallel_for(std::size_t n, std::size_t grain, const std::function<void(std::size_t, std::size_t)>& body);

/// Limits the worker threads for the lifetime of the returned guard (0 = all cores).
class ThreadLimit {
public:
    explicit ThreadLimit(int threads);
    ~ThreadLimit();
    ThreadLimit(const ThreadLimit&) = delete;
    ThreadLimit& operator=(const ThreadLimit&) = delete;

private:
    void* m_control = nullptr;
};

}  // namespace delight
