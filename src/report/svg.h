#pragma once
// Inline SVG for the report: line plots with linear or log axes, horizontal bars, colour scales.
// Internal to the module; the output is a complete <svg> element with no external references.
#include <string>
#include <vector>

namespace delight::report {

/// One line of a plot.
struct Series {
    std::string name;
    std::vector<double> x, y;
    std::string colour = "#1f5fa8";
    bool dashed = false;
};

/// A line plot.
struct Plot {
    std::string title, x_label, y_label;
    bool log_x = false, log_y = false;
    bool integer_x = false;  ///< ticks only at whole numbers (iterations)
    bool percent_y = false;  ///< y tick labels as percentages
    int width = 540, height = 320;
    std::vector<Series> series;
};

/// The plot as SVG. Points that a log axis cannot show (≤ 0, not finite) are left out and counted
/// in a note under the plot.
std::string svg_plot(const Plot& plot);

/// Horizontal bars with a label and a value text each (the timings per stage).
std::string svg_bars(const std::vector<std::string>& labels, const std::vector<double>& values,
                     const std::vector<std::string>& value_texts, int width = 540);

/// A colour bar of the diverging map from −scale to +scale, with tick labels as percentages.
std::string svg_diverging_scale(double scale, const std::string& low_text, const std::string& high_text, int width = 240);

/// Tick positions of an axis over [lo, hi]: "nice" steps (1, 2, 5 × 10^k) on a linear axis,
/// decades (and 2, 5 within them when the range is short) on a log axis.
std::vector<double> axis_ticks(double lo, double hi, bool log, bool integer);
/// A short tick label: 0.001, 2.5, 1e+08 → "1e8", percentages as "1.5 %".
std::string tick_label(double v, bool percent);

/// Text made safe for HTML/SVG element content and attribute values.
std::string escape(const std::string& s);

}  // namespace delight::report
