/* SPDX-License-Identifier: MIT */
/* The pure pieces of the codec comparison: sizes, frame hold, rates, command lines. */
#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "../../../tools/eval/codec_compare.h"

using namespace facewire;
using namespace facewire::tools::codec;

namespace {

bool hasPair(const std::vector<std::string> &args, const std::string &key, const std::string &value)
{
	for (std::size_t i = 0; i + 1 < args.size(); ++i)
		if (args[i] == key && args[i + 1] == value)
			return true;
	return false;
}

bool has(const std::vector<std::string> &args, const std::string &word)
{
	return std::find(args.begin(), args.end(), word) != args.end();
}

} /* namespace */

TEST(CodecCompare, ScaledDimensionIsEven)
{
	EXPECT_EQ(scaledDimension(512, 1), 512);
	EXPECT_EQ(scaledDimension(512, 4), 128);
	EXPECT_EQ(scaledDimension(480, 4), 120);
	/* 250 / 4 = 62.5 -> 62; 270 / 4 = 67 -> 66 (yuv420p needs even). */
	EXPECT_EQ(scaledDimension(250, 4), 62);
	EXPECT_EQ(scaledDimension(270, 4), 66);
	EXPECT_EQ(scaledDimension(3, 4), 2);
	EXPECT_EQ(scaledDimension(101, 0), 100);
}

TEST(CodecCompare, SentAndHeldFrames)
{
	EXPECT_EQ(sentFrames(10, 4), (std::vector<int>{ 0, 4, 8 }));
	EXPECT_EQ(sentFrames(3, 1), (std::vector<int>{ 0, 1, 2 }));
	EXPECT_TRUE(sentFrames(0, 2).empty());

	/* Decoded k covers source k*d .. k*d + d - 1. */
	EXPECT_EQ(heldFrames(10, 4, 3), (std::vector<int>{ 0, 0, 0, 0, 1, 1, 1, 1, 2, 2 }));
	/* A decoder that lost its last frame: the previous one stays on screen. */
	EXPECT_EQ(heldFrames(6, 2, 2), (std::vector<int>{ 0, 0, 1, 1, 1, 1 }));
	EXPECT_TRUE(heldFrames(6, 2, 0).empty());
}

TEST(CodecCompare, Kbps)
{
	/* 1500 bytes over 60 frames at 30 fps = 12000 bits / 2 s = 6 kbit/s. */
	EXPECT_DOUBLE_EQ(kbps(1500, 60 / 30.0), 6.0);
	EXPECT_DOUBLE_EQ(kbps(1500, 0.0), 0.0);
}

TEST(CodecCompare, FrameRateIsExact)
{
	EXPECT_EQ(frameRate(30.0, 1), "30");
	EXPECT_EQ(frameRate(30.0, 4), "15/2");
	EXPECT_EQ(frameRate(25.0, 2), "25/2");
	EXPECT_EQ(frameRate(29.97, 1), "2997/100");
}

TEST(CodecCompare, EncodeArgumentsForX264)
{
	const auto a = encodeArguments({ "libx264", 4, 2 }, 512, 480, 30.0, 6.0, 30, "/w/x.h264");
	EXPECT_EQ(a.front(), "ffmpeg");
	EXPECT_EQ(a.back(), "/w/x.h264");
	EXPECT_TRUE(hasPair(a, "-s", "512x480"));
	EXPECT_TRUE(hasPair(a, "-r", "15"));
	EXPECT_TRUE(hasPair(a, "-vf", "scale=128:120:flags=bicubic"));
	EXPECT_TRUE(hasPair(a, "-b:v", "6000"));
	EXPECT_TRUE(hasPair(a, "-maxrate", "6000"));
	EXPECT_TRUE(hasPair(a, "-bufsize", "12000"));
	EXPECT_TRUE(hasPair(a, "-qmax", "51"));
	EXPECT_TRUE(hasPair(a, "-tune", "zerolatency"));
	EXPECT_TRUE(hasPair(a, "-g", "600"));
	EXPECT_TRUE(hasPair(a, "-f", "h264"));
	EXPECT_TRUE(hasPair(a, "-i", "pipe:0"));
}

