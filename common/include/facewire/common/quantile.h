/* SPDX-License-Identifier: MIT */
/* The p-quantile of a sample by nearest rank, as the studies and reports quote it. */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace facewire::common {

/* Nearest rank: the ceil(p * n)-th smallest (p clamped to 0..1, at least the first); 0 for an empty sample. */
inline double quantile(std::vector<double> v, double p)
{
	if (v.empty())
		return 0;
	const double rank = std::ceil(std::clamp(p, 0.0, 1.0) * static_cast<double>(v.size()));
	const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(std::max(rank, 1.0)) - 1);
	std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
	return v[i];
}

} /* namespace facewire::common */
