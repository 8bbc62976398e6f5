/* SPDX-License-Identifier: MIT */
/* HttpPreviewSink over real loopback sockets: Host and token checks, limits, eviction, size changes, malformed input; headless Chromium. */
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <random>
#include <thread>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/receiver/http_preview_sink.h"

using namespace facewire::receiver;
using namespace std::chrono_literals;

namespace {

constexpr char kToken[] = "0123456789abcdef-_.~XYZ";

int connectTo(uint16_t port, bool v6 = false)
{
	const int fd = ::socket(v6 ? AF_INET6 : AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
	timeval tv = { 5, 0 };
	setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
	setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof(tv));
	int rc;
	if (v6) {
		sockaddr_in6 a = {};
		a.sin6_family = AF_INET6;
		a.sin6_port = htons(port);
		a.sin6_addr = in6addr_loopback;
		rc = ::connect(fd, reinterpret_cast<sockaddr *>(&a), sizeof(a));
	} else {
		sockaddr_in a = {};
		a.sin_family = AF_INET;
		a.sin_port = htons(port);
		a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
		rc = ::connect(fd, reinterpret_cast<sockaddr *>(&a), sizeof(a));
	}
	if (rc != 0) {
		::close(fd);
		return -1;
	}
	return fd;
}

bool sendAll(int fd, const std::string &s)
{
	return ::send(fd, s.data(), s.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(s.size());
}

/* Reads until the server closes (or the 5 s receive timeout, which then shows as a missing answer). */
std::string readAll(int fd)
{
	std::string out;
	char buf[4096];
	ssize_t n;
	while ((n = ::recv(fd, buf, sizeof(buf), 0)) > 0)
		out.append(buf, static_cast<std::size_t>(n));
	return out;
}

/* True when the server closed the connection (EOF or reset) within the 5 s receive timeout. */
bool closedByServer(int fd)
{
	char buf[4096];
	for (;;) {
		const ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
		if (n == 0)
			return true;
		if (n < 0)
			return errno == ECONNRESET;
	}
}

std::string request(uint16_t port, const std::string &req, bool v6 = false)
{
	const int fd = connectTo(port, v6);
	if (fd < 0)
		return {};
	sendAll(fd, req);
	std::string r = readAll(fd);
	::close(fd);
	return r;
}

std::string getWithHost(uint16_t port, const std::string &path, const std::string &host, bool v6 = false)
{
	return request(port, "GET " + path + " HTTP/1.1\r\nHost: " + host + "\r\nConnection: close\r\n\r\n", v6);
}

std::string get(uint16_t port, const std::string &path)
{
	return getWithHost(port, path, "127.0.0.1:" + std::to_string(port));
}

/* The status code of a response, 0 when there is none. */
int statusOf(const std::string &response)
{
	if (response.rfind("HTTP/1.", 0) != 0 || response.size() < 12)
		return 0;
	return std::atoi(response.substr(9, 3).c_str());
}

std::string bodyOf(const std::string &response)
{
	const auto at = response.find("\r\n\r\n");
	return at == std::string::npos ? std::string() : response.substr(at + 4);
}

/* Polls a server-side condition (the server runs on its own thread); false after 5 s. */
bool waitFor(const std::function<bool()> &condition)
{
	const auto deadline = std::chrono::steady_clock::now() + 5s;
	while (!condition()) {
		if (std::chrono::steady_clock::now() > deadline)
			return false;
		std::this_thread::sleep_for(5ms);
	}
	return true;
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
	using Make = std::function<cv::Mat(int)>;

	Writer(HttpPreviewSink &sink, cv::Size size)
		: Writer(sink, [size](int k) { return frame(size, k % 50); })
	{
	}
	Writer(HttpPreviewSink &sink, Make make)
		: make_(std::move(make)), thread_([this, &sink] {
			  for (int k = 0; !stop_; ++k) {
				  cv::Mat m;
				  {
					  std::lock_guard lock(mutex_);
					  m = make_(k);
				  }
				  ok_ = sink.write(m, k) && ok_;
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
	/* What to write from the next frame on. */
	void change(Make make)
	{
		std::lock_guard lock(mutex_);
		make_ = std::move(make);
	}
	bool ok() const { return ok_; }

private:
	std::mutex mutex_;
	Make make_;
	std::atomic<bool> stop_{ false };
	std::atomic<bool> ok_{ true };
	std::thread thread_;
};

/* Parses multipart parts ("Content-Length: N\r\n\r\n" + N bytes) from a stream socket. */
class PartReader
{
public:
	explicit PartReader(int fd) : fd_(fd) {}

	/* The next decoded part, or an empty Mat when the stream ends or 10 s pass. */
	cv::Mat next()
	{
		const auto deadline = std::chrono::steady_clock::now() + 10s;
		for (;;) {
			if (cv::Mat m = parse(); !m.empty())
				return m;
			if (std::chrono::steady_clock::now() > deadline)
				return {};
			char buf[8192];
			const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
			if (n <= 0)
				return {};
			data_.append(buf, static_cast<std::size_t>(n));
		}
	}

	const std::string &head() const { return head_; }

private:
	cv::Mat parse()
	{
		if (head_.empty()) {
			const auto eoh = data_.find("\r\n\r\n");
			if (eoh == std::string::npos)
				return {};
			head_ = data_.substr(0, eoh + 4);
			data_.erase(0, eoh + 4);
		}
		const auto boundary = data_.find("--facewireframe");
		if (boundary == std::string::npos)
			return {};
		const auto cl = data_.find("Content-Length: ", boundary);
		if (cl == std::string::npos)
			return {};
		const auto eoh = data_.find("\r\n\r\n", cl);
		if (eoh == std::string::npos)
			return {};
		const std::size_t len = std::stoul(data_.substr(cl + 16, eoh - cl - 16));
		if (data_.size() < eoh + 4 + len)
			return {};
		const std::vector<uchar> jpeg(data_.begin() + static_cast<std::ptrdiff_t>(eoh + 4),
					      data_.begin() + static_cast<std::ptrdiff_t>(eoh + 4 + len));
		data_.erase(0, eoh + 4 + len);
		cv::Mat m = cv::imdecode(jpeg, cv::IMREAD_COLOR);
		return m.empty() ? cv::Mat(1, 1, CV_8UC1) : m; /* undecodable: a 1x1 grey the caller's size check rejects */
	}

	int fd_;
	std::string data_;
	std::string head_;
};

int openStream(uint16_t port, const std::string &query = "")
{
	const int fd = connectTo(port);
	if (fd >= 0)
		sendAll(fd, "GET /stream.mjpg" + query + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) + "\r\n\r\n");
	return fd;
}

} /* namespace */

TEST(HttpPreviewSink, PageStatsAndErrors)
{
	HttpPreviewSink sink({});
	ASSERT_EQ(sink.open({ 160, 120 }, 25), "");
	const uint16_t port = sink.port();
	ASSERT_NE(port, 0);

	const std::string page = get(port, "/");
	EXPECT_EQ(statusOf(page), 200) << page.substr(0, 100);
	EXPECT_NE(page.find("Content-Type: text/html"), std::string::npos);
	/* The stream is in the markup, not attached by a script after load. */
	EXPECT_NE(page.find("<img id=\"stream\" src=\"/stream.mjpg\" width=\"160\" height=\"120\""), std::string::npos);
	EXPECT_NE(page.find("fetch(statsUrl"), std::string::npos);
	EXPECT_NE(page.find("'/stats.json'"), std::string::npos);
	EXPECT_NE(page.find("setInterval(refresh, 1000)"), std::string::npos);
	EXPECT_NE(page.find("Content-Security-Policy: "), std::string::npos);
	EXPECT_EQ(page.find("Set-Cookie"), std::string::npos) << "no token, no cookie";

	/* Before any counters: an empty object, not an error. */
	const std::string empty = get(port, "/stats.json");
	EXPECT_EQ(statusOf(empty), 200);
	EXPECT_EQ(bodyOf(empty), "{}");

	sink.updateStats(R"({"frames_rendered": 1234, "keyframes_lost": 2})");
	const std::string stats = get(port, "/stats.json");
	EXPECT_NE(stats.find("Content-Type: application/json"), std::string::npos);
	EXPECT_EQ(bodyOf(stats), R"({"frames_rendered": 1234, "keyframes_lost": 2})");

	EXPECT_EQ(statusOf(get(port, "/nope")), 404);
	EXPECT_EQ(statusOf(get(port, "/stats.json?x=1")), 200);
	const std::string post = request(port, "POST / HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) + "\r\n\r\n");
	EXPECT_EQ(statusOf(post), 405);
	EXPECT_NE(post.find("Allow: GET"), std::string::npos);

	/* Keep-alive: two requests on one connection, the second closing it. */
	const std::string host = "Host: 127.0.0.1:" + std::to_string(port) + "\r\n";
	const std::string two = request(port, "GET /stats.json HTTP/1.1\r\n" + host + "\r\nGET / HTTP/1.1\r\n" + host +
						      "Connection: close\r\n\r\n");
	EXPECT_EQ(statusOf(two), 200);
	EXPECT_NE(two.find("HTTP/1.1 200 OK", 10), std::string::npos) << "second answer on the same connection";
	EXPECT_EQ(sink.counters().pagesServed, 2u);

	sink.close();
	sink.close();
	EXPECT_EQ(connectTo(port), -1) << "closed sink still listening";
}

TEST(HttpPreviewSink, ForeignHostGetsNothingOnEveryPath)
{
	HttpPreviewSink sink({});
	const cv::Size size(160, 120);
	sink.updateStats(R"({"secret_counter": 777})");
	ASSERT_EQ(sink.open(size, 25), "");
	Writer writer(sink, size);
	const uint16_t port = sink.port();
	const std::string p = std::to_string(port);

	/* What a DNS-rebinding page sends (its own name), and names of other servers or ports. */
	for (const std::string &host : std::vector<std::string>{ "evil.example", "evil.example:" + p, "127.0.0.1", "127.0.0.1:1",
					"127.0.0.2:" + p, "localhost", "localhost.evil.example:" + p, "[::1]:" + p,
					"127.0.0.1:" + p + "@evil", "127.0.0.1:0" + p + "0", "127.0.0.1 :" + p }) {
		for (const char *path : { "/", "/index.html", "/stats.json", "/stream.mjpg", "/nope" }) {
			const std::string r = getWithHost(port, path, host);
			EXPECT_EQ(statusOf(r), 421) << host << " " << path << ": " << r.substr(0, 60);
			EXPECT_EQ(r.find("777"), std::string::npos);
			EXPECT_EQ(r.find("image/jpeg"), std::string::npos);
			EXPECT_EQ(r.find("<img"), std::string::npos);
		}
	}
	EXPECT_GE(sink.counters().misdirected, 55u);

	/* No Host, an empty one, or two: 400. */
	EXPECT_EQ(statusOf(request(port, "GET /stats.json HTTP/1.1\r\n\r\n")), 400);
	EXPECT_EQ(statusOf(request(port, "GET /stats.json HTTP/1.0\r\n\r\n")), 400);
	EXPECT_EQ(statusOf(request(port, "GET /stats.json HTTP/1.1\r\nHost:\r\n\r\n")), 400);
	EXPECT_EQ(statusOf(request(port, "GET /stats.json HTTP/1.1\r\nHost: 127.0.0.1:" + p + "\r\nHost: evil.example\r\n\r\n")),
		  400);
	/* An absolute target names its own host: not taken. */
	EXPECT_EQ(statusOf(request(port, "GET http://evil.example/stats.json HTTP/1.1\r\nHost: 127.0.0.1:" + p + "\r\n\r\n")),
		  400);

	/* The bound address with its port, and localhost on loopback (any case). */
	for (const std::string &host : std::vector<std::string>{ "127.0.0.1:" + p, "localhost:" + p, "LocalHost:" + p })
		for (const char *path : { "/", "/stats.json" })
			EXPECT_EQ(statusOf(getWithHost(port, path, host)), 200) << host << " " << path;
	EXPECT_NE(getWithHost(port, "/stats.json", "localhost:" + p).find("777"), std::string::npos);

	const int fd = connectTo(port);
	ASSERT_GE(fd, 0);
	sendAll(fd, "GET /stream.mjpg HTTP/1.1\r\nHost: localhost:" + p + "\r\n\r\n");
	PartReader parts(fd);
	EXPECT_EQ(parts.next().size(), size);
	EXPECT_EQ(statusOf(parts.head()), 200);
	::close(fd);
}

TEST(HttpPreviewSink, ConfiguredNamesWildcardAndIpv6)
{
	HttpPreviewConfig named;
	named.allowedHosts = { "preview.example.org", "Proxy.Example.org:443" };
	HttpPreviewSink sink(named);
	ASSERT_EQ(sink.open({ 32, 32 }, 25), "");
	const std::string p = std::to_string(sink.port());
	EXPECT_EQ(statusOf(getWithHost(sink.port(), "/", "preview.example.org:" + p)), 200);
	EXPECT_EQ(statusOf(getWithHost(sink.port(), "/", "proxy.example.org:443")), 200);
	EXPECT_EQ(statusOf(getWithHost(sink.port(), "/", "preview.example.org")), 421) << "port 80 was not named";
	EXPECT_EQ(statusOf(getWithHost(sink.port(), "/", "proxy.example.org:" + p)), 421);
	EXPECT_EQ(statusOf(getWithHost(sink.port(), "/", "other.example.org:" + p)), 421);
	sink.close();

	/* Bound to every address (which needs a token): the address a connection came in on is accepted. */
	HttpPreviewConfig wild;
	wild.host = "0.0.0.0";
	wild.token = kToken;
	HttpPreviewSink any(wild);
	ASSERT_EQ(any.open({ 32, 32 }, 25), "");
	const std::string q = std::string("/stats.json?token=") + kToken;
	const std::string ap = std::to_string(any.port());
	EXPECT_EQ(statusOf(getWithHost(any.port(), q, "127.0.0.1:" + ap)), 200);
	EXPECT_EQ(statusOf(getWithHost(any.port(), q, "localhost:" + ap)), 200);
	EXPECT_EQ(statusOf(getWithHost(any.port(), q, "0.0.0.0:" + ap)), 421);
	EXPECT_EQ(statusOf(getWithHost(any.port(), q, "evil.example:" + ap)), 421);
	any.close();

	HttpPreviewConfig v6;
	v6.host = "::1";
	HttpPreviewSink six(v6);
	if (!six.open({ 32, 32 }, 25).empty())
		GTEST_SKIP() << "no IPv6 loopback here";
	const std::string sp = std::to_string(six.port());
	EXPECT_EQ(six.describe(), "http://[::1]:" + sp);
	EXPECT_EQ(statusOf(getWithHost(six.port(), "/", "[::1]:" + sp, true)), 200);
	EXPECT_EQ(statusOf(getWithHost(six.port(), "/", "localhost:" + sp, true)), 200);
	EXPECT_EQ(statusOf(getWithHost(six.port(), "/", "[0:0:0:0:0:0:0:1]:" + sp, true)), 200);
	EXPECT_EQ(statusOf(getWithHost(six.port(), "/", "::1:" + sp, true)), 421) << "IPv6 needs its brackets";
	EXPECT_EQ(statusOf(getWithHost(six.port(), "/", "127.0.0.1:" + sp, true)), 421);
}

TEST(HttpPreviewSink, TokenRequiredWhenSet)
{
	HttpPreviewConfig config;
	config.token = kToken;
	HttpPreviewSink sink(config);
	sink.updateStats(R"({"secret_counter": 777})");
	const cv::Size size(64, 48);
	ASSERT_EQ(sink.open(size, 25), "");
	Writer writer(sink, size);
	const uint16_t port = sink.port();
	const std::string token = kToken;

	std::string wrong = token;
	wrong.back() = 'Q';
	for (const std::string path : { "/", "/stats.json", "/stream.mjpg", "/nope" }) {
		for (const std::string &query : std::vector<std::string>{ "", "?token=", "?token=" + wrong, "?token=" + token.substr(0, 10),
						 "?token=" + token + "x", "?x=" + token, "?tok=" + token }) {
			const std::string r = get(port, path + query);
			EXPECT_EQ(statusOf(r), 403) << path << query;
			EXPECT_EQ(r.find("777"), std::string::npos);
			EXPECT_EQ(r.find("image/jpeg"), std::string::npos);
		}
	}

	const std::string page = get(port, "/?token=" + token);
	EXPECT_EQ(statusOf(page), 200);
	EXPECT_NE(page.find("src=\"/stream.mjpg?token=" + token + "\""), std::string::npos);
	EXPECT_NE(page.find("'/stats.json?token=" + token + "'"), std::string::npos);
	EXPECT_NE(page.find("Set-Cookie: facewire_token=" + token + "; Path=/; HttpOnly; SameSite=Strict"),
		  std::string::npos);
	EXPECT_NE(page.find("Referrer-Policy: no-referrer"), std::string::npos);
	EXPECT_EQ(statusOf(get(port, "/stats.json?a=1&token=" + token)), 200);

	/* The cookie the page set stands for the token. */
	const std::string host = "Host: 127.0.0.1:" + std::to_string(port) + "\r\nConnection: close\r\n";
	const std::string byCookie =
		request(port, "GET /stats.json HTTP/1.1\r\n" + host + "Cookie: a=b; facewire_token=" + token + "\r\n\r\n");
	EXPECT_EQ(statusOf(byCookie), 200);
	EXPECT_NE(byCookie.find("777"), std::string::npos);
	EXPECT_EQ(statusOf(request(port, "GET /stats.json HTTP/1.1\r\n" + host + "Cookie: facewire_token=" + wrong + "\r\n\r\n")),
		  403);

	const int fd = openStream(port, "?token=" + token);
	ASSERT_GE(fd, 0);
	PartReader parts(fd);
	EXPECT_EQ(parts.next().size(), size);
	::close(fd);
	EXPECT_GE(sink.counters().forbidden, 28u);
}

TEST(HttpPreviewSink, StreamDeliversDecodableJpegParts)
{
	HttpPreviewSink sink({});
	const cv::Size size(160, 120);
	ASSERT_EQ(sink.open(size, 25), "");
	Writer writer(sink, size);

	const int fd = openStream(sink.port());
	ASSERT_GE(fd, 0);
	PartReader parts(fd);
	for (int i = 0; i < 3; ++i) {
		const cv::Mat m = parts.next();
		ASSERT_FALSE(m.empty()) << "stream ended after " << i << " parts";
		EXPECT_EQ(m.size(), size);
	}
	EXPECT_NE(parts.head().find("multipart/x-mixed-replace; boundary=facewireframe"), std::string::npos);
	::close(fd);
	EXPECT_TRUE(writer.ok());
	EXPECT_GE(sink.framesEncoded(), 3);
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
	sendAll(fd, "GET /stream.mjpg HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(sink.port()) + "\r\n\r\n");
	ASSERT_TRUE(waitFor([&] { return sink.counters().streams == 1; }));
	/* ~100 KB JPEGs of noise into a client that never reads: megabytes queued if write() waited for it. */
	cv::Mat noise(size, CV_8UC3);
	const int64_t before = sink.framesEncoded();
	for (int k = 1; k <= 60; ++k) {
		cv::randu(noise, 0, 255);
		ASSERT_TRUE(sink.write(noise, k));
	}
	EXPECT_EQ(sink.framesEncoded() - before, 60);
	sink.close(); /* must not hang on the stalled socket */
	::close(fd);
}

TEST(HttpPreviewSink, StalledStreamIsClosedAfterTheStallTimeout)
{
	HttpPreviewConfig config;
	config.maxFps = 1e6;
	config.streamStallTimeout = 300ms;
	HttpPreviewSink sink(config);
	const cv::Size size(512, 512);
	ASSERT_EQ(sink.open(size, 25), "");
	const int fd = connectTo(sink.port());
	ASSERT_GE(fd, 0);
	int small = 4096;
	setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
	sendAll(fd, "GET /stream.mjpg HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(sink.port()) + "\r\n\r\n");
	ASSERT_TRUE(waitFor([&] { return sink.counters().streams == 1; }));
	/* Noise frames until the socket is full and a part has waited longer than the stall timeout. */
	cv::Mat noise(size, CV_8UC3);
	int k = 0;
	EXPECT_TRUE(waitFor([&] {
		cv::randu(noise, 0, 255);
		sink.write(noise, ++k);
		return sink.counters().timedOut >= 1;
	})) << "a stream that took nothing was never closed";
	EXPECT_TRUE(waitFor([&] { return sink.counters().connections == 0; }));
	EXPECT_EQ(sink.counters().streams, 0);
	/* (Not read to its end here: megabytes through a 4 KiB window would take minutes.) */
	::close(fd);
}

TEST(HttpPreviewSink, IdleConnectionIsClosedAfterTheRequestTimeout)
{
	HttpPreviewConfig config;
	config.requestTimeout = 200ms;
	HttpPreviewSink sink(config);
	ASSERT_EQ(sink.open({ 32, 32 }, 25), "");
	const int silent = connectTo(sink.port());
	const int trickle = connectTo(sink.port());
	ASSERT_GE(silent, 0);
	ASSERT_GE(trickle, 0);
	/* Half a request head, never finished (slow loris). */
	sendAll(trickle, "GET / HTTP/1.1\r\nHost: 127.0.0.1");
	EXPECT_TRUE(closedByServer(silent)) << "a client that sends nothing keeps its slot";
	EXPECT_TRUE(closedByServer(trickle)) << "a client that never finishes its request keeps its slot";
	EXPECT_EQ(sink.counters().timedOut, 2u);
	EXPECT_TRUE(waitFor([&] { return sink.counters().connections == 0; }));
	::close(silent);
	::close(trickle);
	EXPECT_EQ(statusOf(get(sink.port(), "/")), 200);
}

TEST(HttpPreviewSink, IdleStreamsCannotLockViewersOut)
{
	HttpPreviewSink sink({});
	const cv::Size size(160, 120);
	ASSERT_EQ(sink.open(size, 25), "");
	Writer writer(sink, size);
	/* Twice the cap of streams that never read a byte. */
	std::vector<int> idle;
	for (int i = 0; i < 2 * HttpPreviewConfig::kMaxStreams; ++i) {
		idle.push_back(openStream(sink.port()));
		ASSERT_GE(idle.back(), 0);
	}
	ASSERT_TRUE(waitFor([&] { return sink.counters().streamsServed == idle.size(); }));
	EXPECT_EQ(sink.counters().streams, HttpPreviewConfig::kMaxStreams);

	const std::string page = get(sink.port(), "/");
	EXPECT_EQ(statusOf(page), 200);
	const int viewer = openStream(sink.port());
	ASSERT_GE(viewer, 0);
	PartReader parts(viewer);
	for (int i = 0; i < 3; ++i)
		ASSERT_EQ(parts.next().size(), size) << "the new viewer got no stream";
	const auto c = sink.counters();
	EXPECT_EQ(c.streams, HttpPreviewConfig::kMaxStreams);
	EXPECT_EQ(c.evicted, static_cast<uint64_t>(HttpPreviewConfig::kMaxStreams + 1));
	::close(viewer);
	for (int fd : idle)
		::close(fd);
}

TEST(HttpPreviewSink, SilentConnectionsCannotLockViewersOut)
{
	HttpPreviewSink sink({});
	const cv::Size size(160, 120);
	ASSERT_EQ(sink.open(size, 25), "");
	Writer writer(sink, size);
	std::vector<int> silent;
	for (int i = 0; i < HttpPreviewConfig::kMaxConnections + 8; ++i) {
		silent.push_back(connectTo(sink.port()));
		ASSERT_GE(silent.back(), 0);
	}
	ASSERT_TRUE(waitFor([&] { return sink.counters().accepted == silent.size(); }));
	EXPECT_EQ(sink.counters().connections, HttpPreviewConfig::kMaxConnections);
	EXPECT_EQ(statusOf(get(sink.port(), "/")), 200);
	const int viewer = openStream(sink.port());
	PartReader parts(viewer);
	EXPECT_EQ(parts.next().size(), size);
	/* 8 for the surplus, 1 for the page's request; the viewer's may find the page's connection gone already. */
	EXPECT_GE(sink.counters().evicted, 9u);
	::close(viewer);
	for (int fd : silent)
		::close(fd);
}

TEST(HttpPreviewSink, SizeChangeKeepsTheViewers)
{
	HttpPreviewSink sink({});
	const cv::Size first(160, 120);
	ASSERT_EQ(sink.open(first, 25), "");
	const uint16_t port = sink.port();
	Writer writer(sink, first);
	const int fd = openStream(port);
	ASSERT_GE(fd, 0);
	PartReader parts(fd);
	ASSERT_EQ(parts.next().size(), first);

	/* A new session of another size and shape: open() again, without close(). */
	const cv::Size second(200, 200);
	ASSERT_EQ(sink.open(second, 30), "");
	EXPECT_EQ(sink.port(), port);
	writer.change([second](int) { return cv::Mat(second, CV_8UC3, cv::Scalar(0, 255, 0)); });

	/* Same connection, parts keep coming at the page's size, the square picture pillarboxed in it. */
	cv::Mat m;
	for (int i = 0; i < 40; ++i) {
		m = parts.next();
		ASSERT_EQ(m.size(), first) << "the viewer lost its stream at the size change";
		if (m.at<cv::Vec3b>(60, 80)[1] > 200 && m.at<cv::Vec3b>(60, 80)[2] < 60)
			break;
	}
	const cv::Vec3b centre = m.at<cv::Vec3b>(60, 80), bar = m.at<cv::Vec3b>(60, 5);
	EXPECT_GT(centre[1], 200) << "no frame of the new session arrived";
	EXPECT_LT(centre[2], 60);
	EXPECT_LT(bar[0] + bar[1] + bar[2], 60) << "not letterboxed: the bar is not black";
	EXPECT_EQ(sink.counters().streamsServed, 1u) << "the viewer had to reconnect";
	EXPECT_EQ(sink.counters().streams, 1);
	const std::string page = get(port, "/");
	EXPECT_NE(page.find("width=\"160\" height=\"120\""), std::string::npos) << "the page keeps the first size";
	EXPECT_TRUE(writer.ok());
	::close(fd);
}

TEST(HttpPreviewSink, MalformedRequestsGet4xxOrAClose)
{
	HttpPreviewSink sink({});
	ASSERT_EQ(sink.open({ 32, 32 }, 25), "");
	const uint16_t port = sink.port();
	const std::string host = "Host: 127.0.0.1:" + std::to_string(port) + "\r\n";
	const std::size_t big = HttpPreviewConfig::kMaxRequestHeadBytes + 1024;
	const std::vector<std::string> bad = {
		"hello\r\n\r\n",
		"\r\n\r\n",
		"GET\r\n\r\n",
		"GET / HTTP/9.9\r\n" + host + "\r\n",
		"GET / FTP/1.1\r\n" + host + "\r\n",
		"GET / HTTP/1.1\r\n" + host + "NoColon\r\n\r\n",
		"GET / HTTP/1.1\r\n" + host + "X: a\rb\r\n\r\n",
		"GET / HTTP/1.1\r\n" + host + "X-Pad: " + std::string(big, 'a') + "\r\n\r\n",
		"GET /" + std::string(big, 'u') + " HTTP/1.1\r\n" + host + "\r\n",
		"GET / HTTP/1.1\r\n" + host + [&] {
			std::string many;
			for (int i = 0; i < 2000; ++i)
				many += "X-" + std::to_string(i) + ": y\r\n";
			return many;
		}() + "\r\n",
		"GET / HTTP/1.1\r\n" + host + "Content-Length: 5\r\n\r\nhello",
		"GET / HTTP/1.1\r\n" + host + "Transfer-Encoding: chunked\r\n\r\n5\r\nhello\r\n0\r\n\r\n",
		"GET / HTTP/1.1\r\n" + host + "Content-Length: -1\r\n\r\n",
		std::string("GET / HTTP/1.1\r\n\0\0\0\r\n\r\n", 23),
	};
	for (const auto &req : bad) {
		const std::string r = request(port, req);
		const int status = statusOf(r);
		EXPECT_TRUE(r.empty() || (status >= 400 && status < 500))
			<< req.substr(0, 60) << " -> " << r.substr(0, 60);
	}
	EXPECT_EQ(statusOf(request(port, "GET / HTTP/1.1\r\n" + host + "X-Pad: " + std::string(big, 'a') + "\r\n\r\n")), 431);
	EXPECT_EQ(statusOf(request(port, "GET /" + std::string(big, 'u') + " HTTP/1.1\r\n" + host + "\r\n")), 431);
	EXPECT_EQ(statusOf(request(port, "hello\r\n\r\n")), 400);

	/* Random bytes, and random cuts and flips of a good request. */
	std::mt19937 rng(7);
	const std::string good = "GET /stats.json HTTP/1.1\r\n" + host + "Cookie: a=b\r\n\r\n";
	for (int i = 0; i < 150; ++i) {
		std::string req;
		if (i % 2 == 0) {
			req.resize(rng() % 600);
			for (auto &c : req)
				c = static_cast<char>(rng());
		} else {
			req = good;
			for (int f = 0; f < 3; ++f)
				req[rng() % req.size()] = static_cast<char>(rng());
		}
		req += "\r\n\r\n";
		const std::string r = request(port, req);
		const int status = statusOf(r);
		EXPECT_TRUE(r.empty() || (status >= 400 && status < 500) || status == 200) << i << ": " << r.substr(0, 60);
	}
	EXPECT_GT(sink.counters().malformed, 10u);
	EXPECT_EQ(statusOf(get(port, "/")), 200) << "the server survived";
}

TEST(HttpPreviewSink, RefusesBadConfigsAndBusyPorts)
{
	HttpPreviewConfig remote;
	remote.host = "0.0.0.0";
	HttpPreviewSink a(remote);
	EXPECT_NE(a.open({ 32, 32 }, 25).find("not a loopback address"), std::string::npos);
	HttpPreviewConfig shortToken;
	shortToken.token = "SECRET";
	EXPECT_NE(HttpPreviewSink::validate(shortToken).find("at least 16"), std::string::npos);
	HttpPreviewConfig oddToken;
	oddToken.token = std::string(kToken) + "&x";
	EXPECT_NE(HttpPreviewSink::validate(oddToken).find("only letters"), std::string::npos);
	HttpPreviewConfig badName;
	badName.allowedHosts = { "evil.example/x" };
	EXPECT_NE(HttpPreviewSink::validate(badName).find("bad host name"), std::string::npos);
	HttpPreviewConfig caps;
	caps.maxStreams = caps.maxConnections;
	EXPECT_FALSE(HttpPreviewSink::validate(caps).empty());
	EXPECT_EQ(HttpPreviewSink::validate({}), "");

	HttpPreviewSink b({});
	ASSERT_EQ(b.open({ 32, 32 }, 25), "");
	HttpPreviewConfig same;
	same.port = b.port();
	HttpPreviewSink c(same);
	EXPECT_NE(c.open({ 32, 32 }, 25).find("cannot listen"), std::string::npos);
	EXPECT_TRUE(HttpPreviewSink::isLoopbackHost("127.0.0.2"));
	EXPECT_TRUE(HttpPreviewSink::isLoopbackHost("::1"));
	EXPECT_FALSE(HttpPreviewSink::isLoopbackHost("10.0.0.1"));
	EXPECT_FALSE(b.write(cv::Mat(), 0));
	EXPECT_FALSE(b.write(cv::Mat(32, 32, CV_8UC1), 0));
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

/* One headless run under timeout, in its own profile; stderr (D-Bus noise) dropped. */
std::string chromium(const std::string &url, const std::filesystem::path &profile, const std::string &what)
{
	return runCapture(std::string("timeout 60 ") + kChromium +
			  " --headless --no-sandbox --disable-gpu --disable-background-networking --disable-component-update"
			  " --disable-sync --no-first-run --force-device-scale-factor=1 --hide-scrollbars --user-data-dir=" +
			  profile.string() + " --window-size=1000,700 " + what + " '" + url + "' 2>/dev/null");
}

/* The astronaut (a real face) if python3-skimage is installed, else a synthetic pattern with edges and gradients. */
cv::Mat knownPicture(cv::Size size)
{
	cv::Mat src = cv::imread("/usr/lib/python3/dist-packages/skimage/data/astronaut.png", cv::IMREAD_COLOR);
	if (src.empty()) {
		src.create(512, 512, CV_8UC3);
		for (int y = 0; y < src.rows; ++y)
			for (int x = 0; x < src.cols; ++x)
				src.at<cv::Vec3b>(y, x) = { static_cast<uchar>(x / 2), static_cast<uchar>(y / 2),
							    static_cast<uchar>(((x / 32 + y / 32) % 2) * 200 + 20) };
		cv::circle(src, { 256, 220 }, 120, { 90, 160, 230 }, cv::FILLED);
	}
	cv::Mat out;
	cv::resize(src, out, size, 0, 0, cv::INTER_AREA);
	return out;
}

} /* namespace */

/*
 * What a person sees: headless Chromium loads the page while the sink is
 * fed a known picture; the screenshot must hold that picture (found by
 * template matching, scored by PSNR), and the DOM must show counters that
 * were pushed after the page's first poll (so the page polls, and shows
 * what it fetched). --virtual-time-budget lets the page's timers run for
 * that many virtual milliseconds, then dumps; the never-ending MJPEG does
 * not hold it (measured: 8 s of virtual time in under 2 s).
 */
TEST(HttpPreviewSink, HeadlessChromiumShowsThePictureAndTheCounters)
{
	if (access(kChromium, X_OK) != 0)
		GTEST_SKIP() << "chromium not installed (scripts/install-deps installs it)";
	const cv::Size size(320, 320);
	const cv::Mat picture = knownPicture(size);
	HttpPreviewConfig config;
	config.token = kToken;
	HttpPreviewSink sink(config);
	sink.updateStats(R"({"frames_rendered": 4321})");
	ASSERT_EQ(sink.open(size, 25), "");
	Writer writer(sink, [&picture](int) { return picture; });
	const std::string url = "http://127.0.0.1:" + std::to_string(sink.port()) + "/?token=" + kToken;

	const auto profile = std::filesystem::temp_directory_path() / ("facewire_chromium_" + std::to_string(getpid()));
	std::filesystem::remove_all(profile);
	std::filesystem::create_directories(profile);
	const auto shot = profile / "shot.png";
	/* Taken at the load event, as soon as a person would look: a stream attached only after load shows as an empty box. */
	chromium(url, profile / "a", "--screenshot=" + shot.string());
	const cv::Mat png = cv::imread(shot.string(), cv::IMREAD_COLOR);
	ASSERT_FALSE(png.empty()) << "no screenshot";
	ASSERT_GE(png.cols, size.width);
	ASSERT_GE(png.rows, size.height);
	cv::Mat score;
	cv::matchTemplate(png, picture, score, cv::TM_SQDIFF);
	cv::Point at;
	cv::minMaxLoc(score, nullptr, nullptr, &at);
	const double psnr = cv::PSNR(png(cv::Rect(at, size)), picture);
	/* For reference: the JPEG the sink sends, decoded here, against the same picture. */
	std::vector<uchar> jpeg;
	cv::imencode(".jpg", picture, jpeg, { cv::IMWRITE_JPEG_QUALITY, config.jpegQuality });
	const double jpegPsnr = cv::PSNR(cv::imdecode(jpeg, cv::IMREAD_COLOR), picture);
	std::printf("screenshot: picture at (%d, %d), PSNR %.2f dB against the frame sent (the JPEG alone: %.2f dB)\n",
		    at.x, at.y, psnr, jpegPsnr);
	RecordProperty("psnr_db", std::to_string(psnr));
	/* Quality 80 of this picture scores 33-34 dB; 3 dB below is still the picture, an empty box scores under 12. */
	EXPECT_GE(psnr, 30.0) << "the page does not show the picture (best match at " << at << ")";

	/* Counters pushed all along (as the daemon does every second, here faster), each saying how many polls came before it. */
	std::atomic<bool> browsing{ true };
	const uint64_t pollsBefore = sink.counters().statsServed;
	std::thread pusher([&] {
		for (int k = 1; browsing; ++k) {
			sink.updateStats(fmt::format(R"({{"frames_rendered": {}, "polls_before": {}, "latency_ms": {{"p50": 199}}}})",
						     5000 + k, sink.counters().statsServed));
			std::this_thread::sleep_for(10ms);
		}
	});
	const std::string dom = chromium(url, profile / "b", "--virtual-time-budget=8000 --dump-dom");
	browsing = false;
	pusher.join();
	const auto polls = sink.counters().statsServed - pollsBefore;
	EXPECT_GE(polls, 3u) << "the page does not poll /stats.json every second";
	EXPECT_NE(dom.find("facewire receiver"), std::string::npos) << dom.substr(0, 300);
	EXPECT_NE(dom.find("<td>frames_rendered</td><td>5"), std::string::npos) << dom;
	EXPECT_NE(dom.find("<td>latency_ms.p50</td><td>199</td>"), std::string::npos) << "nested counters flattened";
	EXPECT_EQ(dom.find("4321"), std::string::npos) << "the counters shown are not the pushed ones";
	/* The counters shown were pushed after this page's first poll: they came from a later one. */
	const auto p = dom.find("<td>polls_before</td><td>");
	ASSERT_NE(p, std::string::npos) << dom;
	const uint64_t shownAfter = std::stoull(dom.substr(p + 25));
	EXPECT_GT(shownAfter, pollsBefore) << "only the first poll ever reached the page";
	std::printf("counters: %llu polls during the run, the page showed counters pushed after poll %llu\n",
		    static_cast<unsigned long long>(polls), static_cast<unsigned long long>(shownAfter - pollsBefore));
	EXPECT_TRUE(writer.ok());
	std::filesystem::remove_all(profile);
}
