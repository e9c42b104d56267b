#include "delight/image/filters.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/photo.hpp>

#include "delight/core/parallel.h"

namespace delight::image {

void fill_nearest(Image& img, std::vector<uint8_t>& known) {
    const int w = img.width(), h = img.height(), nc = img.channels();
    // ring[i]: 0 unknown, 1 known before this call, r + 1 written in ring r (reads only rings < r).
    std::vector<uint32_t> ring(known.size(), 0);
    std::vector<std::size_t> frontier, next;
    auto neighbours = [&](std::size_t i, auto&& f) {
        const int x = int(i % std::size_t(w)), y = int(i / std::size_t(w));
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
                int xx = x + dx, yy = y + dy;
                if ((dx || dy) && xx >= 0 && yy >= 0 && xx < w && yy < h) f(std::size_t(yy) * w + xx);
            }
    };
    for (std::size_t i = 0; i < known.size(); ++i)
        if (known[i]) ring[i] = 1;
    // The first ring: unknown texels next to a known one.
    for (std::size_t i = 0; i < known.size(); ++i)
        if (!known[i]) {
            bool near = false;
            neighbours(i, [&](std::size_t j) { near |= ring[j] == 1; });
            if (near) frontier.push_back(i);
        }
    std::vector<double> sum(static_cast<std::size_t>(nc), 0.0);
    for (uint32_t r = 2; !frontier.empty(); ++r) {
        for (std::size_t i : frontier) ring[i] = r;  // claimed: not queued twice
        for (std::size_t i : frontier) {
            std::fill(sum.begin(), sum.end(), 0.0);
            int n = 0;
            neighbours(i, [&](std::size_t j) {
                if (ring[j] == 0 || ring[j] >= r) return;
                for (int c = 0; c < nc; ++c) sum[std::size_t(c)] += img.data()[j * std::size_t(nc) + std::size_t(c)];
                ++n;
            });
            for (int c = 0; c < nc; ++c) img.data()[i * std::size_t(nc) + std::size_t(c)] = float(sum[std::size_t(c)] / n);
            known[i] = 1;
        }
        next.clear();
        for (std::size_t i : frontier)
            neighbours(i, [&](std::size_t j) {
                if (ring[j] == 0) { ring[j] = UINT32_MAX; next.push_back(j); }  // UINT32_MAX: queued, not yet readable
            });
        frontier.swap(next);
    }
}

