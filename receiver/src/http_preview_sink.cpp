/* SPDX-License-Identifier: MIT */
/* HttpPreviewSink: standalone-Asio HTTP/1.1 server for the MJPEG preview, on its own thread. */
#include "facewire/receiver/http_preview_sink.h"

#ifndef ASIO_STANDALONE
#define ASIO_STANDALONE
#endif
#include <asio.hpp>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "facewire/common/log.h"

namespace facewire::receiver {

namespace {

using asio::ip::tcp;

constexpr char kBoundary[] = "facewireframe";

std::string htmlEscape(const std::string &s)
{
	std::string out;
	out.reserve(s.size());
	for (char c : s) {
		switch (c) {
		case '<': out += "&lt;"; break;
		case '>': out += "&gt;"; break;
		case '&': out += "&amp;"; break;
		case '"': out += "&quot;"; break;
		default: out += c;
		}
	}
	return out;
}

/* The counters are embedded as served and then refreshed; the stream is attached after load so the page's load event is not held by a never-ending image. */
std::string indexPage(const std::string &stats, cv::Size size)
{
	return fmt::format(R"(<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>facewire receiver</title>
<style>body{{font-family:sans-serif;background:#222;color:#eee;margin:1em}}
img{{background:#000;max-width:100%}}pre{{background:#333;padding:.5em}}</style></head>
<body><h1>facewire receiver</h1>
<img id="stream" width="{}" height="{}" alt="live preview">
<h2>Counters</h2><pre id="stats">{}</pre>
<script>
window.addEventListener('load', () => {{ document.getElementById('stream').src = '/stream.mjpg'; }});
async function refresh() {{
  try {{
    const r = await fetch('/stats.json', {{cache: 'no-store'}});
    const j = await r.json();
    document.getElementById('stats').textContent = JSON.stringify(j, null, 1);
  }} catch (e) {{}}
}}
setInterval(refresh, 1000);
</script></body></html>
)", size.width, size.height, htmlEscape(stats));
}

} /* namespace */

class HttpPreviewSink::Server
{
public:
	class Session;

	explicit Server(const HttpPreviewConfig &config)
		: config_(config), acceptor_(io_)
	{
	}

	~Server() { stop(); }

	std::string start(const asio::ip::address &addr, cv::Size size)
	{
		size_ = size;
		asio::error_code ec;
		const tcp::endpoint ep(addr, config_.port);
		acceptor_.open(ep.protocol(), ec);
		if (!ec)
			acceptor_.set_option(tcp::acceptor::reuse_address(true), ec);
		if (!ec)
			acceptor_.bind(ep, ec);
		if (!ec)
			acceptor_.listen(kMaxClients, ec);
		if (ec)
			return ec.message();
		port_ = acceptor_.local_endpoint(ec).port();
		accept();
		thread_ = std::thread([this] { io_.run(); });
		return {};
	}

	void stop();

	/* From the writer's thread. */
	void publish(std::shared_ptr<const std::string> jpeg);

	void setStats(const std::string &json)
	{
		std::lock_guard lock(statsMutex_);
		stats_ = json;
	}

	std::string stats()
	{
		std::lock_guard lock(statsMutex_);
		return stats_;
	}

	void accept();

	HttpPreviewConfig config_;
	asio::io_context io_;
	tcp::acceptor acceptor_;
	std::thread thread_;
	cv::Size size_;
	uint16_t port_ = 0;
	std::atomic<int> streamClients_{ 0 };
	std::atomic<int64_t> encoded_{ 0 };
	std::chrono::steady_clock::time_point lastEncode_{};
	std::vector<uchar> encodeBuf_;

	std::mutex statsMutex_;
	std::string stats_ = "{}";

	/* Server thread only. */
	std::set<std::shared_ptr<Session>> sessions_;
	std::shared_ptr<const std::string> latest_;
	uint64_t latestSeq_ = 0;
};

class HttpPreviewSink::Server::Session : public std::enable_shared_from_this<Session>
{
public:
	Session(Server &server, tcp::socket socket)
		: server_(server), socket_(std::move(socket)), timer_(server.io_), request_(kMaxRequestBytes)
	{
	}

	void start()
	{
		auto self = shared_from_this();
		timer_.expires_after(std::chrono::milliseconds(kHeaderTimeoutMs));
		timer_.async_wait([self](const asio::error_code &ec) {
			if (!ec)
				self->finish();
		});
		asio::async_read_until(socket_, request_, "\r\n\r\n",
				       [self](const asio::error_code &ec, std::size_t n) { self->onRequest(ec, n); });
	}

	/* Send the newest JPEG if the previous part is done and this one was not sent yet. */
	void sendLatest()
	{
		if (!streaming_ || writing_ || !server_.latest_ || sentSeq_ == server_.latestSeq_)
			return;
		part_ = server_.latest_;
		sentSeq_ = server_.latestSeq_;
		partHead_ = fmt::format("--{}\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\n\r\n",
					kBoundary, part_->size());
		writing_ = true;
		const std::array<asio::const_buffer, 3> bufs = { asio::buffer(partHead_), asio::buffer(*part_),
								 asio::buffer("\r\n", 2) };
		auto self = shared_from_this();
		asio::async_write(socket_, bufs, [self](const asio::error_code &ec, std::size_t) {
			self->writing_ = false;
			if (ec) {
				self->finish();
				return;
			}
			self->sendLatest();
		});
	}

	/* Closes without touching the server's session set (the server is clearing it). */
	void shutdown()
	{
		asio::error_code ec;
		timer_.cancel();
		socket_.shutdown(tcp::socket::shutdown_both, ec);
		socket_.close(ec);
		if (streaming_) {
			streaming_ = false;
			--server_.streamClients_;
		}
	}

private:
	void finish()
	{
		shutdown();
		server_.sessions_.erase(shared_from_this());
	}

	void onRequest(const asio::error_code &ec, std::size_t n)
	{
		timer_.cancel();
		if (ec == asio::error::not_found) {
			respond("431 Request Header Fields Too Large", "text/plain", "request too large\n");
			return;
		}
		if (ec) {
			finish();
			return;
		}
		const auto begin = asio::buffers_begin(request_.data());
		const std::string head(begin, begin + static_cast<std::ptrdiff_t>(n));
		std::istringstream line(head.substr(0, head.find("\r\n")));
		std::string method, target, version;
		line >> method >> target >> version;
		if (version.rfind("HTTP/1.", 0) != 0) {
			respond("400 Bad Request", "text/plain", "bad request\n");
			return;
		}
		if (method != "GET") {
			respond("405 Method Not Allowed", "text/plain", "only GET\n");
			return;
		}
		target = target.substr(0, target.find('?'));
		if (target == "/" || target == "/index.html")
			respond("200 OK", "text/html; charset=utf-8", indexPage(server_.stats(), server_.size_));
		else if (target == "/stats.json")
			respond("200 OK", "application/json", server_.stats());
		else if (target == "/stream.mjpg")
			startStream();
		else
			respond("404 Not Found", "text/plain", "not found\n");
	}

	void respond(const char *status, const char *type, const std::string &body)
	{
		response_ = fmt::format("HTTP/1.1 {}\r\nContent-Type: {}\r\nContent-Length: {}\r\n"
					"Cache-Control: no-store\r\nConnection: close\r\n\r\n",
					status, type, body.size());
		response_ += body;
		auto self = shared_from_this();
		asio::async_write(socket_, asio::buffer(response_),
				  [self](const asio::error_code &, std::size_t) { self->finish(); });
	}

	void startStream()
	{
		response_ = fmt::format("HTTP/1.1 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary={}\r\n"
					"Cache-Control: no-store\r\nPragma: no-cache\r\nConnection: close\r\n\r\n",
					kBoundary);
		auto self = shared_from_this();
		writing_ = true;
		streaming_ = true;
		++server_.streamClients_;
		asio::async_write(socket_, asio::buffer(response_), [self](const asio::error_code &ec, std::size_t) {
			self->writing_ = false;
			if (ec) {
				self->finish();
				return;
			}
			self->sendLatest();
		});
		/* The client says nothing more; a read completes only when it goes away. */
		asio::async_read(socket_, asio::buffer(sink_), [self](const asio::error_code &, std::size_t) {
			self->finish();
		});
	}

	Server &server_;
	tcp::socket socket_;
	asio::steady_timer timer_;
	asio::streambuf request_;
	std::string response_;
	std::string partHead_;
	std::shared_ptr<const std::string> part_;
	std::array<char, 64> sink_;
	bool streaming_ = false;
	bool writing_ = false;
	uint64_t sentSeq_ = 0;
};

void HttpPreviewSink::Server::stop()
{
	if (!thread_.joinable())
		return;
	asio::post(io_, [this] {
		asio::error_code ec;
		acceptor_.close(ec);
		for (const auto &s : sessions_)
			s->shutdown();
		sessions_.clear();
		io_.stop();
	});
	thread_.join();
}

void HttpPreviewSink::Server::publish(std::shared_ptr<const std::string> jpeg)
{
	asio::post(io_, [this, jpeg = std::move(jpeg)] {
		latest_ = jpeg;
		++latestSeq_;
		for (const auto &s : sessions_)
			s->sendLatest();
	});
}

void HttpPreviewSink::Server::accept()
{
	acceptor_.async_accept([this](const asio::error_code &ec, tcp::socket socket) {
		if (ec == asio::error::operation_aborted || !acceptor_.is_open())
			return;
		if (!ec) {
			if (static_cast<int>(sessions_.size()) >= kMaxClients) {
				auto sock = std::make_shared<tcp::socket>(std::move(socket));
				static const std::string busy =
					"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\nConnection: close\r\n\r\n";
				asio::async_write(*sock, asio::buffer(busy), [sock](const asio::error_code &, std::size_t) {
					asio::error_code e;
					sock->close(e);
				});
			} else {
				auto s = std::make_shared<Session>(*this, std::move(socket));
				sessions_.insert(s);
				s->start();
			}
		}
		accept();
	});
}

HttpPreviewSink::HttpPreviewSink(HttpPreviewConfig config)
	: config_(std::move(config))
{
}

HttpPreviewSink::~HttpPreviewSink()
{
	close();
}

bool HttpPreviewSink::isLoopbackHost(const std::string &host)
{
	if (host == "localhost")
		return true;
	asio::error_code ec;
	const auto addr = asio::ip::make_address(host, ec);
	return !ec && addr.is_loopback();
}

std::string HttpPreviewSink::open(cv::Size size, double fps)
{
	(void)fps;
	if (server_)
		return describe() + ": already open";
	const std::string host = config_.host == "localhost" ? "127.0.0.1" : config_.host;
	asio::error_code ec;
	const auto addr = asio::ip::make_address(host, ec);
	if (ec)
		return fmt::format("{}: host must be an IP address: {}", describe(), ec.message());
	if (!addr.is_loopback() && !config_.allowNonLoopback)
		return fmt::format("{}: refusing a non-loopback address (the preview has no authentication)",
				   describe());
	auto server = std::make_unique<Server>(config_);
	if (std::string err = server->start(addr, size); !err.empty())
		return fmt::format("{}: cannot listen: {}", describe(), err);
	server->setStats(pendingStats_);
	server_ = std::move(server);
	FW_LOG(Sink, info, "preview on http://{}:{}/", config_.host, server_->port_);
	return {};
}

bool HttpPreviewSink::write(const cv::Mat &bgr, int64_t frame)
{
	(void)frame;
	if (!server_ || bgr.type() != CV_8UC3 || bgr.size() != server_->size_)
		return false;
	if (server_->streamClients_.load() == 0)
		return true;
	const auto now = std::chrono::steady_clock::now();
	const auto minGap = std::chrono::duration<double>(1.0 / std::max(config_.maxFps, 0.1));
	if (server_->encoded_.load() > 0 && now - server_->lastEncode_ < minGap)
		return true;
	server_->lastEncode_ = now;
	try {
		if (!cv::imencode(".jpg", bgr, server_->encodeBuf_, { cv::IMWRITE_JPEG_QUALITY, config_.jpegQuality }))
			return false;
	} catch (const cv::Exception &e) {
		FW_LOG(Sink, warn, "{}: JPEG encoding: {}", describe(), e.what());
		return false;
	}
	++server_->encoded_;
	server_->publish(std::make_shared<const std::string>(server_->encodeBuf_.begin(), server_->encodeBuf_.end()));
	return true;
}

void HttpPreviewSink::close()
{
	if (server_)
		server_->stop();
	server_.reset();
}

std::string HttpPreviewSink::describe() const
{
	return fmt::format("http://{}:{}", config_.host, server_ ? server_->port_ : config_.port);
}

void HttpPreviewSink::updateStats(const std::string &json)
{
	if (server_)
		server_->setStats(json);
	else
		pendingStats_ = json;
}

uint16_t HttpPreviewSink::port() const
{
	return server_ ? server_->port_ : 0;
}

int64_t HttpPreviewSink::framesEncoded() const
{
	return server_ ? server_->encoded_.load() : 0;
}

} /* namespace facewire::receiver */
