#include "delight/core/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace delight::log {

static std::shared_ptr<spdlog::logger> make_logger() {
    auto logger = spdlog::stderr_color_mt("delight");
    logger->set_pattern("[%H:%M:%S.%e] %^%l%$ %v");
    return logger;
}

void set_level(Level level) {
    static auto logger = [] { auto l = make_logger(); spdlog::set_default_logger(l); return l; }();
    switch (level) {
        case Level::Quiet: logger->set_level(spdlog::level::warn); break;
        case Level::Normal: logger->set_level(spdlog::level::info); break;
        case Level::Verbose: logger->set_level(spdlog::level::debug); break;
    }
}

}  // namespace delight::log
