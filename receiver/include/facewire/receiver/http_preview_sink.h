/* SPDX-License-Identifier: MIT */
/* HttpPreviewSink: a live MJPEG preview page with the receiver's counters, served by Boost.Beast. */
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "facewire/receiver/frame_sink.h"

namespace facewire::receiver {

struct HttpPreviewConfig {
	/* A browser's GET is about 1 KiB; 8 KiB is the common servers' default and all a client can make us hold. */
	static constexpr std::size_t kMaxRequestHeadBytes = 8192;
	/* A browser sends its request head at once; a silent or trickling client gives its slot back after this. */
	static constexpr std::chrono::milliseconds kRequestTimeout{ 10000 };
	/* At 15 fps a watching viewer takes a part every 67 ms; a socket that takes none in 5 s has nobody behind it. */
	static constexpr std::chrono::milliseconds kStreamStallTimeout{ 5000 };
	/* Each stream holds a JPEG in flight and a socket buffer of them; a preview has a handful of viewers. */
	static constexpr int kMaxStreams = 8;
	/* A page costs 2 (its stream and the stats poll); this leaves the streams room plus a burst of page loads. */
	static constexpr int kMaxConnections = 32;
	/* A token shorter than this could be guessed by asking; 16 URL-safe characters are 96 bits. */
	static constexpr std::size_t kMinTokenLength = 16;

	/* The address to bind: an IP literal or "localhost" (127.0.0.1). */
	std::string host = "127.0.0.1";
	/* 0 picks a free port (tests); port() tells which. */
	uint16_t port = 0;
	/*
	 * More names a Host header may carry, "name" (then with the bound port)
	 * or "name:port" (a reverse proxy's); the bound address itself, and
	 * "localhost" on loopback, are always accepted.
	 */
	std::vector<std::string> allowedHosts;
	/* When set, every request must carry it (?token= or the cookie the page sets); required off loopback. */
	std::optional<std::string> token;
	/* The stream's frame rate cap: JPEG encoding costs the playout thread ~2 ms per 512x512 frame. */
	double maxFps = 15;
	int jpegQuality = 80;
	std::chrono::milliseconds requestTimeout = kRequestTimeout;
	std::chrono::milliseconds streamStallTimeout = kStreamStallTimeout;
	int maxStreams = kMaxStreams;
	int maxConnections = kMaxConnections;
};

/* What the server did so far (a snapshot, for tests and the daemon's logs). */
struct HttpPreviewCounters {
	int connections = 0;
	int streams = 0;
	uint64_t accepted = 0;
	/* 200 answers: pages, /stats.json polls, streams started. */
	uint64_t pagesServed = 0;
	uint64_t statsServed = 0;
	uint64_t streamsServed = 0;
	/* Closed to make room for a newer client (the oldest idle one, or the stream that took a frame longest ago). */
	uint64_t evicted = 0;
	/* Closed by the request timeout or the stream stall timeout. */
	uint64_t timedOut = 0;
	/* 421: the Host header named somebody else (DNS rebinding, or a misconfigured proxy). */
	uint64_t misdirected = 0;
	/* 403: token missing or wrong. */
	uint64_t forbidden = 0;
	/* 400/431: unparsable, no Host, head too large. */
	uint64_t malformed = 0;
};

/*
 * Serves GET / (an HTML page: an <img> of the stream and the counters,
 * polled from /stats.json every second), /stream.mjpg (multipart/x-mixed-
 * replace of the latest frame as JPEG), /stats.json (the last updateStats()
 * text, "{}" before any) and 404 for anything else; 405 for other methods.
 *
 * Every request is checked, in this order: parsable with a head of at most
 * kMaxRequestHeadBytes (else 400, or 431); exactly one Host header (else
 * 400); the Host names this server (else 421, so a DNS-rebinding page gets
 * nothing): the address the connection came in on with the bound port,
 * "localhost:PORT" on loopback, or one of allowedHosts; the token, if set,
 * as ?token= or the facewire_token cookie, compared in constant time (else
 * 403). Limits (HttpPreviewConfig): a request head must arrive within
 * requestTimeout; a stream whose socket takes no part for streamStallTimeout
 * is closed; past maxStreams a new stream closes the one that last took a
 * frame longest ago, past maxConnections a new connection closes the oldest
 * one waiting for a request, so idle clients can never lock viewers out.
 *
 * Threads: the first open() starts one thread running an io_context the
 * sink owns (Boost.Asio, async, no thread per client); close() stops it and
 * joins. open() again without close() (a new session of another size) keeps
 * the server and its viewers: the page and the stream keep the first size
 * and later frames are letterboxed into it. open() and close() come from one
 * thread; write() and updateStats() from it or another, never during open()
 * or close(). write() encodes at most maxFps frames per second, and only
 * while a stream client is connected, then posts the JPEG to the server
 * thread, where each stream is sent the latest JPEG when its previous part
 * is done (latest frame wins: a slow client skips frames and never blocks
 * write()).
 */
class HttpPreviewSink : public FrameSink
{
public:
	explicit HttpPreviewSink(HttpPreviewConfig config);
	~HttpPreviewSink() override;
	HttpPreviewSink(const HttpPreviewSink &) = delete;
	HttpPreviewSink &operator=(const HttpPreviewSink &) = delete;

	std::string open(cv::Size size, double fps) override;
	bool write(const cv::Mat &bgr, int64_t frame) override;
	void close() override;
	std::string describe() const override;
	void updateStats(const std::string &json) override;
	/* Binds and serves at once, before any session, so that nobody else can take the port meanwhile. */
	std::string start() override;

	/* The bound port, after open(). */
	uint16_t port() const;
	/* JPEG frames encoded so far. */
	int64_t framesEncoded() const;
	HttpPreviewCounters counters() const;

	/* True for 127.0.0.0/8, ::1 and "localhost". */
	static bool isLoopbackHost(const std::string &host);
	/* Why this config cannot serve (bad address, host name or token; no token off loopback), or empty. */
	static std::string validate(const HttpPreviewConfig &config);

private:
	class Server;
	HttpPreviewConfig config_;
	std::unique_ptr<Server> server_;
	/* The size of the first open(): the page's and the stream's for as long as the server runs. */
	cv::Size outputSize_;
	cv::Mat letterboxed_;
	std::vector<unsigned char> encodeBuf_;
	std::chrono::steady_clock::time_point lastEncode_{};
	/* Counters given before open(). */
	std::string pendingStats_ = "{}";
};

} /* namespace facewire::receiver */
