/* SPDX-License-Identifier: MIT */
/* Logging by category and level, over spdlog (one logger per category). */
#pragma once

#include <memory>

#include <spdlog/spdlog.h>

namespace facewire::common {

enum class LogCategory { Net, Proto, Capture, Analysis, Sink, Eval };

/* The logger of a category; created on first use, all writing to stderr. */
spdlog::logger &logger(LogCategory category);

/* Sets the level of every category: trace, debug, info, warn, error, off. */
bool setLogLevel(const char *level);

} /* namespace facewire::common */

#define FW_LOG(cat, lvl, ...) \
	::facewire::common::logger(::facewire::common::LogCategory::cat).lvl(__VA_ARGS__)
