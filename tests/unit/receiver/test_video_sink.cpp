/* SPDX-License-Identifier: MIT */
/* VideoSink: ffmpeg writes a decodable file; ffmpeg's failure is reported, not hidden; a size change starts out.N.mp4. */
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/receiver/video_sink.h"
#include "file_fingerprint.h"

using namespace facewire::receiver;
using facewire::receiver::test_support::FileFingerprint;
using facewire::receiver::test_support::fingerprint;

namespace {

bool haveFfmpeg()
{
	return std::system("ffmpeg -version > /dev/null 2>&1") == 0;
}

std::string run(const std::string &cmd)
{
	std::string out;
	FILE *p = popen(cmd.c_str(), "r");
	char buf[512];
	std::size_t n;
	while (p && (n = fread(buf, 1, sizeof(buf), p)) > 0)
		out.append(buf, n);
	if (p)
		pclose(p);
	return out;
}

/* codec, width, height, frames as ffprobe counts them. */
std::string probe(const std::string &path)
{
	return run("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
		   "stream=codec_name,width,height,nb_read_frames -of csv=p=0 '" + path + "'");
}

std::filesystem::path freshDir(const std::string &name)
{
	const auto dir = std::filesystem::temp_directory_path() /
			 ("facewire_video_" + std::to_string(getpid())) / name;
	std::filesystem::remove_all(dir);
	std::filesystem::create_directories(dir);
	return dir;
}

bool writeFrames(VideoSink &sink, cv::Size size, int from, int count)
{
	for (int k = from; k < from + count; ++k)
		if (!sink.write(cv::Mat(size, CV_8UC3, cv::Scalar(10 * (k % 20), 100, 50)), k))
			return false;
	return true;
}

} /* namespace */

TEST(VideoSink, EncoderFollowsTheExtension)
{
	EXPECT_TRUE(VideoSink::encoderArgs("a.mp4"));
	EXPECT_TRUE(VideoSink::encoderArgs("dir.x/a.MKV"));
	EXPECT_EQ((*VideoSink::encoderArgs("a.mkv"))[1], "libx264");
	EXPECT_EQ((*VideoSink::encoderArgs("a.webm"))[1], "libvpx-vp9");
	EXPECT_FALSE(VideoSink::encoderArgs("a.txt"));
	EXPECT_FALSE(VideoSink::encoderArgs("dir.mp4/noext"));
}

TEST(VideoSink, WritesAnMp4WithEveryFrame)
{
	if (!haveFfmpeg())
		GTEST_SKIP() << "ffmpeg not installed";
	const auto path = std::filesystem::temp_directory_path() / ("facewire_video_" + std::to_string(getpid()) + ".mp4");
	const cv::Size size(63, 47); /* odd: ffmpeg pads */
	VideoSink sink(path.string());
	ASSERT_EQ(sink.open(size, 25), "");
	for (int k = 0; k < 12; ++k) {
		cv::Mat f(size, CV_8UC3, cv::Scalar(10 * k, 100, 200 - 10 * k));
		ASSERT_TRUE(sink.write(f, k));
	}
	sink.close();
	EXPECT_EQ(sink.error(), "");
	const std::string probe = run("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
				      "stream=codec_name,nb_read_frames -of csv=p=0 '" + path.string() + "'");
	EXPECT_EQ(probe, "h264,12\n");
	std::filesystem::remove(path);
}

TEST(VideoSink, FfmpegFailureIsReported)
{
	if (!haveFfmpeg())
		GTEST_SKIP() << "ffmpeg not installed";
	VideoSink sink("/nonexistent-dir-facewire/out.mp4");
	ASSERT_EQ(sink.open({ 32, 32 }, 25), "");
	const cv::Mat f(32, 32, CV_8UC3, cv::Scalar(1, 2, 3));
	/* ffmpeg fails to open its output and exits; writes start failing (EPIPE) at some point, never SIGPIPE. */
	bool anyFailed = false;
	for (int k = 0; k < 200 && !anyFailed; ++k) {
		anyFailed = !sink.write(f, k);
		if (!anyFailed)
			usleep(2000);
	}
	sink.close();
	EXPECT_NE(sink.error(), "");
	EXPECT_NE(sink.error().find("ffmpeg"), std::string::npos) << sink.error();
}

