/* SPDX-License-Identifier: MIT */
/* letterbox: fit, centring, black bars, exact copy at the same size, bad input. */
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "facewire/common/letterbox.h"

using facewire::common::letterbox;
using facewire::common::letterboxRect;

TEST(Letterbox, RectFitsAndCentres)
{
	/* Wider source: full width, bars above and below. */
	EXPECT_EQ(letterboxRect({ 640, 360 }, { 320, 240 }), cv::Rect(0, 30, 320, 180));
	/* Taller source: full height, bars left and right. */
	EXPECT_EQ(letterboxRect({ 240, 320 }, { 320, 240 }), cv::Rect(70, 0, 180, 240));
	/* Same aspect: the whole target, up or down. */
	EXPECT_EQ(letterboxRect({ 64, 48 }, { 640, 480 }), cv::Rect(0, 0, 640, 480));
	EXPECT_EQ(letterboxRect({ 1280, 960 }, { 64, 48 }), cv::Rect(0, 0, 64, 48));
	/* An odd leftover pixel goes to the bottom bar. */
	EXPECT_EQ(letterboxRect({ 100, 50 }, { 100, 51 }), cv::Rect(0, 0, 100, 50));
	/* Extreme aspect: never thinner than a pixel. */
	EXPECT_EQ(letterboxRect({ 10000, 1 }, { 100, 100 }), cv::Rect(0, 49, 100, 1));
	EXPECT_TRUE(letterboxRect({ 0, 10 }, { 100, 100 }).empty());
	EXPECT_TRUE(letterboxRect({ 10, 10 }, { 100, -1 }).empty());
}

TEST(Letterbox, ImageInTheRectBlackOutside)
{
	const cv::Mat src(360, 640, CV_8UC3, cv::Scalar(40, 120, 200));
	const cv::Mat out = letterbox(src, { 320, 240 });
	ASSERT_EQ(out.size(), cv::Size(320, 240));
	ASSERT_EQ(out.type(), CV_8UC3);
	const cv::Rect inner(0, 30, 320, 180);
	EXPECT_EQ(cv::norm(out(inner), cv::Mat(inner.size(), CV_8UC3, cv::Scalar(40, 120, 200)), cv::NORM_INF), 0);
	EXPECT_EQ(cv::countNonZero(out(cv::Rect(0, 0, 320, 30)).reshape(1)), 0);
	EXPECT_EQ(cv::countNonZero(out(cv::Rect(0, 210, 320, 30)).reshape(1)), 0);
}

TEST(Letterbox, ContentIsScaledNotCropped)
{
	/* Left half white, right half black: the middle column of the output marks the split. */
	cv::Mat src(100, 200, CV_8UC3, cv::Scalar::all(0));
	src(cv::Rect(0, 0, 100, 100)).setTo(cv::Scalar::all(255));
	const cv::Mat out = letterbox(src, { 100, 100 });
	ASSERT_EQ(out.size(), cv::Size(100, 100));
	EXPECT_EQ(out.at<cv::Vec3b>(50, 10), cv::Vec3b(255, 255, 255));
	EXPECT_EQ(out.at<cv::Vec3b>(50, 90), cv::Vec3b(0, 0, 0));
	EXPECT_EQ(out.at<cv::Vec3b>(10, 10), cv::Vec3b(0, 0, 0)) << "top bar";
}

TEST(Letterbox, SameSizeIsAnExactCopyAndOutIsReused)
{
	cv::Mat src(48, 64, CV_8UC3);
	cv::randu(src, 0, 255);
	cv::Mat out;
	letterbox(src, src.size(), out);
	EXPECT_EQ(cv::norm(out, src, cv::NORM_INF), 0);
	EXPECT_NE(out.data, src.data) << "a copy, not a view";

	cv::Mat buf(30, 40, CV_8UC3, cv::Scalar::all(7));
	const uchar *before = buf.data;
	letterbox(src, { 40, 30 }, buf);
	EXPECT_EQ(buf.data, before) << "an output of the right size and type keeps its buffer";
	EXPECT_EQ(buf.size(), cv::Size(40, 30));
}

TEST(Letterbox, BadInputGivesEmpty)
{
	EXPECT_TRUE(letterbox(cv::Mat(), { 10, 10 }).empty());
	EXPECT_TRUE(letterbox(cv::Mat(10, 10, CV_8UC3), { 0, 10 }).empty());
	const int dims[] = { 2, 2, 2 };
	EXPECT_TRUE(letterbox(cv::Mat(3, dims, CV_8UC1, cv::Scalar(1)), { 10, 10 }).empty());
}
