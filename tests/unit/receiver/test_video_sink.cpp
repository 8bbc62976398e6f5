/* SPDX-License-Identifier: MIT */
/* VideoSink: ffmpeg writes a decodable file; ffmpeg's failure is reported, not hidden. */
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/receiver/video_sink.h"

using namespace facewire::receiver;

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
