#pragma once
// Wall and CPU time of a benchmark's timed region: the median wall time of R runs, and the CPU
// time (all threads of the process, std::clock) of the same run. CPU time per ray stays
// meaningful when other work shares the machine (time slices go to it, not to either side of a
// ratio), so the benchmarks print ratios of both.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <utility>
#include <vector>

namespace bench {

struct Times {
    double wall = 0.0, cpu = 0.0;  // seconds
};

/// One run of f.
template <class F> Times time_once(F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    f();
    const std::clock_t c1 = std::clock();
    return {std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), double(c1 - c0) / CLOCKS_PER_SEC};
}

/// The run of median wall time among `repeat` runs of f (its CPU time with it).
template <class F> Times median_times(int repeat, F&& f) {
    std::vector<Times> t;
    for (int r = 0; r < std::max(1, repeat); ++r) t.push_back(time_once(f));
    std::sort(t.begin(), t.end(), [](const Times& a, const Times& b) { return a.wall < b.wall; });
    return t[t.size() / 2];
}

}  // namespace bench
