/* SPDX-License-Identifier: MIT */
/* Tests of the file frame sources: clips, image sequences, single images, and bad input. */
#include "facewire/sender/file_frame_source.h"

#include <fstream>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "test_helpers.h"

namespace facewire::sender {
namespace {

using test::TempDir;

/* A frame whose content encodes its number, to check order. */
cv::Mat numberedFrame(int i, cv::Size size = { 64, 48 })
{
	cv::Mat m(size, CV_8UC3, cv::Scalar(10 * i, 255 - 10 * i, 7 * i));
	return m;
}

std::vector<Frame> readAll(FrameSource &src, ReadStatus &last, int limit = 100000)
{
	std::vector<Frame> frames;
	for (int i = 0; i < limit; ++i) {
		Frame f;
		last = src.read(f);
		if (last != ReadStatus::Ok)
			break;
		frames.push_back(std::move(f));
	}
	return frames;
}

TEST(FileFrameSource, ReadsWholeClip)
{
	const auto clip = test::sharedClip("talk_d0.mp4");
	if (!std::filesystem::exists(clip))
		GTEST_SKIP() << "no shared clip " << clip;

	auto src = openFileSource(clip.string());
	ASSERT_TRUE(src.ok()) << src.error();
	EXPECT_EQ((*src)->size(), cv::Size(512, 512));
	EXPECT_NEAR((*src)->fps(), 25.0, 1e-6);
	EXPECT_EQ((*src)->frameCountHint(), 78);
	EXPECT_NE((*src)->describe().find("talk_d0.mp4"), std::string::npos);

	ReadStatus last;
	const auto frames = readAll(**src, last);
	EXPECT_EQ(last, ReadStatus::End) << (*src)->lastError();
	ASSERT_EQ(frames.size(), 78u);
	for (std::size_t i = 0; i < frames.size(); ++i) {
		ASSERT_EQ(frames[i].bgr.type(), CV_8UC3);
		ASSERT_EQ(frames[i].bgr.size(), cv::Size(512, 512));
		ASSERT_EQ(frames[i].index, static_cast<int64_t>(i));
		ASSERT_NEAR(frames[i].timestampSec, i / 25.0, 1e-9);
	}
	/* A talking head moves: consecutive frames differ, the first and last more. */
	EXPECT_GT(cv::norm(frames.front().bgr, frames.back().bgr, cv::NORM_L1), 0.0);

	Frame extra;
	EXPECT_EQ((*src)->read(extra), ReadStatus::End);
}

TEST(FileFrameSource, ClipFpsOverride)
{
	const auto clip = test::sharedClip("talk_d3.mp4");
	if (!std::filesystem::exists(clip))
		GTEST_SKIP() << "no shared clip " << clip;
	auto src = openFileSource(clip.string(), 10.0);
	ASSERT_TRUE(src.ok()) << src.error();
	EXPECT_NEAR((*src)->fps(), 10.0, 1e-9);
	Frame f;
	ASSERT_EQ((*src)->read(f), ReadStatus::Ok);
	ASSERT_EQ((*src)->read(f), ReadStatus::Ok);
	EXPECT_NEAR(f.timestampSec, 0.1, 1e-9);
}

TEST(FileFrameSource, PrintfPatternSequence)
{
	TempDir dir;
	for (int i = 1; i <= 5; ++i)
		ASSERT_TRUE(cv::imwrite(dir.file(cv::format("%05d.png", i)), numberedFrame(i)));
	/* A gap ends the sequence: index 7 is not part of it. */
	ASSERT_TRUE(cv::imwrite(dir.file("00007.png"), numberedFrame(7)));

	auto src = openFileSource(dir.file("%05d.png"));
	ASSERT_TRUE(src.ok()) << src.error();
	EXPECT_EQ((*src)->frameCountHint(), 5);
	EXPECT_NEAR((*src)->fps(), kDefaultImageSequenceFps, 1e-9);
	EXPECT_EQ((*src)->size(), cv::Size(64, 48));

	ReadStatus last;
	const auto frames = readAll(**src, last);
	EXPECT_EQ(last, ReadStatus::End);
	ASSERT_EQ(frames.size(), 5u);
	for (int i = 0; i < 5; ++i) {
		EXPECT_EQ(frames[i].index, i);
		EXPECT_NEAR(frames[i].timestampSec, i / kDefaultImageSequenceFps, 1e-9);
		EXPECT_EQ(cv::norm(frames[i].bgr, numberedFrame(i + 1), cv::NORM_INF), 0.0) << i;
	}
}

TEST(FileFrameSource, DirectorySortedByName)
{
	TempDir dir;
	/* Written out of order, with a non-image file that must be skipped. */
	ASSERT_TRUE(cv::imwrite(dir.file("b.png"), numberedFrame(2)));
	ASSERT_TRUE(cv::imwrite(dir.file("a.png"), numberedFrame(1)));
	ASSERT_TRUE(cv::imwrite(dir.file("c.bmp"), numberedFrame(3)));
	std::ofstream(dir.file("notes.txt")) << "not an image";

	auto src = openFileSource(dir.path().string(), 12.5);
	ASSERT_TRUE(src.ok()) << src.error();
	EXPECT_NEAR((*src)->fps(), 12.5, 1e-9);
	ReadStatus last;
	const auto frames = readAll(**src, last);
	EXPECT_EQ(last, ReadStatus::End);
	ASSERT_EQ(frames.size(), 3u);
	for (int i = 0; i < 3; ++i)
		EXPECT_EQ(cv::norm(frames[i].bgr, numberedFrame(i + 1), cv::NORM_INF), 0.0) << i;
	EXPECT_NEAR(frames[2].timestampSec, 2 / 12.5, 1e-9);
}

TEST(FileFrameSource, SingleImageAndGreyToBgr)
{
	TempDir dir;
	cv::Mat grey(30, 40, CV_8UC1, cv::Scalar(77));
	ASSERT_TRUE(cv::imwrite(dir.file("one.png"), grey));
	auto src = openFileSource(dir.file("one.png"));
	ASSERT_TRUE(src.ok()) << src.error();
	EXPECT_EQ((*src)->frameCountHint(), 1);
	Frame f;
	ASSERT_EQ((*src)->read(f), ReadStatus::Ok);
	EXPECT_EQ(f.bgr.type(), CV_8UC3);
	EXPECT_EQ(f.bgr.size(), cv::Size(40, 30));
	EXPECT_EQ(f.bgr.at<cv::Vec3b>(5, 5), cv::Vec3b(77, 77, 77));
	EXPECT_EQ((*src)->read(f), ReadStatus::End);
}

TEST(FileFrameSource, MissingPath)
{
	auto src = openFileSource("/nonexistent/facewire/clip.mp4");
	ASSERT_FALSE(src.ok());
	EXPECT_NE(src.error().find("no such file"), std::string::npos) << src.error();

	auto pattern = openFileSource("/nonexistent/facewire/%04d.png");
	ASSERT_FALSE(pattern.ok());
	EXPECT_FALSE(pattern.error().empty());
}

TEST(FileFrameSource, EmptyDirectoryAndBadPattern)
{
	TempDir dir;
	auto src = openFileSource(dir.path().string());
	ASSERT_FALSE(src.ok());
	EXPECT_NE(src.error().find("no image"), std::string::npos) << src.error();

	auto bad = openFileSource(dir.file("%s.png"));
	ASSERT_FALSE(bad.ok());
	EXPECT_FALSE(bad.error().empty());
}

TEST(FileFrameSource, GarbageIsNotAVideo)
{
	TempDir dir;
	{
		std::ofstream out(dir.file("garbage.mp4"), std::ios::binary);
		std::mt19937 rng(1);
		for (int i = 0; i < 100000; ++i)
			out.put(static_cast<char>(rng()));
	}
	auto src = openFileSource(dir.file("garbage.mp4"));
	ASSERT_FALSE(src.ok());
	EXPECT_NE(src.error().find("not a video"), std::string::npos) << src.error();

	/* Garbage with an image extension fails at open too, with a message. */
	std::filesystem::copy_file(dir.file("garbage.mp4"), dir.file("garbage.png"));
	auto img = openFileSource(dir.file("garbage.png"));
	ASSERT_FALSE(img.ok());
	EXPECT_NE(img.error().find("cannot decode"), std::string::npos) << img.error();
}

TEST(FileFrameSource, CorruptImageMidSequenceIsAnError)
{
	TempDir dir;
	ASSERT_TRUE(cv::imwrite(dir.file("0.png"), numberedFrame(0)));
	std::ofstream(dir.file("1.png")) << "truncated";
	ASSERT_TRUE(cv::imwrite(dir.file("2.png"), numberedFrame(2, { 32, 32 })));
	auto src = openFileSource(dir.file("%d.png"));
	ASSERT_TRUE(src.ok()) << src.error();
	Frame f;
	EXPECT_EQ((*src)->read(f), ReadStatus::Ok);
	EXPECT_EQ((*src)->read(f), ReadStatus::Error);
	EXPECT_NE((*src)->lastError().find("1.png"), std::string::npos) << (*src)->lastError();
	/* The error sticks. */
	EXPECT_EQ((*src)->read(f), ReadStatus::Error);
}

TEST(FileFrameSource, SizeChangeMidSequenceIsAnError)
{
	TempDir dir;
	ASSERT_TRUE(cv::imwrite(dir.file("0.png"), numberedFrame(0)));
	ASSERT_TRUE(cv::imwrite(dir.file("1.png"), numberedFrame(1, { 32, 32 })));
	auto src = openFileSource(dir.file("%d.png"));
	ASSERT_TRUE(src.ok()) << src.error();
	Frame f;
	EXPECT_EQ((*src)->read(f), ReadStatus::Ok);
	EXPECT_EQ((*src)->read(f), ReadStatus::Error);
	EXPECT_NE((*src)->lastError().find("32x32"), std::string::npos) << (*src)->lastError();
}

TEST(FileFrameSource, TruncatedClip)
{
	const auto clip = test::sharedClip("talk_d3.mp4");
	if (!std::filesystem::exists(clip))
		GTEST_SKIP() << "no shared clip " << clip;

	TempDir dir;
	const std::string cut = dir.file("cut.mp4");
	{
		std::ifstream in(clip, std::ios::binary);
		std::vector<char> bytes(std::filesystem::file_size(clip) / 2);
		in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
		std::ofstream(cut, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
	}

	auto src = openFileSource(cut);
	if (!src.ok()) {
		/* An mp4 with its index at the end cannot even be opened. */
		EXPECT_FALSE(src.error().empty());
		return;
	}
	ReadStatus last;
	const auto frames = readAll(**src, last);
	EXPECT_NE(last, ReadStatus::Ok);
	EXPECT_LT(frames.size(), 448u);
	if (last == ReadStatus::Error) {
		EXPECT_FALSE((*src)->lastError().empty());
	}
}

} /* namespace */
} /* namespace facewire::sender */

namespace facewire::sender {
namespace {

/* A clip whose container declares its length up front, cut in the middle of its frames. */
TEST(FileFrameSource, ClipCutMidStreamIsAnError)
{
	test::TempDir dir;
	const std::string whole = dir.file("whole.avi");
	{
		cv::VideoWriter writer(whole, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 20.0,
				       cv::Size(64, 48));
		if (!writer.isOpened())
			GTEST_SKIP() << "no MJPG/AVI writer in this OpenCV";
		for (int i = 0; i < 60; ++i)
			writer.write(numberedFrame(i % 20));
	}
	{
		auto src = openFileSource(whole);
		ASSERT_TRUE(src.ok()) << src.error();
		ASSERT_EQ((*src)->frameCountHint(), 60);
		ReadStatus last;
		EXPECT_EQ(readAll(**src, last).size(), 60u);
		EXPECT_EQ(last, ReadStatus::End) << (*src)->lastError();
	}

	const std::string cut = dir.file("cut.avi");
	std::filesystem::copy_file(whole, cut);
	std::filesystem::resize_file(cut, std::filesystem::file_size(whole) / 2);
	auto src = openFileSource(cut);
	ASSERT_TRUE(src.ok()) << src.error();
	ReadStatus last;
	const auto frames = readAll(**src, last);
	EXPECT_LT(frames.size(), 40u);
	EXPECT_EQ(last, ReadStatus::Error);
	EXPECT_NE((*src)->lastError().find("truncated"), std::string::npos) << (*src)->lastError();
}

} /* namespace */
} /* namespace facewire::sender */
