/* SPDX-License-Identifier: MIT */
/* Y4mSink: exact header, frame layout, SIGPIPE safety, and a round trip through ffmpeg. */
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <csignal>

#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/receiver/y4m_sink.h"

using namespace facewire::receiver;

namespace {

/* A smooth moving pattern: gradients and a soft disc, as smooth as a reconstructed face (no 1-pixel chroma detail, which 4:2:0 cannot keep). */
cv::Mat pattern(cv::Size size, int k)
{
	cv::Mat m(size, CV_8UC3);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(x * 200 / size.width + k),
							  static_cast<uchar>(y * 120 / size.height + 2 * k),
							  static_cast<uchar>(128 + 60 * std::sin((x + y + k) * 0.05)));
	cv::circle(m, { size.width / 2 + k, size.height / 2 }, size.width / 5, { 40, 90, 200 }, cv::FILLED, cv::LINE_AA);
	cv::GaussianBlur(m, m, { 0, 0 }, 3);
	return m;
}

std::string readFile(const std::string &path)
{
	std::ifstream f(path, std::ios::binary);
	return { std::istreambuf_iterator<char>(f), {} };
}

std::string run(const std::string &cmd)
{
	std::string out;
	FILE *p = popen(cmd.c_str(), "r");
	if (!p)
		return out;
	char buf[4096];
	std::size_t n;
	while ((n = fread(buf, 1, sizeof(buf), p)) > 0)
		out.append(buf, n);
	pclose(p);
	return out;
}

std::string tempPath(const std::string &name)
{
	const auto dir = std::filesystem::temp_directory_path() / ("facewire_y4m_" + std::to_string(getpid()));
	std::filesystem::create_directories(dir);
	return (dir / name).string();
}

} /* namespace */

TEST(Y4mSink, FpsFractions)
{
	EXPECT_EQ(Y4mSink::fpsFraction(25), std::make_pair(25, 1));
	EXPECT_EQ(Y4mSink::fpsFraction(30), std::make_pair(30, 1));
	EXPECT_EQ(Y4mSink::fpsFraction(29.97), std::make_pair(30000, 1001));
	EXPECT_EQ(Y4mSink::fpsFraction(30000.0 / 1001), std::make_pair(30000, 1001));
	EXPECT_EQ(Y4mSink::fpsFraction(12.5), std::make_pair(25, 2));
	EXPECT_EQ(Y4mSink::fpsFraction(0), std::make_pair(25, 1));
}

TEST(Y4mSink, HeaderBytesAndFrameLayout)
{
	const std::string path = tempPath("layout.y4m");
	Y4mSink sink(path);
	const cv::Size size(64, 48);
	ASSERT_EQ(sink.open(size, 25), "");
	for (int k = 0; k < 3; ++k)
		ASSERT_TRUE(sink.write(pattern(size, k), k));
	EXPECT_FALSE(sink.write(pattern(size, 3), 2)) << "frame numbers must increase";
	EXPECT_FALSE(sink.write(pattern({ 32, 32 }, 4), 4)) << "wrong size";
	sink.close();
	sink.close();

	const std::string data = readFile(path);
	const std::string header = "YUV4MPEG2 W64 H48 F25:1 Ip A1:1 C420jpeg XCOLORRANGE=LIMITED\n";
	ASSERT_GE(data.size(), header.size());
	EXPECT_EQ(data.substr(0, header.size()), header);
	const std::size_t frameBytes = 6 + 64 * 48 * 3 / 2;
	ASSERT_EQ(data.size(), header.size() + 3 * frameBytes);
	for (int k = 0; k < 3; ++k) {
		const std::size_t at = header.size() + k * frameBytes;
		EXPECT_EQ(data.substr(at, 6), "FRAME\n");
		cv::Mat expect;
		cv::cvtColor(pattern(size, k), expect, cv::COLOR_BGR2YUV_I420);
		EXPECT_EQ(0, std::memcmp(data.data() + at + 6, expect.data, frameBytes - 6)) << "frame " << k;
	}
}

TEST(Y4mSink, OddSizeIsPaddedToEven)
{
	const std::string path = tempPath("odd.y4m");
	Y4mSink sink(path);
	ASSERT_EQ(sink.open({ 33, 21 }, 30), "");
	ASSERT_TRUE(sink.write(pattern({ 33, 21 }, 0), 0));
	sink.close();
	const std::string data = readFile(path);
	const std::string header = "YUV4MPEG2 W34 H22 F30:1 Ip A1:1 C420jpeg XCOLORRANGE=LIMITED\n";
	EXPECT_EQ(data.substr(0, header.size()), header);
	EXPECT_EQ(data.size(), header.size() + 6 + 34 * 22 * 3 / 2);
}

