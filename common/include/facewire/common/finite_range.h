/* SPDX-License-Identifier: MIT */
/* A command-line check for real numbers that refuses NaN and infinities, which CLI::Range lets through. */
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

namespace facewire::common {

/*
 * Every comparison with NaN is false, so CLI::Range(lo, hi) passes "nan",
 * and a NaN duration later converts to an integer with undefined behaviour.
 * This parses the text itself: a finite number in [lo, hi], or the error.
 */
inline CLI::Validator finiteRange(double lo, double hi)
{
	return CLI::Validator(
		[lo, hi](std::string &text) -> std::string {
			errno = 0;
			char *end = nullptr;
			const double v = std::strtod(text.c_str(), &end);
			if (end == text.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
				return fmt::format("{} is not a finite number", text);
			if (v < lo || v > hi)
				return fmt::format("{} is not in {} to {}", text, lo, hi);
			return {};
		},
		fmt::format("FLOAT in [{} - {}]", lo, hi));
}

/* A finite number >= 0. */
inline CLI::Validator finiteNonNegative()
{
	return finiteRange(0.0, 1e300);
}

} /* namespace facewire::common */
