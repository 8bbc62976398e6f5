/* SPDX-License-Identifier: MIT */
/* One-Euro landmark smoothing: jitter goes down, motion gets through. */
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "facewire/common/landmark_filter.h"

using namespace facewire::common;

namespace {

FeatureVector at(float x, float y)
{
	FeatureVector fv;
	fv.fill(Point(x, y));
	return fv;
}

} /* namespace */

TEST(LandmarkFilter, FirstFramePassesUnchanged)
{
	LandmarkFilter f;
	const FeatureVector out = f.filter(at(10, 20), 1.0f / 30);
	EXPECT_EQ(out[0], Point(10, 20));
}

TEST(LandmarkFilter, ReducesJitterOfAStillFace)
{
	std::mt19937 rng(7);
	std::normal_distribution<float> jitter(0.0f, 1.5f);
	LandmarkFilter f;
	double rawVar = 0, outVar = 0;
	const int n = 600;
	for (int i = 0; i < n; ++i) {
		FeatureVector fv = at(100, 100);
		for (auto &p : fv)
			p += Point(jitter(rng), jitter(rng));
		const FeatureVector out = f.filter(fv, 1.0f / 30);
		if (i < 30)
			continue;
		for (std::size_t p = 0; p < kFeaturePointCount; ++p) {
			rawVar += std::pow(fv[p].x - 100, 2);
			outVar += std::pow(out[p].x - 100, 2);
		}
	}
	/* At 1.5 Hz a 30 fps first-order low-pass keeps about a quarter of white noise's power. */
	EXPECT_LT(outVar, 0.35 * rawVar);
}

TEST(LandmarkFilter, FastMotionGetsThroughWithSmallLag)
{
	LandmarkFilter f;
	FeatureVector out;
	/* 300 px/s to the right for one second. */
	for (int i = 0; i <= 30; ++i)
		out = f.filter(at(100.0f + 10.0f * static_cast<float>(i), 50), 1.0f / 30);
	const float lag = 400.0f - out[0].x;
	EXPECT_GT(lag, 0.0f);
	EXPECT_LT(lag, 25.0f); /* under 2.5 frames of motion */
	EXPECT_FLOAT_EQ(out[0].y, 50.0f);
}

TEST(LandmarkFilter, ResetForgetsThePast)
{
	LandmarkFilter f;
	f.filter(at(0, 0), 1.0f / 30);
	f.reset();
	EXPECT_EQ(f.filter(at(300, 300), 1.0f / 30)[5], Point(300, 300));
}
