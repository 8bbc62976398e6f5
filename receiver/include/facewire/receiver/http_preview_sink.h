/* SPDX-License-Identifier: MIT */
/* HttpPreviewSink: a live MJPEG preview page with the receiver's counters, on a tiny HTTP/1.1 server. */
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "facewire/receiver/frame_sink.h"

namespace facewire::receiver {

struct HttpPreviewConfig {
	std::string host = "127.0.0.1";
	/* 0 picks a free port (tests); port() tells which. */
	uint16_t port = 0;
	/* Off: open() refuses any host that is not a loopback address (the preview has no authentication). */
	bool allowNonLoopback = false;
	/* The stream's frame rate cap: JPEG encoding costs the playout thread ~2 ms per 512x512 frame. */
	double maxFps = 15;
	int jpegQuality = 80;
};

/*
 * Serves GET / (an HTML page: the stream and the counters, refreshed from
 * /stats.json every second), /stream.mjpg (multipart/x-mixed-replace of the
 * latest frame as JPEG), /stats.json (the last updateStats() text) and 404
 * for anything else; 405 for other methods. Limits: kMaxClients connections
 * (more get 503), kMaxRequestBytes of request head (more get 431), and
 * kHeaderTimeoutMs to send it (an idle connection cannot hold a slot).
 *
 * Threads: open() starts one thread running an io_context the sink owns;
 * close() stops it and joins. write() runs on the caller's thread: it
 * encodes at most maxFps frames per second, and only while a stream client
 * is connected, then posts the JPEG to the server thread, where each client
 * is sent the latest JPEG when its previous write completes (latest frame
 * wins: a slow client skips frames and never blocks write()).
 */
class HttpPreviewSink : public FrameSink
{
public:
	static constexpr int kMaxClients = 8;
	static constexpr std::size_t kMaxRequestBytes = 8192;
	static constexpr int kHeaderTimeoutMs = 5000;

	explicit HttpPreviewSink(HttpPreviewConfig config);
	~HttpPreviewSink() override;
	HttpPreviewSink(const HttpPreviewSink &) = delete;
	HttpPreviewSink &operator=(const HttpPreviewSink &) = delete;

	std::string open(cv::Size size, double fps) override;
	bool write(const cv::Mat &bgr, int64_t frame) override;
	void close() override;
	std::string describe() const override;
	void updateStats(const std::string &json) override;

	/* The bound port, after open(). */
	uint16_t port() const;
	/* JPEG frames encoded so far (for tests and counters). */
	int64_t framesEncoded() const;

	/* True for 127.0.0.0/8, ::1 and "localhost". */
	static bool isLoopbackHost(const std::string &host);

private:
	class Server;
	HttpPreviewConfig config_;
	std::unique_ptr<Server> server_;
	/* Counters given before open(). */
	std::string pendingStats_ = "{}";
};

} /* namespace facewire::receiver */
