#pragma once
/// `delight evaluate OUT`: how good a recovered scene is — its albedo textures against the true
/// reflectances (TRUTH.xml), and re-renderings of every input view against the input images,
/// with the paper's region statistics (Tables 1–3). No rescaling of any kind anywhere.
///
/// OUT/evaluation.json (written atomically, last):
///   {
///     "version": 1,
///     "out": "<OUT>", "truth": "<TRUTH.xml>" | null, "images": "<DIR>" | null,
///     "spp": int, "seed": int, "seconds": float,
///     "albedo": {                              // all shapes pooled (texel-weighted); absent without --truth
///       "observed": GROUP, "filled": GROUP, "unfilled": GROUP},
///     "shapes": {"<id>": {"albedo": {"observed": GROUP, "filled": GROUP, "unfilled": GROUP,
///                                    "match": "triangles" | "rays", "unmatched": int,
///                                    "texture_size": int}}},
///     "rerender": {                            // all views; absent with --no-render
///       "views": int, "mean_rel_error", "bias", "psnr", "noise_rel_error", "psnr_noise",
///       "block_rel_error", "block_noise_rel_error": float, "epsilon_share": 0.01},
///       (means over the views, bias pooled: ΣΣY_r / ΣΣY_i − 1)
///     "views": {"<sensor id>": VIEW},
///     "regions": [REGION, ...]
///   }
///   GROUP = {"texels": int,                    // texels of that state with a surface point
///            "mean", "median", "p95", "max", "bias", "ratio_bias": float,  // mean over R, G, B of "per_channel"
///            "skipped": int,                   // channel values skipped (true albedo <= 1e-3), R, G and B together
///            "per_channel": {"r"|"g"|"b"|"luminance": {"count", "mean","median","p95","max","bias": float,
///                            "skipped": int, "mean_recovered", "mean_true", "ratio_bias": float}}}
///     relative error |ρ_rec − ρ_true| / ρ_true per texel; bias = mean of (ρ_rec − ρ_true) / ρ_true;
///     ratio_bias = mean ρ_rec / mean ρ_true − 1 over the group's texels. "observed": texels some
///     camera saw; "filled": hole-filled texels; "unfilled": texels with a surface point that
///     were neither (hole filling off). Statistics of an empty set are null.
///   VIEW = {"file": "<input image>", "render": "eval/<id>_render.exr", "pixels": int,
///           "excluded": int, "mean_rel_error", "bias", "bias_rgb": [r, g, b], "psnr", "peak", "mse",
///           "noise_rel_error", "psnr_noise", "noise_mse_share", "epsilon": float,
///           "block_rel_error", "block_noise_rel_error": float, "blocks": int}
///     The pixels used: valid input pixels none of whose 5 rays (centre, corners) hits an emitter
///     ("excluded" counts the others): emitters are given, not recovered, and the noise of their
///     anti-aliased edges would swamp every number here.
///     mean_rel_error = mean over those pixels of |Y_r − Y_i| / (Y_i + ε), luminance, with
///       ε = 1 % of the input's mean luminance over them (keeps black pixels from dominating);
///     bias = ΣY_r / ΣY_i − 1 (bias_rgb per channel);
///     psnr = 10 log10(peak² / mse), mse over the pixels and R, G, B; peak = the largest input
///       luminance among them;
///     noise_rel_error = mean of sqrt(2/π) σ_Y / (Y_i + ε): what the re-render's own Monte Carlo
///       noise alone adds to mean_rel_error (σ_Y from RenderResult::variance, channels taken as
///       independent); psnr_noise = 10 log10(peak² / mean variance): the PSNR its noise alone
///       would allow; noise_mse_share = mean variance / mse; all three null at --spp 1, where a
///       pixel's one sample says nothing of its noise. The input images' own noise is not
///       known here and is part of mean_rel_error as well.
///     block_rel_error = the same relative error between the mean luminances of 8 × 8 pixel blocks
///       (the pixels used in each block; blocks with fewer than half used are skipped): noise
///       shrinks about 8×, systematic error stays; block_noise_rel_error = its render-noise share.
///   REGION = {"view": id, "kind": "rect" | "shape", "rect": [x, y, w, h] | "shape": id,
///             "default": bool, "pixels": int,
///             "original": STATS, "rerendered": STATS,
///             "rel_mean_luminance": float, "dx": float, "dy": float}
///   STATS = {"mean_luminance", "std_luminance": float, "mean_rgb": [r, g, b], "xy": [x, y]}
///     luminance Rec.709; xy from the mean RGB (image/colour.h); std is the population standard
///     deviation over the region's pixels; rel_mean_luminance = Y_rerendered / Y_original − 1.
///     A shape region = the pixels whose centre ray and its 4 corner rays all hit that shape.
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "delight/core/math.h"
#include "delight/image/image.h"
#include "delight/scene/scene.h"
#include "delight/trace/tracer.h"