TEST(CodecCompare, EncodeArgumentsForSvtAv1)
{
	/* Full size: no scaler; a long clip keeps one keyframe. */
	const auto a = encodeArguments({ "libsvtav1", 1, 1 }, 512, 512, 25.0, 4.5, 1008, "o.obu");
	EXPECT_FALSE(has(a, "-vf"));
	EXPECT_TRUE(hasPair(a, "-b:v", "4500"));
	EXPECT_TRUE(hasPair(a, "-g", "1009"));
	EXPECT_TRUE(hasPair(a, "-svtav1-params", "pred-struct=1:rc=2"));
	EXPECT_TRUE(hasPair(a, "-f", "obu"));
}

TEST(CodecCompare, EncodeArgumentsForAomTwoPass)
{
	const tools::CodecVariant v{ "libaom-av1", 2, 2, 2 };
	const auto first = encodeArguments(v, 512, 512, 30.0, 8.0, 150, "/w/a.obu", 1, "/w/a.pass");
	EXPECT_TRUE(hasPair(first, "-pass", "1"));
	EXPECT_TRUE(hasPair(first, "-passlogfile", "/w/a.pass"));
	EXPECT_TRUE(hasPair(first, "-usage", "good"));
	EXPECT_TRUE(hasPair(first, "-f", "null"));
	EXPECT_FALSE(has(first, "/w/a.obu"));
	const auto second = encodeArguments(v, 512, 512, 30.0, 8.0, 150, "/w/a.obu", 2, "/w/a.pass");
	EXPECT_TRUE(hasPair(second, "-pass", "2"));
	EXPECT_TRUE(hasPair(second, "-b:v", "8000"));
	EXPECT_TRUE(hasPair(second, "-vf", "scale=256:256:flags=bicubic"));
	EXPECT_TRUE(hasPair(second, "-f", "obu"));
	EXPECT_EQ(second.back(), "/w/a.obu");
	/* One pass stays the real-time configuration. */
	const auto rt = encodeArguments({ "libaom-av1", 1, 1 }, 512, 512, 30.0, 8.0, 150, "/w/b.obu");
	EXPECT_TRUE(hasPair(rt, "-usage", "realtime"));
	EXPECT_FALSE(has(rt, "-pass"));
}

TEST(CodecCompare, DecodeArguments)
{
	const auto a = decodeArguments("libaom-av1", "in.obu");
	EXPECT_TRUE(hasPair(a, "-f", "obu"));
	EXPECT_TRUE(hasPair(a, "-i", "in.obu"));
	EXPECT_TRUE(hasPair(a, "-pix_fmt", "bgr24"));
	EXPECT_EQ(a.back(), "pipe:1");
	EXPECT_EQ(bitstreamFormat("libx264"), "h264");
	EXPECT_EQ(bitstreamFormat("mpeg4"), "");
}

TEST(CodecCompare, MetricsMeanSkipsNan)
{
	MetricsMean m;
	common::FrameMetrics a{};
	a.psnrYDb = 30.0;
	a.psnrFaceYDb = 20.0;
	common::FrameMetrics b = a;
	b.psnrYDb = 32.0;
	b.psnrFaceYDb = std::nan("");
	m.add(a);
	m.add(b);
	EXPECT_EQ(m.count(), 2);
	EXPECT_DOUBLE_EQ(m.mean().psnrYDb, 31.0);
	EXPECT_DOUBLE_EQ(m.mean().psnrFaceYDb, 20.0);
	EXPECT_TRUE(std::isnan(MetricsMean().mean().ssim));
}

TEST(CodecCompare, BadInputIsAnErrorPerVariant)
{
	const std::vector<tools::CodecVariant> v = { { "libx264", 1, 1 }, { "nosuchcodec", 1, 1 } };
	const auto r = tools::compareCodecs({}, 30.0, 6.0, {}, v, "/tmp/unused");
	ASSERT_EQ(r.size(), 2u);
	EXPECT_FALSE(r[0].ok);
	EXPECT_FALSE(r[0].error.empty());

	std::vector<cv::Mat> frames(2, cv::Mat(16, 16, CV_8UC3, cv::Scalar(1, 2, 3)));
	const auto r2 = tools::compareCodecs(frames, 30.0, 6.0, { cv::Rect(), cv::Rect() },
					     { { "nosuchcodec", 1, 1 } }, ::testing::TempDir());
	ASSERT_EQ(r2.size(), 1u);
	EXPECT_FALSE(r2[0].ok);
	EXPECT_NE(r2[0].error.find("nosuchcodec"), std::string::npos);
}
