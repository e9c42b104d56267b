#pragma once
/// Logging (spdlog to stderr) with a process-wide verbosity.
#include <spdlog/spdlog.h>

namespace delight::log {

enum class Level { Quiet, Normal, Verbose };
/// Sets the verbosity of the default logger (Quiet: warnings and errors only).
void set_level(Level level);

using spdlog::debug;
using spdlog::error;
using spdlog::info;
using spdlog::warn;

}  // namespace delight::log