namespace delight::eval {

/// A region of one view for the paper's statistics.
struct Region {
    enum class Kind { Rect, Shape };
    std::string view;   ///< sensor id (or index)
    Kind kind = Kind::Rect;
    int x = 0, y = 0, w = 0, h = 0;  ///< Rect: pixels [x, x+w) × [y, y+h)
    std::string shape;  ///< Shape: its id
    bool is_default = false;  ///< chosen by evaluate, not given
};

/// Parses "VIEW:x,y,w,h" or "VIEW:shape=ID"; throws Error(Usage) saying what is wrong.
Region parse_region(const std::string& spec);

/// Everything `evaluate` needs.
struct EvaluateOptions {
    std::string out;                              ///< the folder `delight recover` wrote
    std::string truth;                            ///< TRUTH.xml ("" : no albedo part)
    std::string images;                           ///< image folder ("" : the captures OUT/report.json records)
    std::map<std::string, std::string> defines;   ///< -D name=value, for TRUTH.xml
    /// Re-render samples per pixel. 32: datasets/cbox (15 views of 256²) re-renders in ~70 s on
    /// 2 shared cores; its noise alone then accounts for 7.7 % of the 10.8 % mean per-pixel
    /// relative error there (1.0 % of 1.4 % on 8 × 8 blocks), the inputs' own 100 spp noise for most
    /// of the rest.
    int spp = 32;
    uint64_t seed = 0;                            ///< re-render seed
    std::vector<Region> regions;                  ///< none: per shape, the view where it covers most pixels
    bool views = false;                           ///< write OUT/views/<view>_{albedo,shading}.exr, _error.png
    bool render = true;                           ///< false: albedo part only
};

/// Statistics of one set of relative errors (one channel or luminance).
struct ErrorStats {
    std::size_t count = 0;     ///< values used
    std::size_t skipped = 0;   ///< values skipped (true value <= threshold)
    double mean = 0, median = 0, p95 = 0, max = 0;  ///< of |relative error|
    double bias = 0;           ///< mean signed relative error
    double mean_recovered = 0, mean_true = 0;       ///< over the texels used
    double ratio_bias = 0;     ///< mean_recovered / mean_true − 1
};

/// Collects (recovered, true) pairs of one channel and summarises them.
class ErrorAccumulator {
public:
    /// Pairs with true value <= threshold are counted as skipped (relative error undefined).
    explicit ErrorAccumulator(double threshold = 1e-3) : m_threshold(threshold) {}
    void add(double recovered, double truth);
    void merge(const ErrorAccumulator& o);
    ErrorStats stats() const;

private:
    double m_threshold;
    std::vector<float> m_abs;  // |relative error| per used pair
    double m_signed = 0, m_rec = 0, m_true = 0;
    std::size_t m_skipped = 0;
};

/// One state group of texels (observed / filled / unfilled) of one shape or of all shapes.
struct AlbedoGroup {
    std::size_t texels = 0;
    std::array<ErrorStats, 4> channel;  ///< R, G, B, luminance
};

/// A shape's albedo against the truth.
struct ShapeAlbedo {
    std::string id;
    int texture_size = 0;
    AlbedoGroup observed, filled, unfilled;
    std::string match;            ///< "triangles" (same mesh: triangle + barycentrics) or "rays"
    std::size_t unmatched = 0;    ///< texels whose point was not found on the truth shape (not counted)
};

/// Accumulators of one group (kept so that shapes can be pooled).
struct AlbedoAccumulators {
    std::size_t texels = 0;
    std::array<ErrorAccumulator, 4> channel;
    void merge(const AlbedoAccumulators& o);
    AlbedoGroup group() const;
};

/// Per texel state in OUT/maps/<id>_coverage.exr (bake::TexelState's numbers).
enum class Coverage : uint8_t { Empty = 0, Observed = 1, Filled = 2, Gutter = 3 };

/// Compares shape `shape` of the recovered scene (its reflectance a bitmap on its own uvs: the
/// atlas) with the shape of the same id in `truth`: every texel with a surface point, the
/// texel's value against the true reflectance at that point through the truth shape's uvs.
/// `coverage` is the recovered texture's size, one channel. When the meshes differ (vertex
/// positions), the point is found on the truth shape by short rays along ±normal with
/// `truth_tracer` (built on `truth`; may be null when the meshes match).
/// Throws Error(Input) when the truth lacks the shape or the texture is not a bitmap.
ShapeAlbedo compare_albedo(const scene::Scene& recovered, std::size_t shape, const image::Image& coverage, int padding,
                           const scene::Scene& truth, const trace::Tracer* truth_tracer,
                           std::array<AlbedoAccumulators, 3>* pooled = nullptr);

/// Statistics of a set of pixels of one image.
struct PixelStats {
    std::size_t pixels = 0;
    double mean_luminance = 0, std_luminance = 0;
    Vec3d mean_rgb{0, 0, 0};
    Vec2d xy{0, 0};
};

/// Mean/std luminance, mean RGB and xy of the pixels with mask[i] != 0.
PixelStats pixel_stats(const image::Image& img, const std::vector<uint8_t>& mask);

/// One view's re-render against its input.
struct ViewResult {
    std::string id, file, render_file;
    std::size_t pixels = 0;
    double mean_rel_error = 0, bias = 0, psnr = 0, peak = 0, mse = 0, epsilon = 0;
    Vec3d bias_rgb{0, 0, 0};
    double noise_rel_error = 0, psnr_noise = 0, noise_mse_share = 0;
    double block_rel_error = 0, block_noise_rel_error = 0;  ///< the same over kBlock² pixel blocks
    std::size_t blocks = 0, excluded = 0;  ///< blocks used; valid pixels left out (they touch an emitter)
    double sum_input = 0, sum_render = 0;  ///< Σ luminance over the pixels used (for pooling)
};

/// Compares a render (mean and variance of the mean) with an input image over the pixels with
/// `used` != 0; PSNR peak = the largest input luminance among them (see the layout above).
ViewResult compare_view(const image::Image& input, const image::Image& render, const image::Image& variance,
                        const std::vector<uint8_t>& used);

/// Side of the pixel blocks of ViewResult::block_rel_error.
constexpr int kBlock = 8;

/// A region's statistics, original beside re-rendered.
struct RegionResult {
    Region region;
    PixelStats original, rerendered;
    double rel_mean_luminance = 0, dx = 0, dy = 0;
};

/// Per pixel of a view, from 5 rays (centre and 4 corners).
struct PixelShapes {
    std::vector<int32_t> shape;    ///< the shape all 5 rays hit; −1 when they disagree; −2 when the centre ray hits nothing
    std::vector<uint8_t> emitter;  ///< 1 when any of the 5 rays hits an emitting shape
};
/// Casts the 5 rays of every pixel of `sensor`.
PixelShapes pixel_shapes(const scene::Scene& scene, const trace::Tracer& tracer, std::size_t sensor);

/// The error image: signed relative luminance error (render − input) / (input + ε) in a diverging
/// blue–white–red map over ±`scale`, with a colour bar and labelled ticks drawn under the image.
/// Returned in linear RGB, ready for image::write to a PNG. Pixels with valid = 0 are grey.
image::Image error_image(const image::Image& input, const image::Image& render, const std::vector<uint8_t>& valid,
                         double epsilon, double scale = 0.10);

/// What `evaluate` found.
struct EvaluationResult {
    std::vector<ShapeAlbedo> shapes;
    std::optional<AlbedoGroup> all_observed, all_filled, all_unfilled;
    std::vector<ViewResult> views;
    ViewResult summary;   ///< mean_rel_error, psnr, noise: means over the views; bias pooled
    std::vector<RegionResult> regions;
    double seconds = 0;
    std::string json;     ///< what was written to OUT/evaluation.json
};

/// Runs the evaluation and writes OUT/evaluation.json, OUT/eval/<view>_render.exr and (views)
/// OUT/views/…. Everything is checked before anything is written: a missing OUT/report.json or
/// OUT/scene.xml, a truth lacking a shape, an unknown shape or view in a region, a region outside
/// the image → Error(Input) naming it.
EvaluationResult evaluate(const EvaluateOptions& options);

/// The readable table `delight evaluate` prints.
std::string format_table(const EvaluationResult& result);

}  // namespace delight::eval
