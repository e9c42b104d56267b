#include "delight/image/filters.h"

#include <algorithm>

#include <opencv2/photo.hpp>

#include "delight/core/parallel.h"

namespace delight::image {

void inpaint(Image& img, const std::vector<uint8_t>& known, double radius) {
    const int w = img.width(), h = img.height();
    bool any_known = false, any_unknown = false;
    for (uint8_t k : known) (k ? any_known : any_unknown) = true;
    if (!any_known || !any_unknown) return;
    cv::Mat mask(h, w, CV_8UC1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) mask.at<uint8_t>(y, x) = known[std::size_t(y) * w + x] ? 0 : 255;
    for (int c = 0; c < img.channels(); ++c) {
        cv::Mat src(h, w, CV_32FC1), dst;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) src.at<float>(y, x) = known[std::size_t(y) * w + x] ? img.at(x, y, c) : 0.0f;
        // Navier–Stokes inpainting: OpenCV's Telea method overshoots wildly on float data
        // (values outside the known range by 30×, measured), the NS one stays within it.
        cv::inpaint(src, mask, dst, radius, cv::INPAINT_NS);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                if (!known[std::size_t(y) * w + x]) img.at(x, y, c) = dst.at<float>(y, x);
    }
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
