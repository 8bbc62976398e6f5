/* SPDX-License-Identifier: MIT */
/* Y4mSink: exact header, frame layout, SIGPIPE safety, a round trip through ffmpeg, re-opens that lose nothing. */
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include <csignal>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/receiver/y4m_sink.h"
#include "file_fingerprint.h"

using namespace facewire::receiver;
using facewire::receiver::test_support::FileFingerprint;
using facewire::receiver::test_support::fingerprint;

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

/* An empty directory of its own per test, so numbered files from another test cannot interfere. */
std::filesystem::path freshDir(const std::string &name)
{
	const auto dir = std::filesystem::temp_directory_path() /
			 ("facewire_y4m_" + std::to_string(getpid())) / name;
	std::filesystem::remove_all(dir);
	std::filesystem::create_directories(dir);
	return dir;
}

/* A y4m stream parsed strictly: one header, then whole FRAME\n + I420 records and nothing else. */
struct Y4mInfo {
	bool valid = false;
	int width = 0, height = 0;
	std::string rate;
	int frames = 0;
	std::size_t firstFrameAt = 0;
};

Y4mInfo parseY4m(const std::string &data)
{
	Y4mInfo info;
	const auto eol = data.find('\n');
	if (data.rfind("YUV4MPEG2 ", 0) != 0 || eol == std::string::npos)
		return info;
	std::istringstream header(data.substr(10, eol - 10));
	std::string token;
	while (header >> token) {
		if (token[0] == 'W')
			info.width = std::stoi(token.substr(1));
		else if (token[0] == 'H')
			info.height = std::stoi(token.substr(1));
		else if (token[0] == 'F')
			info.rate = token.substr(1);
	}
	if (info.width <= 0 || info.height <= 0)
		return info;
	const std::size_t frameBytes = static_cast<std::size_t>(info.width) * info.height * 3 / 2;
	std::size_t at = eol + 1;
	info.firstFrameAt = at;
	while (at < data.size()) {
		if (data.compare(at, 6, "FRAME\n") != 0 || data.size() - at - 6 < frameBytes)
			return info;
		at += 6 + frameBytes;
		++info.frames;
	}
	info.valid = true;
	return info;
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
	/* The reader is gone before the child exists: closed after fork(), the child could write first. */
	::close(fds[0]);
	const pid_t pid = fork();
	ASSERT_GE(pid, 0);
	if (pid == 0) {
		signal(SIGPIPE, SIG_DFL);
		dup2(fds[1], STDOUT_FILENO);
		::close(fds[1]);
		Y4mSink sink("-");
		const bool opened = sink.open({ 16, 16 }, 25).empty();
		const bool wrote = sink.write(cv::Mat(16, 16, CV_8UC3, cv::Scalar(1, 2, 3)), 0);
		sink.close();
		_exit(opened || wrote ? 1 : 42);
	}
	::close(fds[1]);
	int status = 0;
	ASSERT_EQ(waitpid(pid, &status, 0), pid);
	ASSERT_FALSE(WIFSIGNALED(status)) << "killed by signal " << WTERMSIG(status);
	EXPECT_EQ(WEXITSTATUS(status), 42);
}