void inpaint(Image& img, const std::vector<uint8_t>& known, double radius, const std::vector<uint8_t>* needed,
             double whole_solve_budget) {
    const int w = img.width(), h = img.height();
    bool any_known = false, any_unknown = false;
    for (uint8_t k : known) (k ? any_known : any_unknown) = true;
    if (!any_known || !any_unknown) return;
    // Unknown texels nobody reads: nearest known values, then fixed like known ones.
    std::vector<uint8_t> fixed = known;
    // The whole solve costs about (front length) × (unknown texels) (see below); only where that
    // is large (an atlas of thousands of charts: minutes) are the texels nobody reads given up,
    // so that small and ordinary textures keep exactly the whole solve's values.
    if (needed) {
        std::size_t unknown = 0, front = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t i = std::size_t(y) * w + x;
                if (known[i]) continue;
                ++unknown;
                front += (x > 0 && known[i - 1]) || (x + 1 < w && known[i + 1]) || (y > 0 && known[i - std::size_t(w)]) ||
                         (y + 1 < h && known[i + std::size_t(w)]);
            }
        if (double(front) * double(unknown) < whole_solve_budget) needed = nullptr;
    }
    if (needed) {
        for (std::size_t i = 0; i < fixed.size(); ++i)
            if (!known[i] && (*needed)[i]) fixed[i] = 2;  // kept out of the nearest fill
        std::vector<uint8_t> seed(fixed.size());
        for (std::size_t i = 0; i < fixed.size(); ++i) seed[i] = fixed[i] == 1;
        Image filled = img;
        fill_nearest(filled, seed);
        for (std::size_t i = 0; i < fixed.size(); ++i)
            if (!known[i] && !(*needed)[i])
                for (int c = 0; c < img.channels(); ++c)
                    img.data()[i * std::size_t(img.channels()) + std::size_t(c)] = filled.data()[i * std::size_t(img.channels()) + std::size_t(c)];
        for (std::size_t i = 0; i < fixed.size(); ++i) fixed[i] = fixed[i] == 2 ? 0 : 1;
        bool any = false;
        for (uint8_t f : fixed) any |= f == 0;
        if (!any) return;
    }
    // OpenCV keeps the marching front in a sorted list (linear insertion), so one solve over many
    // separate holes costs about (front length)² — the whole gutter of an atlas of thousands of
    // charts is one front. Texels further apart than the neighbourhood never see each other, so
    // the unknown texels are grouped (Chebyshev distance <= reach) and each group is solved
    // alone in its box plus a margin: the same values, each front short.
    const int reach = int(std::ceil(radius)) + 1;
    std::vector<int32_t> group(fixed.size(), -1);
    std::vector<std::array<int, 4>> boxes;  // x0, y0, x1, y1 (inclusive)
    std::vector<std::vector<uint32_t>> members;
    std::vector<uint32_t> stack;
    for (std::size_t seed = 0; seed < fixed.size(); ++seed) {
        if (fixed[seed] || group[seed] >= 0) continue;
        const int32_t gid = int32_t(boxes.size());
        boxes.push_back({w, h, -1, -1});
        members.emplace_back();
        group[seed] = gid;
        stack.assign(1, uint32_t(seed));
        while (!stack.empty()) {
            const uint32_t i = stack.back();
            stack.pop_back();
            members.back().push_back(i);
            const int x = int(i % uint32_t(w)), y = int(i / uint32_t(w));
            auto& b = boxes.back();
            b = {std::min(b[0], x), std::min(b[1], y), std::max(b[2], x), std::max(b[3], y)};
            for (int yy = std::max(0, y - reach); yy <= std::min(h - 1, y + reach); ++yy)
                for (int xx = std::max(0, x - reach); xx <= std::min(w - 1, x + reach); ++xx) {
                    const std::size_t j = std::size_t(yy) * w + xx;
                    if (!fixed[j] && group[j] < 0) { group[j] = gid; stack.push_back(uint32_t(j)); }
                }
        }
    }
    const int nc = img.channels();
    parallel_for(boxes.size() * std::size_t(nc), 1, [&](std::size_t k0, std::size_t k1) {
        for (std::size_t k = k0; k < k1; ++k) {
            const std::size_t gi = k / std::size_t(nc);
            const int c = int(k % std::size_t(nc));
            const auto& b = boxes[gi];
            const int x0 = std::max(0, b[0] - reach), y0 = std::max(0, b[1] - reach);
            const int x1 = std::min(w - 1, b[2] + reach), y1 = std::min(h - 1, b[3] + reach);
            // One more texel on every side, marked unknown: OpenCV's NS inpainting reads zeros
            // beyond the edge of what it is given as known, which pulled texels near the edge of
            // the texture towards 0 (a hole 1–3 texels from the edge, 8 or more from any known
            // texel: 0.03–0.11 where its neighbourhood holds 0.50–0.56; with the ring, 0.50–0.56).
            const int cw = x1 - x0 + 3, ch = y1 - y0 + 3;
            cv::Mat mask(ch, cw, CV_8UC1, cv::Scalar(255)), src(ch, cw, CV_32FC1, cv::Scalar(0.0f)), dst;
            for (int y = 1; y + 1 < ch; ++y)
                for (int x = 1; x + 1 < cw; ++x) {
                    const std::size_t i = std::size_t(y - 1 + y0) * w + (x - 1 + x0);
                    const bool mine = group[i] == int32_t(gi);
                    mask.at<uint8_t>(y, x) = mine ? 255 : 0;
                    // Another group's texels are beyond the reach: whatever they hold is never read.
                    src.at<float>(y, x) = fixed[i] ? img.at(x - 1 + x0, y - 1 + y0, c) : 0.0f;
                }
            // Navier–Stokes inpainting: OpenCV's Telea method overshoots wildly on float data
            // (values outside the known range by 30×, measured), the NS one stays within it.
            cv::inpaint(src, mask, dst, radius, cv::INPAINT_NS);
            for (uint32_t i : members[gi]) {
                const int x = int(i % uint32_t(w)), y = int(i / uint32_t(w));
                img.at(x, y, c) = dst.at<float>(y - y0 + 1, x - x0 + 1);
            }
        }
    });
}

void dilate(Image& img, std::vector<uint8_t>& known, int steps) {
    const int w = img.width(), h = img.height(), nc = img.channels();
    for (int s = 0; s < steps; ++s) {
        std::vector<uint8_t> next = known;
        Image out = img;
        bool changed = false;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                if (known[std::size_t(y) * w + x]) continue;
                float sum[4] = {0, 0, 0, 0};
                int n = 0;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        int xx = x + dx, yy = y + dy;
                        if (xx < 0 || yy < 0 || xx >= w || yy >= h || !known[std::size_t(yy) * w + xx]) continue;
                        for (int c = 0; c < std::min(nc, 4); ++c) sum[c] += img.at(xx, yy, c);
                        ++n;
                    }
                if (n == 0) continue;
                for (int c = 0; c < std::min(nc, 4); ++c) out.at(x, y, c) = sum[c] / float(n);
                next[std::size_t(y) * w + x] = 1;
                changed = true;
            }
        img = std::move(out);
        known.swap(next);
        if (!changed) break;
    }
}

void masked_median(Image& img, const std::vector<uint8_t>& known, const std::vector<uint8_t>& apply, int radius) {
    const int w = img.width(), h = img.height(), nc = img.channels();
    Image out = img;
    parallel_for(std::size_t(h), 4, [&](std::size_t y0, std::size_t y1) {
        std::vector<float> v;
        for (int y = int(y0); y < int(y1); ++y)
            for (int x = 0; x < w; ++x) {
                if (!apply[std::size_t(y) * w + x]) continue;
                for (int c = 0; c < nc; ++c) {
                    v.clear();
                    for (int dy = -radius; dy <= radius; ++dy)
                        for (int dx = -radius; dx <= radius; ++dx) {
                            int xx = x + dx, yy = y + dy;
                            if (xx >= 0 && yy >= 0 && xx < w && yy < h && known[std::size_t(yy) * w + xx])
                                v.push_back(img.at(xx, yy, c));
                        }
                    if (v.empty()) continue;
                    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
                    out.at(x, y, c) = v[v.size() / 2];
                }
            }
    });
    img = std::move(out);
}

}  // namespace delight::image
