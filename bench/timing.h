#pragma once
// Wall and CPU time of a benchmark's timed region: the median wall time of R runs, and the CPU
// time (all threads of the process, std::clock) of the same run. CPU time per ray stays
// meaningful when other work shares the machine (time slices go to it, not to either side of a
// ratio), so the benchmarks print ratios of both.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <functional>
#include <string>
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

/// A timed region among others measured in the same rounds.
struct Variant {
    std::string name;
    bool plain = true;       // a baseline (false: delight's own)
    std::function<double()> run;  // runs once, returns the rays it traced
    std::vector<Times> t;    // one per round
    std::vector<double> rays;
    // A plain way given its rays sorted by direction, as delight orders its own, rather than in
    // the order they were made: left out of the headline ratio (see ratio_per_round).
    bool ordered = false;
};

/// Runs every variant once per round, `rounds` rounds, the order rotated from round to round, so
/// that a machine whose speed drifts (shared hosts, clock changes) slows both sides of a ratio
/// alike rather than whichever ran last.
inline void run_rounds(std::vector<Variant>& v, int rounds) {
    for (int r = 0; r < std::max(1, rounds); ++r)
        for (std::size_t k = 0; k < v.size(); ++k) {
            Variant& x = v[(k + std::size_t(r)) % v.size()];
            double n = 0.0;
            x.t.push_back(time_once([&] { n = x.run(); }));
            x.rays.push_back(n);
        }
}

inline double median_of(std::vector<double> a) {
    std::sort(a.begin(), a.end());
    return a.empty() ? 0.0 : a[a.size() / 2];
}

/// Median over rounds of a variant's rays per wall second.
inline double median_rate(const Variant& x) {
    std::vector<double> r;
    for (std::size_t i = 0; i < x.t.size(); ++i) r.push_back(x.rays[i] / x.t[i].wall);
    return median_of(r);
}

/// One line per variant: its median Mrays/s, rays and CPU time per ray (first round).
inline void print_rates(const std::vector<Variant>& v, const char* indent = "          ") {
    for (const Variant& x : v)
        std::printf("%s%-40s %6.2f  (%.0f rays; CPU %.1f ns a ray)\n", indent, x.name.c_str(), median_rate(x) * 1e-6, x.rays[0],
                    x.t[0].cpu / x.rays[0] * 1e9);
}

struct Ratio {
    double wall = 0.0, cpu = 0.0;    // medians over rounds
    double wall_min = 0.0, wall_max = 0.0;
    std::string best;                // the plain variant fastest in most rounds
};

/// Per round, `own`'s rays/s over the fastest plain variant's of that round (wall) and its rays
/// per CPU second over the best plain one (cpu); medians and range over the rounds. Plain ways
/// on reordered rays count only `with_ordered`.
inline Ratio ratio_per_round(const std::vector<Variant>& v, const Variant& own, bool with_ordered = false) {
    std::vector<double> w, c;
    std::vector<int> wins(v.size(), 0);
    for (std::size_t r = 0; r < own.t.size(); ++r) {
        double best_w = 0.0, best_c = 0.0;
        std::size_t arg = 0;
        for (std::size_t k = 0; k < v.size(); ++k) {
            if (!v[k].plain || (v[k].ordered && !with_ordered)) continue;
            const double rw = v[k].rays[r] / v[k].t[r].wall, rc = v[k].rays[r] / std::max(1e-9, v[k].t[r].cpu);
            if (rw > best_w) best_w = rw, arg = k;
            best_c = std::max(best_c, rc);
        }
        ++wins[arg];
        w.push_back(own.rays[r] / own.t[r].wall / best_w);
        c.push_back(own.rays[r] / std::max(1e-9, own.t[r].cpu) / best_c);
    }
    Ratio q;
    q.wall = median_of(w);
    q.cpu = median_of(c);
    q.wall_min = *std::min_element(w.begin(), w.end());
    q.wall_max = *std::max_element(w.begin(), w.end());
    q.best = v[std::size_t(std::max_element(wins.begin(), wins.end()) - wins.begin())].name;
    return q;
}

}  // namespace bench
