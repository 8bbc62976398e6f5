/* SPDX-License-Identifier: MIT */
/* Histogram: percentiles of a long-running measurement in fixed memory. */
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace facewire::common {

/*
 * Values in [0, max) in bins of `binWidth`; larger ones land in the last
 * bin, negative ones in the first. A daemon that measures every frame for a
 * day keeps this many counters, not a day of samples. Percentiles are the
 * upper edge of the bin they fall in (so never optimistic by more than a bin).
 */
class Histogram
{
public:
	Histogram(double binWidth, double max);

	void add(double value);
	void clear();

	uint64_t count() const { return count_; }
	/* p in [0, 1]; 0 when empty. */
	double percentile(double p) const;
	double max() const { return max_; }
	double mean() const { return count_ ? sum_ / static_cast<double>(count_) : 0.0; }

private:
	double binWidth_;
	std::vector<uint64_t> bins_;
	uint64_t count_ = 0;
	double sum_ = 0;
	double max_ = 0;
};

} /* namespace facewire::common */
