/* SPDX-License-Identifier: MIT */
/* Histogram: fixed bins, percentiles by cumulative count. */
#include "facewire/common/histogram.h"

#include <algorithm>
#include <cmath>

namespace facewire::common {

Histogram::Histogram(double binWidth, double max)
	: binWidth_(binWidth > 0 ? binWidth : 1.0),
	  bins_(static_cast<std::size_t>(std::max(1.0, std::ceil(max / (binWidth > 0 ? binWidth : 1.0)))), 0)
{
}

void Histogram::add(double value)
{
	if (!std::isfinite(value))
		return;
	const double b = std::floor(value / binWidth_);
	const std::size_t i = b <= 0 ? 0 : std::min(bins_.size() - 1, static_cast<std::size_t>(b));
	bins_[i]++;
	max_ = count_ ? std::max(max_, value) : value;
	count_++;
	sum_ += value;
}

void Histogram::clear()
{
	std::fill(bins_.begin(), bins_.end(), 0);
	count_ = 0;
	sum_ = 0;
	max_ = 0;
}

double Histogram::percentile(double p) const
{
	if (!count_)
		return 0.0;
	const double rank = std::clamp(p, 0.0, 1.0) * static_cast<double>(count_);
	const uint64_t need = std::max<uint64_t>(1, static_cast<uint64_t>(std::ceil(rank)));
	uint64_t seen = 0;
	for (std::size_t i = 0; i < bins_.size(); i++) {
		seen += bins_[i];
		if (seen >= need)
			return i + 1 == bins_.size() ? max_ : std::min(max_, static_cast<double>(i + 1) * binWidth_);
	}
	return max_;
}

} /* namespace facewire::common */