TEST(VideoSink, SizeChangeFinishesTheFileAndStartsANumberedOne)
{
	if (!haveFfmpeg())
		GTEST_SKIP() << "ffmpeg not installed";
	const auto dir = freshDir("reopen");
	const std::string path = (dir / "out.mp4").string();
	VideoSink sink(path);
	ASSERT_EQ(sink.open({ 64, 48 }, 25), "");
	ASSERT_TRUE(writeFrames(sink, { 64, 48 }, 0, 6));
	/* Same size and rate: the same ffmpeg and file go on. */
	ASSERT_EQ(sink.open({ 64, 48 }, 25), "");
	EXPECT_EQ(sink.currentPath(), path);
	ASSERT_TRUE(writeFrames(sink, { 64, 48 }, 6, 4));

	ASSERT_EQ(sink.open({ 48, 64 }, 25), "");
	EXPECT_EQ(sink.error(), "") << "the first ffmpeg finished cleanly";
	EXPECT_EQ(sink.currentPath(), (dir / "out.1.mp4").string());
	/* The first file is complete now; nothing after this may touch it. */
	const FileFingerprint first = fingerprint(path);
	ASSERT_TRUE(first.exists);
	EXPECT_EQ(probe(path), "h264,64,48,10\n");
	EXPECT_FALSE(sink.write(cv::Mat(48, 64, CV_8UC3), 10)) << "the old size is not taken any more";
	ASSERT_TRUE(writeFrames(sink, { 48, 64 }, 11, 5));
	/* A rate change alone: a file of its own too. */
	ASSERT_EQ(sink.open({ 48, 64 }, 30), "");
	EXPECT_EQ(sink.currentPath(), (dir / "out.2.mp4").string());
	ASSERT_TRUE(writeFrames(sink, { 48, 64 }, 16, 3));
	sink.close();
	EXPECT_EQ(sink.error(), "");

	EXPECT_EQ(fingerprint(path), first);
	EXPECT_EQ(probe((dir / "out.1.mp4").string()), "h264,48,64,5\n");
	EXPECT_EQ(probe((dir / "out.2.mp4").string()), "h264,48,64,3\n");
	std::filesystem::remove_all(dir);
}

TEST(VideoSink, AnExistingNumberedFileIsNeverOverwritten)
{
	if (!haveFfmpeg())
		GTEST_SKIP() << "ffmpeg not installed";
	const auto dir = freshDir("existing");
	const std::string path = (dir / "out.mkv").string();
	std::ofstream(dir / "out.1.mkv") << "an earlier recording";
	const FileFingerprint theirs = fingerprint((dir / "out.1.mkv").string());

	VideoSink sink(path);
	ASSERT_EQ(sink.open({ 32, 32 }, 25), "");
	ASSERT_TRUE(writeFrames(sink, { 32, 32 }, 0, 3));
	ASSERT_EQ(sink.open({ 64, 32 }, 25), "");
	EXPECT_EQ(sink.currentPath(), (dir / "out.2.mkv").string());
	ASSERT_TRUE(writeFrames(sink, { 64, 32 }, 3, 3));
	sink.close();
	EXPECT_EQ(fingerprint((dir / "out.1.mkv").string()), theirs);
	EXPECT_EQ(probe((dir / "out.2.mkv").string()), "h264,64,32,3\n");

	/* Even an open() after close() does not overwrite what this sink recorded. */
	const FileFingerprint ours = fingerprint(path);
	ASSERT_EQ(sink.open({ 32, 32 }, 25), "");
	EXPECT_EQ(sink.currentPath(), (dir / "out.3.mkv").string());
	sink.close();
	EXPECT_EQ(fingerprint(path), ours);
	std::filesystem::remove_all(dir);
}