TEST(Y4mSink, SizeChangeStartsANumberedFileAndLeavesTheFirstIntact)
{
	const auto dir = freshDir("reopen");
	const std::string path = (dir / "rec.y4m").string();
	Y4mSink sink(path);
	ASSERT_EQ(sink.open({ 64, 48 }, 25), "");
	for (int k = 0; k < 4; ++k)
		ASSERT_TRUE(sink.write(pattern({ 64, 48 }, k), k));
	/* The same size and rate again (a SESSION repeat, a restart of the same sender): the same file goes on. */
	ASSERT_EQ(sink.open({ 64, 48 }, 25), "");
	EXPECT_EQ(sink.currentPath(), path);
	ASSERT_TRUE(sink.write(pattern({ 64, 48 }, 4), 4));
	const FileFingerprint first = fingerprint(path);
	const Y4mInfo firstInfo = parseY4m(readFile(path));
	ASSERT_TRUE(firstInfo.valid);
	EXPECT_EQ(firstInfo.frames, 5);

	/* A forged SESSION with another size: rec.y4m is finished as it is, rec.1.y4m takes the new size. */
	ASSERT_EQ(sink.open({ 32, 40 }, 25), "");
	EXPECT_EQ(sink.currentPath(), (dir / "rec.1.y4m").string());
	EXPECT_FALSE(sink.write(pattern({ 64, 48 }, 5), 5)) << "the old size is not taken any more";
	for (int k = 6; k < 9; ++k)
		ASSERT_TRUE(sink.write(pattern({ 32, 40 }, k), k));
	EXPECT_EQ(fingerprint(path), first) << "rec.y4m changed after the re-open";

	/* Only the rate changes: a file of its own too (the header states the rate). */
	ASSERT_EQ(sink.open({ 32, 40 }, 30), "");
	EXPECT_EQ(sink.currentPath(), (dir / "rec.2.y4m").string());
	ASSERT_TRUE(sink.write(pattern({ 32, 40 }, 9), 9));
	sink.close();

	EXPECT_EQ(fingerprint(path), first);
	const Y4mInfo second = parseY4m(readFile((dir / "rec.1.y4m").string()));
	ASSERT_TRUE(second.valid);
	EXPECT_EQ(second.width, 32);
	EXPECT_EQ(second.height, 40);
	EXPECT_EQ(second.rate, "25:1");
	EXPECT_EQ(second.frames, 3);
	const Y4mInfo third = parseY4m(readFile((dir / "rec.2.y4m").string()));
	ASSERT_TRUE(third.valid);
	EXPECT_EQ(third.rate, "30:1");
	EXPECT_EQ(third.frames, 1);
	EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 3);

	if (std::system("ffprobe -version > /dev/null 2>&1") == 0) {
		const std::string probe = run("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
					      "stream=nb_read_frames,width,height -of csv=p=0 '" + (dir / "rec.1.y4m").string() + "'");
		EXPECT_EQ(probe, "32,40,3\n");
	}
	std::filesystem::remove_all(dir);
}

TEST(Y4mSink, AnExistingNumberedFileIsNeverOverwritten)
{
	const auto dir = freshDir("existing");
	const std::string path = (dir / "rec.y4m").string();
	std::ofstream(dir / "rec.1.y4m") << "someone else's bytes";
	const FileFingerprint theirs = fingerprint((dir / "rec.1.y4m").string());

	Y4mSink sink(path);
	ASSERT_EQ(sink.open({ 16, 16 }, 25), "");
	ASSERT_TRUE(sink.write(pattern({ 16, 16 }, 0), 0));
	ASSERT_EQ(sink.open({ 32, 16 }, 25), "");
	EXPECT_EQ(sink.currentPath(), (dir / "rec.2.y4m").string());
	ASSERT_TRUE(sink.write(pattern({ 32, 16 }, 1), 1));
	sink.close();
	EXPECT_EQ(fingerprint((dir / "rec.1.y4m").string()), theirs);
	EXPECT_EQ(parseY4m(readFile((dir / "rec.2.y4m").string())).frames, 1);

	/* An open() after close() does not truncate what this sink wrote either: the next free number. */
	const FileFingerprint ours = fingerprint(path);
	ASSERT_EQ(sink.open({ 16, 16 }, 25), "");
	EXPECT_EQ(sink.currentPath(), (dir / "rec.3.y4m").string());
	sink.close();
	EXPECT_EQ(fingerprint(path), ours);
	std::filesystem::remove_all(dir);
}

TEST(Y4mSink, PathWithoutExtensionGetsTheNumberAppended)
{
	const auto dir = freshDir("noext");
	Y4mSink sink((dir / "recording").string());
	ASSERT_EQ(sink.open({ 16, 16 }, 25), "");
	ASSERT_EQ(sink.open({ 16, 32 }, 25), "");
	EXPECT_EQ(sink.currentPath(), (dir / "recording.1").string());
	Y4mSink dotted((dir / "a.b.y4m").string());
	ASSERT_EQ(dotted.open({ 16, 16 }, 25), "");
	ASSERT_EQ(dotted.open({ 16, 32 }, 25), "");
	EXPECT_EQ(dotted.currentPath(), (dir / "a.b.1.y4m").string());
	std::filesystem::remove_all(dir);
}

