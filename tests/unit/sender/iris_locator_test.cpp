/* SPDX-License-Identifier: MIT */
/* Tests of the iris-centre locator on synthetic eyes with a known iris position. */
#include "facewire/sender/iris_locator.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace facewire::sender {
namespace {

using common::FeatureVector;
using common::Point;

/*
 * An almond eye 80 px wide (corners at x = 60 and 140, y = 60), `opening` px
 * between the lids, sclera 225 on skin 160, and a dark iris disc of radius
 * `r` at `iris` (sub-pixel, anti-aliased). The contour goes where dlib puts
 * it for the image-left eye (36..41) or the image-right one (42..47).
 */
struct SyntheticEye {
	cv::Mat grey;
	FeatureVector fv{};
};

SyntheticEye drawEye(Point iris, float opening, bool leftEye, float r = 10.0f, int irisLevel = 50)
{
	SyntheticEye e;
	e.grey = cv::Mat(120, 200, CV_8UC1, cv::Scalar(160));
	const float h = opening / 2;
	const std::array<Point, 6> contour = { Point(60, 60), Point(85, 60 - h), Point(115, 60 - h),
					      Point(140, 60), Point(115, 60 + h), Point(85, 60 + h) };
	const std::size_t first = leftEye ? common::lm::kEyeLeftFirst : common::lm::kEyeRightFirst;
	for (std::size_t i = 0; i < 6; ++i)
		e.fv[first + i] = contour[i];

	constexpr int kShift = 4;
	std::vector<cv::Point> poly;
	for (const auto &p : contour)
		poly.emplace_back(cvRound(p.x * 16), cvRound(p.y * 16));
	cv::Mat eye = cv::Mat::zeros(e.grey.size(), CV_8UC1);
	cv::fillConvexPoly(eye, poly, cv::Scalar(255), cv::LINE_AA, kShift);
	cv::Mat sclera(e.grey.size(), CV_8UC1, cv::Scalar(225));
	cv::circle(sclera, cv::Point(cvRound(iris.x * 16), cvRound(iris.y * 16)), cvRound(r * 16),
		   cv::Scalar(irisLevel), cv::FILLED, cv::LINE_AA, kShift);
	/* Lids cover the iris where it leaves the eye, as on a face. */
	sclera.copyTo(e.grey, eye);
	return e;
}

float distance(Point a, Point b)
{
	return std::hypot(a.x - b.x, a.y - b.y);
}

TEST(IrisLocator, FindsDiscCentreWithinOnePixel)
{
	for (const Point iris : { Point(100.0f, 60.0f), Point(100.4f, 61.3f), Point(92.7f, 58.5f),
				  Point(108.2f, 62.1f) }) {
		for (bool left : { true, false }) {
			const SyntheticEye e = drawEye(iris, 36, left);
			bool found = false;
			const Point p = locateIris(e.grey, e.fv, left, &found);
			EXPECT_TRUE(found) << iris;
			EXPECT_LT(distance(p, iris), 1.0f) << "iris " << iris << " located " << p;
		}
	}
}

TEST(IrisLocator, FollowsTheIris)
{
	/* Sweep the iris across the eye: the located x must follow it monotonically and closely. */
	float previous = -1;
	for (float x = 88; x <= 112; x += 4) {
		const SyntheticEye e = drawEye(Point(x, 60), 36, true);
		bool found = false;
		const Point p = locateIris(e.grey, e.fv, true, &found);
		ASSERT_TRUE(found);
		EXPECT_NEAR(p.x, x, 1.0f);
		EXPECT_GT(p.x, previous + 2.0f);
		previous = p.x;
	}
}

TEST(IrisLocator, PartlyCoveredIrisStaysClose)
{
	/* Iris radius 14 in an opening of 30: the lids cut it top and bottom. */
	const Point iris(103.0f, 60.0f);
	const SyntheticEye e = drawEye(iris, 30, true, 14.0f);
	bool found = false;
	const Point p = locateIris(e.grey, e.fv, true, &found);
	EXPECT_TRUE(found);
	EXPECT_LT(distance(p, iris), 1.5f) << p;
}

TEST(IrisLocator, LashesAndLidShadowDoNotPullIt)
{
	/* A dark band of lashes and shadow just under the upper lid, as dark as the iris. */
	const Point iris(108.0f, 62.0f);
	SyntheticEye e = drawEye(iris, 36, true);
	cv::Mat band = cv::Mat::zeros(e.grey.size(), CV_8UC1);
	cv::line(band, cv::Point(66, 57), cv::Point(85, 45), cv::Scalar(255), 3);
	cv::line(band, cv::Point(85, 45), cv::Point(115, 45), cv::Scalar(255), 3);
	cv::line(band, cv::Point(115, 45), cv::Point(134, 57), cv::Scalar(255), 3);
	e.grey.setTo(cv::Scalar(60), band);
	bool found = false;
	const Point p = locateIris(e.grey, e.fv, true, &found);
	EXPECT_TRUE(found);
	EXPECT_LT(distance(p, iris), 1.5f) << p;
}

TEST(IrisLocator, SmallEyeIsUpscaled)
{
	/* The same eye at a quarter of the size: 20 px wide. */
	const Point iris(103.0f, 61.0f);
	const SyntheticEye big = drawEye(iris, 36, true);
	cv::Mat small;
	cv::resize(big.grey, small, cv::Size(), 0.25, 0.25, cv::INTER_AREA);
	FeatureVector fv{};
	for (std::size_t i = 36; i < 42; ++i)
		fv[i] = (big.fv[i] + Point(0.5f, 0.5f)) * 0.25f - Point(0.5f, 0.5f);
	const Point expected = (iris + Point(0.5f, 0.5f)) * 0.25f - Point(0.5f, 0.5f);
	bool found = false;
	const Point p = locateIris(small, fv, true, &found);
	EXPECT_TRUE(found);
	EXPECT_LT(distance(p, expected), 0.5f) << p << " vs " << expected;
}

TEST(IrisLocator, ClosedEyeFallsBackToCentre)
{
	const SyntheticEye e = drawEye(Point(100, 60), 6, true);
	bool found = true;
	const Point p = locateIris(e.grey, e.fv, true, &found);
	EXPECT_FALSE(found);
	const Point c = common::eyeCentre(e.fv, true);
	EXPECT_FLOAT_EQ(p.x, c.x);
	EXPECT_FLOAT_EQ(p.y, c.y);
}

TEST(IrisLocator, NoContrastOrNoFrameFallsBack)
{
	/* No iris at all: the disc has the sclera's level. */
	const SyntheticEye flat = drawEye(Point(100, 60), 36, true, 10.0f, 225);
	bool found = true;
	locateIris(flat.grey, flat.fv, true, &found);
	EXPECT_FALSE(found);

	found = true;
	locateIris(cv::Mat(), flat.fv, true, &found);
	EXPECT_FALSE(found);

	/* An eye cut by the frame border. */
	SyntheticEye cut = drawEye(Point(100, 60), 36, true);
	for (std::size_t i = 36; i < 42; ++i)
		cut.fv[i].x -= 80;
	found = true;
	locateIris(cut.grey, cut.fv, true, &found);
	EXPECT_FALSE(found);

	/* A null `found` is allowed. */
	const Point p = locateIris(flat.grey, flat.fv, true, nullptr);
	EXPECT_NEAR(p.x, 100.0f, 1e-3);
}

} /* namespace */
} /* namespace facewire::sender */
