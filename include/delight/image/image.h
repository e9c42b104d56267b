#pragma once
/// Float images (w × h × c, row 0 at the top) and their file formats.
#include <string>
#include <vector>

#include "delight/core/math.h"

namespace delight::image {

/// A float image, interleaved channels, row-major, row 0 is the top row.
class Image {
public:
    Image() = default;
    Image(int width, int height, int channels, float fill = 0.0f)
        : m_w(width), m_h(height), m_c(channels), m_data(std::size_t(width) * height * channels, fill) {}
    int width() const { return m_w; }
    int height() const { return m_h; }
    int channels() const { return m_c; }
    bool empty() const { return m_data.empty(); }
    float& at(int x, int y, int c) { return m_data[(std::size_t(y) * m_w + x) * m_c + c]; }
    float at(int x, int y, int c) const { return m_data[(std::size_t(y) * m_w + x) * m_c + c]; }
    /// RGB of a pixel (a 1-channel image repeats its value).
    Color rgb(int x, int y) const {
        const float* p = &m_data[(std::size_t(y) * m_w + x) * m_c];
        return m_c >= 3 ? Color{p[0], p[1], p[2]} : Color{p[0]};
    }
    /// The same by pixel index y · width + x (no division where the caller holds the index).
    Color rgb_at(std::size_t pixel) const {
        const float* p = &m_data[pixel * std::size_t(m_c)];
        return m_c >= 3 ? Color{p[0], p[1], p[2]} : Color{p[0]};
    }
    void set_rgb(int x, int y, const Color& v) {
        float* p = &m_data[(std::size_t(y) * m_w + x) * m_c];
        for (int c = 0; c < std::min(m_c, 3); ++c) p[c] = v[c];
    }
    std::vector<float>& data() { return m_data; }
    const std::vector<float>& data() const { return m_data; }

private:
    int m_w = 0, m_h = 0, m_c = 0;
    std::vector<float> m_data;
};

/// What a file held besides its pixels.
struct ImageInfo {
    bool srgb_encoded = false;  ///< 8/16-bit integer formats (PNG, JPEG, BMP…) that are sRGB-encoded
    int bits = 32;              ///< bits per channel in the file
};

/// Reads any format OpenImageIO knows. Integer formats are returned as stored, in [0,1]
/// (not linearised); `info` says whether they are sRGB-encoded. Throws Error(IO) naming the file.
Image read(const std::string& path, ImageInfo* info = nullptr);
/// Writes EXR (float, or half when `half`), HDR, PFM, PNG/JPEG (8-bit, encoded to sRGB). The file is
/// written to a temporary name beside it and renamed, so it is never left half-written.
void write(const Image& img, const std::string& path, bool half = false);

/// sRGB transfer functions (IEC 61966-2-1).
float srgb_to_linear(float v);
float linear_to_srgb(float v);
/// Applies srgb_to_linear to the first three channels (alpha is left alone).
void srgb_to_linear(Image& img);

/// Rec.709 luminance.
inline float luminance(const Color& c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

}  // namespace delight::image
