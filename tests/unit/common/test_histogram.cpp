/* SPDX-License-Identifier: MIT */
/* Histogram percentiles against sorted samples. */
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

#include "facewire/common/histogram.h"

using facewire::common::Histogram;

TEST(Histogram, PercentilesWithinABinOfTheExactOnes)
{
	Histogram h(1.0, 1000.0);
	std::mt19937 rng(3);
	std::gamma_distribution<double> g(4.0, 50.0);
	std::vector<double> v;
	for (int i = 0; i < 20000; i++) {
		v.push_back(std::min(999.0, g(rng)));
		h.add(v.back());
	}
	std::sort(v.begin(), v.end());
	for (double p : { 0.5, 0.9, 0.99 }) {
		const double exact = v[static_cast<std::size_t>(p * v.size()) - 1];
		EXPECT_GE(h.percentile(p), exact);
		EXPECT_LE(h.percentile(p), exact + 1.0);
	}
	EXPECT_EQ(h.count(), 20000u);
	EXPECT_DOUBLE_EQ(h.max(), v.back());
}

TEST(Histogram, EdgesAndEmpty)
{
	Histogram h(10.0, 100.0);
	EXPECT_EQ(h.percentile(0.5), 0.0);
	h.add(-5);	/* first bin */
	h.add(5000);	/* last bin; max stays exact */
	h.add(std::numeric_limits<double>::quiet_NaN());
	EXPECT_EQ(h.count(), 2u);
	EXPECT_EQ(h.percentile(0.5), 10.0);
	EXPECT_EQ(h.percentile(1.0), 5000.0);
	EXPECT_EQ(h.max(), 5000.0);
	h.clear();
	EXPECT_EQ(h.count(), 0u);
}