TEST(Y4mSink, ClosedPipeFailsWriteInsteadOfKillingTheProcess)
{
	int fds[2];
	ASSERT_EQ(pipe(fds), 0);
	::close(fds[0]);
	auto sink = Y4mSink::forDescriptor(fds[1], "pipe");
	/* The header write already hits the closed pipe: open reports it, and we are still alive. */
	EXPECT_NE(sink->open({ 16, 16 }, 25), "");
	EXPECT_FALSE(sink->write(pattern({ 16, 16 }, 0), 0));
	sink->close();
	::close(fds[1]);

	/* A reader that leaves mid-stream. */
	ASSERT_EQ(pipe(fds), 0);
	auto sink2 = Y4mSink::forDescriptor(fds[1], "pipe");
	ASSERT_EQ(sink2->open({ 16, 16 }, 25), "");
	EXPECT_TRUE(sink2->write(pattern({ 16, 16 }, 0), 0));
	::close(fds[0]);
	EXPECT_FALSE(sink2->write(pattern({ 16, 16 }, 1), 1));
	::close(fds[1]);
}

TEST(Y4mSink, RoundTripThroughFfmpegAbove40dB)
{
	if (std::system("ffmpeg -version > /dev/null 2>&1") != 0)
		GTEST_SKIP() << "ffmpeg not installed";
	const std::string path = tempPath("rt.y4m");
	const cv::Size size(192, 160);
	const int n = 7;
	std::vector<cv::Mat> written;
	{
		Y4mSink sink(path);
		ASSERT_EQ(sink.open(size, 29.97), "");
		for (int k = 0; k < n; ++k) {
			written.push_back(pattern(size, k));
			ASSERT_TRUE(sink.write(written.back(), 10 + 2 * k));
		}
	}
	const std::string probe = run("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
				      "stream=nb_read_frames,width,height,r_frame_rate -of csv=p=0 '" + path + "'");
	EXPECT_EQ(probe, "192,160,30000/1001,7\n");

	const std::string raw = tempPath("rt.bgr");
	ASSERT_EQ(std::system(("ffmpeg -v error -y -i '" + path + "' -f rawvideo -pix_fmt bgr24 '" + raw + "'").c_str()), 0);
	const std::string data = readFile(raw);
	const std::size_t frameBytes = static_cast<std::size_t>(size.area()) * 3;
	ASSERT_EQ(data.size(), n * frameBytes);
	double minPsnr = 1e9;
	for (int k = 0; k < n; ++k) {
		const cv::Mat decoded(size, CV_8UC3, const_cast<char *>(data.data() + k * frameBytes));
		const double psnr = cv::PSNR(decoded, written[k]);
		EXPECT_GT(psnr, 40.0) << "frame " << k;
		minPsnr = std::min(minPsnr, psnr);
	}
	RecordProperty("min_psnr_db", std::to_string(minPsnr));
	printf("y4m -> ffmpeg -> bgr24: min PSNR %.2f dB over %d frames\n", minPsnr, n);
	std::filesystem::remove(path);
	std::filesystem::remove(raw);
}

TEST(Y4mSink, StdoutToAClosedPipeDoesNotKillTheProcess)
{
	/* In a child, stdout is a pipe whose reader is gone, and SIGPIPE has its default (fatal) action. */
	int fds[2];
	ASSERT_EQ(pipe(fds), 0);
	const pid_t pid = fork();
	ASSERT_GE(pid, 0);
	if (pid == 0) {
		signal(SIGPIPE, SIG_DFL);
		dup2(fds[1], STDOUT_FILENO);
		::close(fds[0]);
		::close(fds[1]);
		Y4mSink sink("-");
		const bool opened = sink.open({ 16, 16 }, 25).empty();
		const bool wrote = sink.write(cv::Mat(16, 16, CV_8UC3, cv::Scalar(1, 2, 3)), 0);
		sink.close();
		_exit(opened || wrote ? 1 : 42);
	}
	::close(fds[0]);
	::close(fds[1]);
	int status = 0;
	ASSERT_EQ(waitpid(pid, &status, 0), pid);
	ASSERT_FALSE(WIFSIGNALED(status)) << "killed by signal " << WTERMSIG(status);
	EXPECT_EQ(WEXITSTATUS(status), 42);
}
