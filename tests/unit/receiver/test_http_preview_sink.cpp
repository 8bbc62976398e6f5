/* SPDX-License-Identifier: MIT */
/* HttpPreviewSink over real loopback sockets: page, stats, MJPEG parts, limits; and headless Chromium when installed. */
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/receiver/http_preview_sink.h"

using namespace facewire::receiver;
using namespace std::chrono_literals;

namespace {

int connectTo(uint16_t port)
{
	const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
	timeval tv = { 5, 0 };
	setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
	setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof(tv));
	sockaddr_in a = {};
	a.sin_family = AF_INET;
	a.sin_port = htons(port);
	a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	if (::connect(fd, reinterpret_cast<sockaddr *>(&a), sizeof(a)) != 0) {
		::close(fd);
		return -1;
	}
	return fd;
}

void sendAll(int fd, const std::string &s)
{
	ASSERT_EQ(::send(fd, s.data(), s.size(), MSG_NOSIGNAL), static_cast<ssize_t>(s.size()));
}

/* Reads until the server closes (or the 5 s receive timeout). */
std::string readAll(int fd)
{
	std::string out;
	char buf[4096];
	ssize_t n;
	while ((n = ::recv(fd, buf, sizeof(buf), 0)) > 0)
		out.append(buf, static_cast<std::size_t>(n));
	return out;
}

std::string request(uint16_t port, const std::string &req)
{
	const int fd = connectTo(port);
	if (fd < 0)
		return {};
	sendAll(fd, req);
	std::string r = readAll(fd);
	::close(fd);
	return r;
}

std::string get(uint16_t port, const std::string &path)
{
	return request(port, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
}

cv::Mat frame(cv::Size size, int k)
{
	cv::Mat m(size, CV_8UC3, cv::Scalar(40, 80, 120));
	cv::circle(m, { 20 + 3 * k, size.height / 2 }, size.height / 4, { 200, 220, 250 }, cv::FILLED);
	return m;
}

/* Writes frames every 20 ms on another thread while a test talks to the server. */
class Writer
{
public:
	Writer(HttpPreviewSink &sink, cv::Size size)
		: thread_([this, &sink, size] {
			  for (int k = 0; !stop_; ++k) {
				  ok_ = sink.write(frame(size, k % 50), k) && ok_;
				  std::this_thread::sleep_for(20ms);
			  }
		  })
	{
	}
	~Writer()
	{
		stop_ = true;
		thread_.join();
	}
	bool ok() const { return ok_; }

private:
	std::atomic<bool> stop_{ false };
	std::atomic<bool> ok_{ true };
	std::thread thread_;
};

} /* namespace */

