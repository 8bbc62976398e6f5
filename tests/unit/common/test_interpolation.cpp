/* SPDX-License-Identifier: MIT */
/* Eq. 2 interpolation, quantisation and feature-vector helpers. */
#include <cmath>

#include <gtest/gtest.h>

#include "facewire/common/interpolation.h"
#include "facewire/common/quantization.h"

using namespace facewire::common;

namespace {

FeatureVector filled(float x, float y)
{
	FeatureVector fv;
	for (std::size_t i = 0; i < fv.size(); ++i)
		fv[i] = Point(x + static_cast<float>(i), y - static_cast<float>(i));
	return fv;
}

} /* namespace */

TEST(Interpolation, EndPointsAndMidpoint)
{
	const FeatureVector a = filled(10, 50), b = filled(30, 10);
	const FeatureVector atI = interpolateFeatures(a, 4, b, 8, 4);
	const FeatureVector atJ = interpolateFeatures(a, 4, b, 8, 8);
	const FeatureVector mid = interpolateFeatures(a, 4, b, 8, 5);
	for (std::size_t p = 0; p < kFeaturePointCount; ++p) {
		EXPECT_EQ(atI[p], a[p]);
		EXPECT_EQ(atJ[p], b[p]);
		/* (5 - 4) / (8 - 4) = 1/4 of the way. */
		EXPECT_FLOAT_EQ(mid[p].x, a[p].x + 0.25f * 20.0f);
		EXPECT_FLOAT_EQ(mid[p].y, a[p].y - 0.25f * 40.0f);
	}
}

TEST(Interpolation, ClampsOutsideTheInterval)
{
	const FeatureVector a = filled(0, 0), b = filled(10, 10);
	EXPECT_EQ(interpolateFeatures(a, 2, b, 5, 0)[0], a[0]);
	EXPECT_EQ(interpolateFeatures(a, 2, b, 5, 9)[0], b[0]);
	/* Degenerate interval: no division by zero. */
	EXPECT_EQ(interpolateFeatures(a, 3, b, 3, 3)[0], b[0]);
}

TEST(Quantisation, RoundTripWithinHalfAStep)
{
	FeatureVector fv = filled(123.37f, 401.91f);
	fv[5] = Point(-3.26f, 0.24f);
	for (float step : { 0.25f, 0.5f, 1.0f }) {
		const auto q = quantise(fv, step);
		ASSERT_EQ(q.size(), 2 * kFeaturePointCount);
		FeatureVector back;
		ASSERT_TRUE(dequantise(q, step, back));
		for (std::size_t p = 0; p < kFeaturePointCount; ++p) {
			EXPECT_LE(std::abs(back[p].x - fv[p].x), step / 2 + 1e-4f);
			EXPECT_LE(std::abs(back[p].y - fv[p].y), step / 2 + 1e-4f);
		}
	}
}

TEST(Quantisation, RoundsHalfAwayFromZeroAndClamps)
{
	FeatureVector fv{};
	fv[0] = Point(0.25f, -0.25f); /* step 0.5: 0.5 steps -> 1 and -1 */
	fv[1] = Point(1e9f, -1e9f);
	const auto q = quantise(fv, 0.5f);
	EXPECT_EQ(q[0], 1);
	EXPECT_EQ(q[1], -1);
	EXPECT_EQ(q[2], kMaxQuantisedCoord);
	EXPECT_EQ(q[3], -kMaxQuantisedCoord);
}

TEST(Quantisation, RejectsWrongLength)
{
	FeatureVector out;
	std::vector<int32_t> shortCoords(10, 0);
	EXPECT_FALSE(dequantise(shortCoords, 0.5f, out));
}

TEST(Quantisation, WithinATolerancePxEveryCodeIsCloseEnough)
{
	FeatureVector fv{};
	for (std::size_t i = 0; i < fv.size(); ++i)
		fv[i] = Point(10.0f + 0.37f * static_cast<float>(i), -3.0f - 0.61f * static_cast<float>(i));
	const float step = 1.5f;
	/* Below half a step: only the rounded code, as quantise() gives it. */
	for (const float none : { 0.0f, 0.5f, 0.74f }) {
		const auto r = quantiseWithin(fv, step, none);
		EXPECT_EQ(r.coords, quantise(fv, step));
		EXPECT_EQ(r.low, r.coords);
		EXPECT_EQ(r.high, r.coords);
	}
	const float tolerance = 1.0f;
	const auto r = quantiseWithin(fv, step, tolerance);
	ASSERT_EQ(r.coords, quantise(fv, step));
	std::size_t two = 0;
	for (std::size_t i = 0; i < r.coords.size(); ++i) {
		const double v = (i & 1) ? fv[i / 2].y : fv[i / 2].x;
		ASSERT_LE(r.low[i], r.coords[i]);
		ASSERT_GE(r.high[i], r.coords[i]);
		for (int32_t c = r.low[i]; c <= r.high[i]; ++c)
			EXPECT_LE(std::abs(c * step - v), tolerance + 1e-4) << i << " " << c;
		/* The bounds are tight: one code further is too far. */
		EXPECT_GT(std::abs((r.low[i] - 1) * step - v), tolerance - 1e-4);
		EXPECT_GT(std::abs((r.high[i] + 1) * step - v), tolerance - 1e-4);
		two += r.high[i] > r.low[i];
	}
	/* An interval 2/1.5 codes wide holds two codes a third of the time. */
	EXPECT_GT(two, 20u);
	EXPECT_LT(two, 80u);
	/* Worked by hand: 10.0 / 1.5 = 6.67 rounds to 7, and 6 (9.0 px) is 1 px away too. */
	FeatureVector one{};
	one[0] = Point(10.0f, 10.4f);
	const auto h = quantiseWithin(one, 1.5f, 1.0f);
	EXPECT_EQ(h.coords[0], 7);
	EXPECT_EQ(h.low[0], 6);
	EXPECT_EQ(h.high[0], 7);
	EXPECT_EQ(h.low[1], 7);	/* 10.4: 6 is 1.4 px away */
	EXPECT_EQ(h.high[1], 7);
}

TEST(Landmarks, InterOcularDistanceAndBox)
{
	FeatureVector fv{};
	for (auto &p : fv)
		p = Point(50, 50);
	for (std::size_t i = 36; i < 42; ++i)
		fv[i] = Point(20, 40);
	for (std::size_t i = 42; i < 48; ++i)
		fv[i] = Point(80, 40);
	fv[0] = Point(0, 0);
	fv[16] = Point(100, 100);
	EXPECT_FLOAT_EQ(interOcularDistance(fv), 60.0f);
	const cv::Rect2f box = landmarkBox(fv, 0.1f);
	EXPECT_FLOAT_EQ(box.x, -5.0f);
	EXPECT_FLOAT_EQ(box.width, 110.0f);
}
