/* SPDX-License-Identifier: MIT */
/* Category loggers, all on one stderr sink so lines never interleave mid-line. */
#include "facewire/common/log.h"

#include <array>
#include <mutex>

#include <spdlog/sinks/stdout_color_sinks.h>

namespace facewire::common {

namespace {

constexpr std::array<const char *, 6> kNames = { "net", "proto", "capture", "analysis", "sink", "eval" };

struct Registry {
	std::once_flag once;
	std::array<std::shared_ptr<spdlog::logger>, kNames.size()> loggers;
	spdlog::level::level_enum level = spdlog::level::info;
};

Registry &registry()
{
	static Registry r;
	std::call_once(r.once, [] {
		auto sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
		for (std::size_t i = 0; i < kNames.size(); ++i) {
			r.loggers[i] = std::make_shared<spdlog::logger>(kNames[i], sink);
			r.loggers[i]->set_pattern("%H:%M:%S.%e %^%l%$ [%n] %v");
			r.loggers[i]->set_level(r.level);
		}
	});
	return r;
}

} /* namespace */

spdlog::logger &logger(LogCategory category)
{
	return *registry().loggers[static_cast<std::size_t>(category)];
}

bool setLogLevel(const char *level)
{
	const auto lvl = spdlog::level::from_str(level);
	if (lvl == spdlog::level::off && std::string_view(level) != "off")
		return false;
	for (auto &l : registry().loggers)
		l->set_level(lvl);
	return true;
}

} /* namespace facewire::common */