TEST(HttpPreviewSink, PageStatsAndErrors)
{
	HttpPreviewSink sink({});
	sink.updateStats(R"({"frames_rendered": 0})");
	ASSERT_EQ(sink.open({ 160, 120 }, 25), "");
	const uint16_t port = sink.port();
	ASSERT_NE(port, 0);

	const std::string page = get(port, "/");
	EXPECT_EQ(page.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << page.substr(0, 100);
	EXPECT_NE(page.find("Content-Type: text/html"), std::string::npos);
	EXPECT_NE(page.find("/stream.mjpg"), std::string::npos);
	EXPECT_NE(page.find("/stats.json"), std::string::npos);
	EXPECT_NE(page.find("&quot;frames_rendered&quot;: 0"), std::string::npos) << "counters embedded, escaped";

	sink.updateStats(R"({"frames_rendered": 1234, "keyframes_lost": 2})");
	const std::string stats = get(port, "/stats.json");
	EXPECT_NE(stats.find("Content-Type: application/json"), std::string::npos);
	const auto body = stats.find("\r\n\r\n");
	ASSERT_NE(body, std::string::npos);
	EXPECT_EQ(stats.substr(body + 4), R"({"frames_rendered": 1234, "keyframes_lost": 2})");

	EXPECT_EQ(get(port, "/nope").rfind("HTTP/1.1 404", 0), 0u);
	EXPECT_EQ(get(port, "/stats.json?x=1").rfind("HTTP/1.1 200", 0), 0u);
	EXPECT_EQ(request(port, "POST / HTTP/1.1\r\n\r\n").rfind("HTTP/1.1 405", 0), 0u);
	EXPECT_EQ(request(port, "hello\r\n\r\n").rfind("HTTP/1.1 400", 0), 0u);
	const std::string huge = "GET / HTTP/1.1\r\nX-Pad: " + std::string(HttpPreviewSink::kMaxRequestBytes, 'a') + "\r\n\r\n";
	EXPECT_EQ(request(port, huge).rfind("HTTP/1.1 431", 0), 0u);
	sink.close();
	sink.close();
	EXPECT_EQ(connectTo(port), -1) << "closed sink still listening";
}

TEST(HttpPreviewSink, StreamDeliversDecodableJpegParts)
{
	HttpPreviewSink sink({});
	const cv::Size size(160, 120);
	ASSERT_EQ(sink.open(size, 25), "");
	Writer writer(sink, size);

	const int fd = connectTo(sink.port());
	ASSERT_GE(fd, 0);
	sendAll(fd, "GET /stream.mjpg HTTP/1.1\r\nHost: x\r\n\r\n");
	std::string data;
	std::vector<cv::Mat> parts;
	char buf[8192];
	const auto deadline = std::chrono::steady_clock::now() + 10s;
	while (parts.size() < 3 && std::chrono::steady_clock::now() < deadline) {
		const ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
		ASSERT_GT(n, 0) << "stream ended";
		data.append(buf, static_cast<std::size_t>(n));
		/* Parse whole parts: "Content-Length: N\r\n\r\n" + N bytes. */
		for (;;) {
			const auto cl = data.find("Content-Length: ", data.find("--facewireframe"));
			if (cl == std::string::npos || data.find("--facewireframe") == std::string::npos)
				break;
			const auto eoh = data.find("\r\n\r\n", cl);
			if (eoh == std::string::npos)
				break;
			const std::size_t len = std::stoul(data.substr(cl + 16, eoh - cl - 16));
			if (data.size() < eoh + 4 + len)
				break;
			const std::vector<uchar> jpeg(data.begin() + static_cast<std::ptrdiff_t>(eoh + 4),
						      data.begin() + static_cast<std::ptrdiff_t>(eoh + 4 + len));
			parts.push_back(cv::imdecode(jpeg, cv::IMREAD_COLOR));
			data.erase(0, eoh + 4 + len);
		}
	}
	::close(fd);
	ASSERT_GE(parts.size(), 2u);
	for (const auto &p : parts) {
		ASSERT_FALSE(p.empty());
		EXPECT_EQ(p.size(), size);
	}
	EXPECT_TRUE(writer.ok());
	EXPECT_GE(sink.framesEncoded(), 2);
}

TEST(HttpPreviewSink, StalledClientNeverBlocksWrite)
{
	HttpPreviewConfig config;
	config.maxFps = 1e6; /* encode every frame, so the stalled client falls far behind */
	HttpPreviewSink sink(config);
	const cv::Size size(512, 512);
	ASSERT_EQ(sink.open(size, 25), "");
	const int fd = connectTo(sink.port());
	ASSERT_GE(fd, 0);
	int small = 4096;
	setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
	sendAll(fd, "GET /stream.mjpg HTTP/1.1\r\n\r\n");
	/* Wait until the server counts the client as streaming (its first write encodes). */
	cv::Mat noise(size, CV_8UC3);
	const auto until = std::chrono::steady_clock::now() + 5s;
	while (sink.framesEncoded() == 0 && std::chrono::steady_clock::now() < until) {
		ASSERT_TRUE(sink.write(noise, 0));
		std::this_thread::sleep_for(10ms);
	}
	ASSERT_GT(sink.framesEncoded(), 0);
	/* ~100 KB JPEGs of noise into a client that never reads: megabytes queued if write() waited for it. */
	const int64_t before = sink.framesEncoded();
	for (int k = 1; k <= 60; ++k) {
		cv::randu(noise, 0, 255);
		ASSERT_TRUE(sink.write(noise, k));
	}
	EXPECT_EQ(sink.framesEncoded() - before, 60);
	sink.close(); /* must not hang on the stalled socket */
	::close(fd);
}

TEST(HttpPreviewSink, CapsClients)
{
	HttpPreviewSink sink({});
	ASSERT_EQ(sink.open({ 32, 32 }, 25), "");
	std::vector<int> idle;
	for (int i = 0; i < HttpPreviewSink::kMaxClients; ++i) {
		idle.push_back(connectTo(sink.port()));
		ASSERT_GE(idle.back(), 0);
	}
	/* Let the server accept them before the extra one. */
	std::this_thread::sleep_for(200ms);
	const std::string r = get(sink.port(), "/");
	EXPECT_EQ(r.rfind("HTTP/1.1 503", 0), 0u) << r.substr(0, 40);
	for (int fd : idle)
		::close(fd);
	std::this_thread::sleep_for(200ms);
	EXPECT_EQ(get(sink.port(), "/").rfind("HTTP/1.1 200", 0), 0u);
}

TEST(HttpPreviewSink, RefusesNonLoopbackAndBusyPorts)
{
	HttpPreviewConfig remote;
	remote.host = "0.0.0.0";
	HttpPreviewSink a(remote);
	EXPECT_NE(a.open({ 32, 32 }, 25).find("non-loopback"), std::string::npos);

	HttpPreviewSink b({});
	ASSERT_EQ(b.open({ 32, 32 }, 25), "");
	HttpPreviewConfig same;
	same.port = b.port();
	HttpPreviewSink c(same);
	EXPECT_NE(c.open({ 32, 32 }, 25).find("cannot listen"), std::string::npos);
	EXPECT_TRUE(HttpPreviewSink::isLoopbackHost("127.0.0.2"));
	EXPECT_TRUE(HttpPreviewSink::isLoopbackHost("::1"));
	EXPECT_FALSE(HttpPreviewSink::isLoopbackHost("10.0.0.1"));
}

namespace {

std::string runCapture(const std::string &cmd)
{
	std::string out;
	FILE *p = popen(cmd.c_str(), "r");
	char buf[4096];
	std::size_t n;
	while (p && (n = fread(buf, 1, sizeof(buf), p)) > 0)
		out.append(buf, n);
	if (p)
		pclose(p);
	return out;
}

const char *kChromium = "/usr/bin/chromium";

std::string chromiumCommand(uint16_t port, const std::string &profile, const std::string &what)
{
	return std::string("timeout 60 ") + kChromium +
	       " --headless --no-sandbox --disable-gpu --disable-background-networking --disable-component-update"
	       " --disable-sync --no-first-run --user-data-dir=" + profile + " --window-size=800,600 " + what +
	       " http://127.0.0.1:" + std::to_string(port) + "/ 2>/dev/null";
}

} /* namespace */

TEST(HttpPreviewSink, HeadlessChromiumRendersThePage)
{
	if (access(kChromium, X_OK) != 0)
		GTEST_SKIP() << "chromium not installed";
	HttpPreviewSink sink({});
	const cv::Size size(320, 240);
	sink.updateStats(R"({"frames_rendered": 4321, "keyframes_lost": 0})");
	ASSERT_EQ(sink.open(size, 25), "");
	Writer writer(sink, size);

	const auto profile = std::filesystem::temp_directory_path() / ("facewire_chromium_" + std::to_string(getpid()));
	std::filesystem::create_directories(profile);
	const std::string dom = runCapture(chromiumCommand(sink.port(), profile.string(), "--dump-dom"));
	EXPECT_NE(dom.find("facewire receiver"), std::string::npos) << dom.substr(0, 300);
	EXPECT_NE(dom.find("frames_rendered"), std::string::npos);
	EXPECT_NE(dom.find("4321"), std::string::npos);
	EXPECT_NE(dom.find("src=\"/stream.mjpg\""), std::string::npos) << "script attached the stream";

	const auto shot = profile / "shot.png";
	runCapture(chromiumCommand(sink.port(), profile.string(), "--screenshot=" + shot.string()));
	const cv::Mat png = cv::imread(shot.string(), cv::IMREAD_COLOR);
	ASSERT_FALSE(png.empty()) << "no screenshot";
	EXPECT_EQ(png.cols, 800);
	/* Not a blank page: the dark style and the text leave more than one colour. */
	cv::Scalar mean, stddev;
	cv::meanStdDev(png, mean, stddev);
	EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 1.0);
	std::filesystem::remove_all(profile);
}