TEST(Y4mSink, AStreamLetterboxesLaterSizesIntoItsFirst)
{
	/* stdout itself, in a child whose stdout is a file: the real "-" path. */
	const auto dir = freshDir("stdout");
	const std::string out = (dir / "stdout.y4m").string();
	const pid_t pid = fork();
	ASSERT_GE(pid, 0);
	if (pid == 0) {
		const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
		if (fd < 0 || dup2(fd, STDOUT_FILENO) < 0)
			_exit(2);
		Y4mSink sink("-");
		bool ok = sink.open({ 64, 48 }, 25).empty();
		ok = ok && sink.write(pattern({ 64, 48 }, 0), 0) && sink.write(pattern({ 64, 48 }, 1), 1);
		/* Taller: bars left and right. */
		ok = ok && sink.open({ 32, 48 }, 25).empty();
		ok = ok && sink.write(cv::Mat(48, 32, CV_8UC3, cv::Scalar(255, 255, 255)), 2);
		ok = ok && !sink.write(pattern({ 64, 48 }, 3), 3);
		/* Another rate and an odd size: still the one stream. */
		ok = ok && sink.open({ 101, 37 }, 30).empty();
		ok = ok && sink.write(pattern({ 101, 37 }, 4), 4);
		ok = ok && sink.open({ 64, 48 }, 25).empty();
		ok = ok && sink.write(pattern({ 64, 48 }, 5), 5);
		sink.close();
		_exit(ok ? 0 : 1);
	}
	int status = 0;
	ASSERT_EQ(waitpid(pid, &status, 0), pid);
	ASSERT_TRUE(WIFEXITED(status));
	ASSERT_EQ(WEXITSTATUS(status), 0);

	const std::string data = readFile(out);
	const Y4mInfo info = parseY4m(data);
	ASSERT_TRUE(info.valid) << "not one well-formed stream";
	EXPECT_EQ(info.width, 64);
	EXPECT_EQ(info.height, 48);
	EXPECT_EQ(info.rate, "25:1");
	EXPECT_EQ(info.frames, 5);
	EXPECT_EQ(data.find("YUV4MPEG2", 1), std::string::npos) << "a second header mid-stream";

	/* Frame 2 (the third record): white 32x48 centred in 64x48, black (Y 16) bars of 16 columns. */
	const std::size_t frameBytes = 6 + 64 * 48 * 3 / 2;
	const auto *y = reinterpret_cast<const uint8_t *>(data.data() + info.firstFrameAt + 2 * frameBytes + 6);
	for (int row : { 0, 24, 47 }) {
		EXPECT_EQ(y[row * 64 + 2], 16) << "left bar, row " << row;
		EXPECT_EQ(y[row * 64 + 61], 16) << "right bar, row " << row;
		EXPECT_EQ(y[row * 64 + 32], 235) << "picture, row " << row;
	}
	/* Frame 5 is back at the stream's own size: exactly what a plain write gives. */
	cv::Mat expect;
	cv::cvtColor(pattern({ 64, 48 }, 5), expect, cv::COLOR_BGR2YUV_I420);
	EXPECT_EQ(0, std::memcmp(data.data() + info.firstFrameAt + 4 * frameBytes + 6, expect.data, frameBytes - 6));

	if (std::system("ffprobe -version > /dev/null 2>&1") == 0) {
		const std::string probe = run("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
					      "stream=nb_read_frames,width,height -of csv=p=0 '" + out + "'");
		EXPECT_EQ(probe, "64,48,5\n");
	}
	std::filesystem::remove_all(dir);
}

TEST(Y4mSink, ACallersDescriptorIsAStreamToo)
{
	int fds[2];
	ASSERT_EQ(pipe(fds), 0);
	auto sink = Y4mSink::forDescriptor(fds[1], "pipe");
	ASSERT_EQ(sink->open({ 16, 16 }, 25), "");
	ASSERT_TRUE(sink->write(pattern({ 16, 16 }, 0), 0));
	ASSERT_EQ(sink->open({ 32, 16 }, 25), "");
	ASSERT_TRUE(sink->write(pattern({ 32, 16 }, 1), 1));
	sink->close();
	::close(fds[1]);
	std::string data;
	char buf[4096];
	ssize_t n;
	while ((n = ::read(fds[0], buf, sizeof(buf))) > 0)
		data.append(buf, static_cast<std::size_t>(n));
	::close(fds[0]);
	const Y4mInfo info = parseY4m(data);
	ASSERT_TRUE(info.valid);
	EXPECT_EQ(info.width, 16);
	EXPECT_EQ(info.frames, 2);
	EXPECT_FALSE(std::filesystem::exists("pipe.1")) << "a descriptor sink never makes files";
}
