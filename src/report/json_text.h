#pragma once
// The report's reading of report.json / evaluation.json (defensively: a missing or mistyped key
// is a dash, never an exception) and its number formatting.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "svg.h"  // tick_label

namespace delight::report {

using json = nlohmann::json;

// --- reading JSON defensively -----------------------------------------------------------------

/// j[k0][k1]… or nullptr when any step is missing or not an object.
inline const json* at(const json* j, std::initializer_list<const char*> path) {
    for (const char* k : path) {
        if (!j || !j->is_object()) return nullptr;
        auto it = j->find(k);
        if (it == j->end()) return nullptr;
        j = &*it;
    }
    return j;
}
inline const json* at(const json& j, std::initializer_list<const char*> path) { return at(&j, path); }

inline std::optional<double> number(const json* j) {
    if (j && j->is_number()) return j->get<double>();
    return std::nullopt;
}
/// The first of several spellings of a key that is a number.
inline std::optional<double> number_of(const json* j, std::initializer_list<const char*> keys) {
    for (const char* k : keys)
        if (auto v = number(at(j, {k}))) return v;
    return std::nullopt;
}
inline std::string text(const json* j, const std::string& fallback = "") {
    if (!j) return fallback;
    if (j->is_string()) return j->get<std::string>();
    if (j->is_null()) return fallback;
    return j->dump();
}

inline std::optional<json> read_json(const std::filesystem::path& p, std::string* problem) {
    std::error_code ec;
    const auto st = std::filesystem::status(p, ec);
    if (std::filesystem::exists(st) && !std::filesystem::is_regular_file(st)) {  // a folder: reading it threw
        if (problem) *problem = "not a file";
        return std::nullopt;
    }
    std::ifstream f(p);
    if (!f) {
        if (problem) *problem = "not found";
        return std::nullopt;
    }
    json j = json::parse(f, nullptr, false);
    if (j.is_discarded()) {
        if (problem) *problem = "not valid JSON";
        return std::nullopt;
    }
    return j;
}

// --- formatting -------------------------------------------------------------------------------

inline std::string num(std::optional<double> v, int sig = 4) {
    if (!v) return "–";
    if (!std::isfinite(*v)) return fmt::format("{}", *v);
    double a = std::abs(*v);
    if (a != 0 && (a >= 1e7 || a < 1e-4)) return tick_label(*v, false);
    if (a == std::floor(a) && a < 1e7) return fmt::format("{:.0f}", *v);
    return fmt::format("{:.{}g}", *v, sig);
}
inline std::string pct(std::optional<double> v, int sig = 3) { return v ? fmt::format("{:.{}g} %", *v * 100.0, sig) : "–"; }
inline std::string count_text(double v) {
    if (v >= 1e9) return fmt::format("{:.3g} G", v * 1e-9);
    if (v >= 1e6) return fmt::format("{:.3g} M", v * 1e-6);
    if (v >= 1e4) return fmt::format("{:.3g} k", v * 1e-3);
    return fmt::format("{:.0f}", v);
}
inline std::string seconds_text(double s) {
    if (s < 1e-3) return fmt::format("{:.0f} µs", s * 1e6);
    if (s < 1) return fmt::format("{:.0f} ms", s * 1e3);
    if (s < 120) return fmt::format("{:.2f} s", s);
    return fmt::format("{:.0f} min {:.0f} s", std::floor(s / 60), std::fmod(s, 60));
}
/// A JSON value as short text: numbers formatted, arrays of numbers as (a, b, c). Nesting deeper
/// than a report has is cut to "…" (a report.json edited to 50 000 levels overflowed the stack).
inline std::string value_text(const json& v, int depth = 0) {
    if (v.is_number()) return num(v.get<double>());
    if (v.is_string()) return v.get<std::string>();
    if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
    if ((v.is_array() || v.is_object()) && depth >= 8) return "…";
    if (v.is_array()) {
        std::string s;
        for (const auto& e : v) s += (s.empty() ? "" : ", ") + value_text(e, depth + 1);
        return "(" + s + ")";
    }
    if (v.is_object()) {
        std::string s;
        for (auto it = v.begin(); it != v.end(); ++it) s += (s.empty() ? "" : ", ") + it.key() + " " + value_text(it.value(), depth + 1);
        return s;
    }
    return "–";
}

/// "cornell-box/scene.xml": the file and its folder, which usually names the scene.

}  // namespace delight::report
