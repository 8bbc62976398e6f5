/* SPDX-License-Identifier: MIT */
/* HttpPreviewSink: the preview's HTTP/1.1 server on Boost.Beast, with its own io_context and thread. */
#include "facewire/receiver/http_preview_sink.h"

/*
 * Boost 1.74's Asio puts its customisation-point objects in global
 * namespaces (asio_query_fn, asio_execution_execute_fn, ...) that the
 * standalone Asio the rest of facewire uses defines too, with other
 * contents: two such translation units in one binary break the one
 * definition rule (unoptimised builds emit both flavours'
 * static_instance<impl>::instance under one symbol). Boost 1.75 renamed
 * them boost_asio_*; these defines do the same for 1.74. They must come
 * before any Boost.Asio header, and this file must never include
 * standalone Asio (the two cannot share a translation unit at all).
 */
#include <boost/version.hpp>
#if BOOST_VERSION < 107500
#define asio_execution_bulk_execute_fn boost_asio_execution_bulk_execute_fn
#define asio_execution_connect_fn boost_asio_execution_connect_fn
#define asio_execution_execute_fn boost_asio_execution_execute_fn
#define asio_execution_schedule_fn boost_asio_execution_schedule_fn
#define asio_execution_set_done_fn boost_asio_execution_set_done_fn
#define asio_execution_set_error_fn boost_asio_execution_set_error_fn
#define asio_execution_set_value_fn boost_asio_execution_set_value_fn
#define asio_execution_start_fn boost_asio_execution_start_fn
#define asio_execution_submit_fn boost_asio_execution_submit_fn
#define asio_prefer_fn boost_asio_prefer_fn
#define asio_query_fn boost_asio_query_fn
#define asio_require_concept_fn boost_asio_require_concept_fn
#define asio_require_fn boost_asio_require_fn
#endif
#ifndef BOOST_ASIO_NO_DEPRECATED
#define BOOST_ASIO_NO_DEPRECATED
#endif
/* Beast's string_view as std::string_view (this is the only file that includes Beast, so all agree). */
#ifndef BOOST_BEAST_USE_STD_STRING_VIEW
#define BOOST_BEAST_USE_STD_STRING_VIEW
#endif

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>

#if defined(ASIO_VERSION)
#error "standalone Asio and Boost.Asio 1.74 cannot share a translation unit"
#endif

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <charconv>
#include <mutex>
#include <string_view>
#include <thread>
#include <utility>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "facewire/common/letterbox.h"
#include "facewire/common/log.h"
#include "facewire/common/log_rate_limiter.h"

namespace facewire::receiver {

namespace {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;
using ErrorCode = boost::system::error_code;
using Request = http::request<http::empty_body>;

constexpr char kBoundary[] = "facewireframe";
constexpr std::string_view kTokenCookie = "facewire_token";
/* After an accept error (out of file descriptors), wait this long before the next accept instead of spinning. */
constexpr std::chrono::milliseconds kAcceptRetry{ 100 };

std::string lower(std::string_view s)
{
	std::string out(s);
	std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return std::tolower(c); });
	return out;
}

/* RFC 3986 unreserved characters: a token made of them needs no escaping in a URL, a cookie or HTML. */
bool isUnreserved(char c)
{
	return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.' || c == '_' || c == '~';
}

/* Time depends on the expected token's length only, never on where the first difference is. */
bool constantTimeEquals(std::string_view given, std::string_view expected)
{
	volatile unsigned char diff = given.size() == expected.size() ? 0 : 1;
	for (std::size_t i = 0; i < expected.size(); ++i) {
		const char g = i < given.size() ? given[i] : '\0';
		diff = diff | static_cast<unsigned char>(g ^ expected[i]);
	}
	return diff == 0;
}

/* A Host header value or an allowed-host entry: lowercase name (IPv6 without its brackets) and port. */
struct HostPort {
	std::string name;
	bool bracketed = false;
	uint16_t port = 0;
};

/* "name", "name:port", "[v6]" or "[v6]:port"; a missing port is defaultPort. Nothing else parses. */
std::optional<HostPort> parseHostPort(std::string_view s, uint16_t defaultPort)
{
	HostPort hp;
	std::string_view port;
	if (!s.empty() && s.front() == '[') {
		const auto close = s.find(']');
		if (close == std::string_view::npos)
			return std::nullopt;
		hp.name = lower(s.substr(1, close - 1));
		hp.bracketed = true;
		const std::string_view rest = s.substr(close + 1);
		if (!rest.empty()) {
			if (rest.front() != ':')
				return std::nullopt;
			port = rest.substr(1);
			if (port.empty())
				return std::nullopt;
		}
		ErrorCode ec;
		(void)net::ip::make_address_v6(hp.name, ec);
		if (ec)
			return std::nullopt;
	} else {
		const auto colon = s.find(':');
		hp.name = lower(s.substr(0, colon));
		if (colon != std::string_view::npos) {
			port = s.substr(colon + 1);
			if (port.empty())
				return std::nullopt;
		}
		if (hp.name.empty() ||
		    !std::all_of(hp.name.begin(), hp.name.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-'; }))
			return std::nullopt;
	}
	hp.port = defaultPort;
	if (!port.empty()) {
		unsigned value = 0;
		const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
		if (ec != std::errc() || end != port.data() + port.size() || value == 0 || value > 65535)
			return std::nullopt;
		hp.port = static_cast<uint16_t>(value);
	}
	return hp;
}

/* An IPv4 address that arrived on a dual-stack socket as ::ffff:a.b.c.d, back to a.b.c.d. */
net::ip::address unmapped(const net::ip::address &a)
{
	if (a.is_v6() && a.to_v6().is_v4_mapped())
		return net::ip::make_address_v4(net::ip::v4_mapped, a.to_v6());
	return a;
}

std::string urlHost(const std::string &host)
{
	return host.find(':') != std::string::npos ? "[" + host + "]" : host;
}

/* The value of ?key= in a request target (no percent-decoding: tokens are unreserved characters). */
std::optional<std::string_view> queryParam(std::string_view target, std::string_view key)
{
	const auto q = target.find('?');
	if (q == std::string_view::npos)
		return std::nullopt;
	std::string_view query = target.substr(q + 1);
	while (!query.empty()) {
		const auto amp = query.find('&');
		const std::string_view item = query.substr(0, amp);
		if (item.size() > key.size() && item.substr(0, key.size()) == key && item[key.size()] == '=')
			return item.substr(key.size() + 1);
		if (amp == std::string_view::npos)
			break;
		query.remove_prefix(amp + 1);
	}
	return std::nullopt;
}

std::optional<std::string_view> cookieValue(std::string_view cookies, std::string_view name)
{
	while (!cookies.empty()) {
		const auto semi = cookies.find(';');
		std::string_view item = cookies.substr(0, semi);
		while (!item.empty() && item.front() == ' ')
			item.remove_prefix(1);
		if (item.size() > name.size() && item.substr(0, name.size()) == name && item[name.size()] == '=')
			return item.substr(name.size() + 1);
		if (semi == std::string_view::npos)
			break;
		cookies.remove_prefix(semi + 1);
	}
	return std::nullopt;
}

/* A client's text for a log line: printable ASCII only, at most 100 characters. */
std::string printable(std::string_view s)
{
	std::string out(s.substr(0, 100));
	for (char &c : out)
		if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e)
			c = '?';
	return out;
}

std::string htmlEscape(std::string_view s)
{
	std::string out;
	out.reserve(s.size());
	for (char c : s) {
		switch (c) {
		case '<': out += "&lt;"; break;
		case '>': out += "&gt;"; break;
		case '&': out += "&amp;"; break;
		case '"': out += "&quot;"; break;
		case '\'': out += "&#39;"; break;
		default: out += c;
		}
	}
	return out;
}

/*
 * The stream is a plain <img src> in the markup: set from a script after
 * load, headless Chromium (and a page saved or screenshotted early) showed
 * an empty box. The counters come only from /stats.json, once at once and
 * then every second, so what the page shows is what the daemon last pushed.
 * `query` is "" or "?token=..." (unreserved characters only).
 */
std::string indexPage(cv::Size size, const std::string &query)
{
	const std::string q = htmlEscape(query);
	return fmt::format(R"(<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>facewire receiver</title>
<style>
body{{font-family:sans-serif;background:#222;color:#eee;margin:1em}}
main{{display:flex;flex-wrap:wrap;gap:1em;align-items:flex-start}}
#stream{{display:block;background:#000;max-width:100%;height:auto}}
table{{border-collapse:collapse;font-size:.9em}}td{{padding:.1em .6em;border-bottom:1px solid #444}}
td:last-child{{text-align:right;font-family:monospace}}
</style></head>
<body><h1>facewire receiver</h1>
<main>
<img id="stream" src="/stream.mjpg{q}"{wh} alt="live preview">
<section><h2>Counters</h2><table id="counters"><tbody><tr><td>waiting for the receiver's counters</td></tr></tbody></table></section>
</main>
<script>
const statsUrl = '/stats.json{q}';
function rows(prefix, value, out) {{
  if (value !== null && typeof value === 'object' && !Array.isArray(value)) {{
    for (const [k, v] of Object.entries(value)) rows(prefix ? prefix + '.' + k : k, v, out);
  }} else {{
    out.push([prefix, typeof value === 'number' ? String(value) : JSON.stringify(value)]);
  }}
}}
function show(stats) {{
  const out = [];
  rows('', stats, out);
  const body = document.createElement('tbody');
  for (const [k, v] of out) {{
    const tr = body.insertRow();
    tr.insertCell().textContent = k;
    tr.insertCell().textContent = v;
  }}
  if (out.length === 0) body.insertRow().insertCell().textContent = 'no counters yet';
  const table = document.getElementById('counters');
  table.replaceChild(body, table.tBodies[0]);
}}
async function refresh() {{
  try {{
    const r = await fetch(statsUrl, {{cache: 'no-store'}});
    if (r.ok) show(await r.json());
  }} catch (e) {{}}
}}
refresh();
setInterval(refresh, 1000);
</script></body></html>
)",
			   fmt::arg("q", q),
			   /* Before the first session the size is not known yet: the picture takes its own. */
			   fmt::arg("wh", size.width > 0 ? fmt::format(R"( width="{}" height="{}")", size.width, size.height)
							  : std::string()));
}

/* Scripts only from the page itself, nothing fetched from elsewhere, never framed by another site. */
constexpr char kPagePolicy[] = "default-src 'none'; img-src 'self'; connect-src 'self'; style-src 'unsafe-inline'; "
			       "script-src 'unsafe-inline'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'";

} /* namespace */

class HttpPreviewSink::Server
{
public:
	class Connection;

	Server(const HttpPreviewConfig &config, cv::Size size)
		: config_(config), width_(size.width), height_(size.height), acceptor_(io_), acceptRetry_(io_)
	{
	}

	~Server() { stop(); }

	Server(const Server &) = delete;
	Server &operator=(const Server &) = delete;

	std::string start(const net::ip::address &addr);
	void stop();

	/* From the writer's thread. */
	void publish(std::shared_ptr<const std::string> jpeg);

	void setStats(const std::string &json)
	{
		auto text = std::make_shared<const std::string>(json);
		std::lock_guard lock(statsMutex_);
		stats_ = std::move(text);
	}

	std::shared_ptr<const std::string> stats() const
	{
		std::lock_guard lock(statsMutex_);
		return stats_;
	}

	HttpPreviewCounters counters() const
	{
		std::lock_guard lock(countersMutex_);
		return counters_;
	}

	uint16_t port() const { return port_; }
	int streamCount() const { return streams_.load(); }
	int64_t framesEncoded() const { return encoded_.load(); }
	void countEncoded() { ++encoded_; }

private:
	void accept();
	void onAccept(const ErrorCode &ec, tcp::socket socket);
	void makeRoomForConnection();
	void makeRoomForStream(const Connection *newcomer);
	void remove(const Connection *connection);
	bool hostAllowed(std::string_view header, const net::ip::address &local) const;
	bool tokenAccepted(const Request &request) const;

	void bump(uint64_t HttpPreviewCounters::*field)
	{
		std::lock_guard lock(countersMutex_);
		++(counters_.*field);
	}

	/* After any connection comes, goes or starts streaming. */
	void recount();

	/* Whoever can connect can make us log: one line per window per kind, with a count of the rest. */
	template <typename... Args>
	void logLimited(common::LogRateLimiter &limiter, spdlog::level::level_enum level,
			fmt::format_string<Args...> format, Args &&...args)
	{
		uint64_t suppressed = 0;
		if (!limiter.allow(Clock::now(), suppressed))
			return;
		std::string line = fmt::format(format, std::forward<Args>(args)...);
		if (suppressed > 0)
			line += fmt::format(" ({} more like it not logged)", suppressed);
		FW_LOG(Sink, log, level, "preview: {}", line);
	}

	const HttpPreviewConfig config_;
	/* The page's picture size: set once, by the sink's thread, when the first session opens it. */
	std::atomic<int> width_, height_;

public:
	void setSize(cv::Size size)
	{
		width_ = size.width;
		height_ = size.height;
	}
	cv::Size size() const { return { width_.load(), height_.load() }; }

private:
	/* Declared before everything that holds its objects, so it is destroyed last. */
	net::io_context io_;
	tcp::acceptor acceptor_;
	net::steady_timer acceptRetry_;
	std::thread thread_;
	uint16_t port_ = 0;
	/* allowedHosts parsed, with the bound port where none was given. */
	std::vector<HostPort> allowed_;
	std::atomic<int> streams_{ 0 };
	std::atomic<int64_t> encoded_{ 0 };

	mutable std::mutex statsMutex_;
	std::shared_ptr<const std::string> stats_ = std::make_shared<const std::string>("{}");
	mutable std::mutex countersMutex_;
	HttpPreviewCounters counters_;

	/* Server thread only. Oldest first. */
	std::vector<std::shared_ptr<Connection>> connections_;
	std::shared_ptr<const std::string> latest_;
	uint64_t latestSeq_ = 0;
	bool stopping_ = false;
	common::LogRateLimiter refusedLog_;
	common::LogRateLimiter churnLog_;
};

/*
 * One client socket through its states: Reading a request head (request
 * timeout armed), Responding (same timeout for the client to take the
 * answer), then Reading again (keep-alive) or Draining (our side shut, the
 * rest of what the client sent read and dropped so the answer is not lost to
 * a reset), or Streaming (parts written as frames come, the stall timeout
 * armed while one is in flight, reads only to notice the client leaving).
 * Every handler holds a shared_ptr to the connection; the server's list
 * holds one too until close().
 */
class HttpPreviewSink::Server::Connection : public std::enable_shared_from_this<Connection>
{
public:
	enum class State { Reading, Responding, Draining, Streaming, Closed };

	Connection(Server &server, tcp::socket socket)
		: server_(server), socket_(std::move(socket)), timer_(server.io_),
		  buffer_(2 * HttpPreviewConfig::kMaxRequestHeadBytes), since_(Clock::now())
	{
		ErrorCode ec;
		local_ = unmapped(socket_.local_endpoint(ec).address());
		const auto remote = socket_.remote_endpoint(ec);
		peer_ = ec ? std::string("?") : fmt::format("{}:{}", unmapped(remote.address()).to_string(), remote.port());
	}

	void start() { readRequest(); }

	State state() const { return state_; }
	Clock::time_point since() const { return since_; }
	Clock::time_point lastProgress() const { return lastProgress_; }
	const std::string &peer() const { return peer_; }

	/* Closes the socket and leaves the server's list (idempotent). */
	void close()
	{
		if (state_ == State::Closed)
			return;
		/* The server's list may hold the last reference. */
		auto self = shared_from_this();
		state_ = State::Closed;
		disarm();
		ErrorCode ec;
		socket_.shutdown(tcp::socket::shutdown_both, ec);
		socket_.close(ec);
		server_.remove(this);
	}

	/* Sends the newest JPEG if the previous part is done and this one was not sent yet. */
	void sendLatest()
	{
		if (state_ != State::Streaming || writing_ || !server_.latest_ || sentSeq_ == server_.latestSeq_)
			return;
		part_ = server_.latest_;
		sentSeq_ = server_.latestSeq_;
		partHead_ = fmt::format("--{}\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\n\r\n", kBoundary,
					part_->size());
		const std::array<net::const_buffer, 3> buffers = { net::buffer(partHead_), net::buffer(*part_),
								   net::buffer("\r\n", 2) };
		writing_ = true;
		arm(server_.config_.streamStallTimeout);
		auto self = shared_from_this();
		net::async_write(socket_, buffers, [self](const ErrorCode &ec, std::size_t) { self->onPartWritten(ec); });
	}

private:
	void setState(State state)
	{
		state_ = state;
		since_ = Clock::now();
	}

	/* One timer per connection; the generation tells a stale expiry (already queued when re-armed) from a live one. */
	void arm(std::chrono::milliseconds after)
	{
		const uint64_t generation = ++timerGeneration_;
		timer_.expires_after(after);
		auto self = shared_from_this();
		timer_.async_wait([self, generation](const ErrorCode &ec) {
			if (!ec && generation == self->timerGeneration_)
				self->onTimeout();
		});
	}

	void disarm()
	{
		++timerGeneration_;
		timer_.cancel();
	}

	void onTimeout()
	{
		if (state_ == State::Closed)
			return;
		if (state_ != State::Draining) {
			server_.bump(&HttpPreviewCounters::timedOut);
			server_.logLimited(server_.churnLog_, spdlog::level::debug, "{}: closed after {} ms {}", peer_,
					   (state_ == State::Streaming ? server_.config_.streamStallTimeout
								       : server_.config_.requestTimeout)
						   .count(),
					   state_ == State::Streaming ? "without taking a frame" : "without a whole request");
		}
		close();
	}

	void readRequest()
	{
		setState(State::Reading);
		parser_.emplace();
		parser_->header_limit(static_cast<std::uint32_t>(HttpPreviewConfig::kMaxRequestHeadBytes));
		/* A GET has no body; any is an error rather than something to buffer. */
		parser_->body_limit(0);
		arm(server_.config_.requestTimeout);
		auto self = shared_from_this();
		http::async_read(socket_, buffer_, *parser_,
				 [self](const ErrorCode &ec, std::size_t) { self->onRequest(ec); });
	}

	void onRequest(const ErrorCode &ec)
	{
		if (state_ == State::Closed)
			return;
		disarm();
		if (ec == http::error::header_limit || ec == http::error::buffer_overflow) {
			server_.bump(&HttpPreviewCounters::malformed);
			respondError(http::status::request_header_fields_too_large, "request head too large\n");
			return;
		}
		if (ec && ec.category() == http::make_error_code(http::error::bad_target).category() &&
		    ec != http::error::end_of_stream && ec != http::error::partial_message) {
			server_.bump(&HttpPreviewCounters::malformed);
			respondError(http::status::bad_request, "bad request\n");
			return;
		}
		if (ec) {
			/* The client went away (or closed between requests). */
			close();
			return;
		}
		handle(parser_->get());
	}

	void handle(const Request &request)
	{
		if (request.version() != 10 && request.version() != 11) {
			server_.bump(&HttpPreviewCounters::malformed);
			respondError(http::status::bad_request, "bad request: HTTP/1.1 only\n");
			return;
		}
		/* Without a Host there is nothing to check against DNS rebinding: refuse. */
		if (request.count(http::field::host) != 1 || request[http::field::host].empty()) {
			server_.bump(&HttpPreviewCounters::malformed);
			respondError(http::status::bad_request, "bad request: exactly one Host header\n");
			return;
		}
		const std::string_view host = request[http::field::host];
		if (!server_.hostAllowed(host, local_)) {
			server_.bump(&HttpPreviewCounters::misdirected);
			server_.logLimited(server_.refusedLog_, spdlog::level::warn,
					   "{}: 421 for Host '{}' (not this server; add host= to the sink to allow a name)",
					   peer_, printable(host));
			respondError(http::status::misdirected_request, "misdirected request\n");
			return;
		}
		const std::string_view target = request.target();
		if (target.empty() || target.front() != '/') {
			server_.bump(&HttpPreviewCounters::malformed);
			respondError(http::status::bad_request, "bad request: origin-form target only\n");
			return;
		}
		if (request.method() != http::verb::get) {
			respondError(http::status::method_not_allowed, "only GET\n");
			return;
		}
		if (!server_.tokenAccepted(request)) {
			server_.bump(&HttpPreviewCounters::forbidden);
			server_.logLimited(server_.refusedLog_, spdlog::level::warn, "{}: 403 (token missing or wrong)",
					   peer_);
			respondError(http::status::forbidden, "forbidden\n");
			return;
		}
		const std::string_view path = target.substr(0, target.find('?'));
		const bool keepAlive = request.keep_alive();
		if (path == "/" || path == "/index.html") {
			server_.bump(&HttpPreviewCounters::pagesServed);
			const std::string query = server_.config_.token ? "?token=" + *server_.config_.token : "";
			respond(http::status::ok, "text/html; charset=utf-8", indexPage(server_.size(), query), keepAlive,
				true);
		} else if (path == "/stats.json") {
			server_.bump(&HttpPreviewCounters::statsServed);
			respond(http::status::ok, "application/json", *server_.stats(), keepAlive, false);
		} else if (path == "/stream.mjpg") {
			server_.bump(&HttpPreviewCounters::streamsServed);
			startStream();
		} else {
			respond(http::status::not_found, "text/plain; charset=utf-8", "not found\n", keepAlive, false);
		}
	}

	void setCommonHeaders(http::response_header<> &header)
	{
		header.set(http::field::server, "facewire");
		header.set(http::field::cache_control, "no-store");
		header.set("X-Content-Type-Options", "nosniff");
		/* The token rides in URLs: never let it leave in a Referer. */
		header.set("Referrer-Policy", "no-referrer");
	}

	void respond(http::status status, std::string_view type, std::string body, bool keepAlive, bool page)
	{
		setState(State::Responding);
		response_.emplace(status, parser_->get().version());
		setCommonHeaders(response_->base());
		response_->set(http::field::content_type, type);
		if (page) {
			response_->set("Content-Security-Policy", kPagePolicy);
			response_->set("X-Frame-Options", "DENY");
			if (server_.config_.token)
				response_->set(http::field::set_cookie,
					       fmt::format("{}={}; Path=/; HttpOnly; SameSite=Strict", kTokenCookie,
							   *server_.config_.token));
		}
		if (status == http::status::method_not_allowed)
			response_->set(http::field::allow, "GET");
		response_->keep_alive(keepAlive);
		response_->body() = std::move(body);
		response_->prepare_payload();
		arm(server_.config_.requestTimeout);
		auto self = shared_from_this();
		http::async_write(socket_, *response_, [self, keepAlive](const ErrorCode &ec, std::size_t) {
			if (self->state_ == State::Closed)
				return;
			self->disarm();
			if (ec)
				self->close();
			else if (keepAlive)
				self->readRequest();
			else
				self->drain();
		});
	}

	/* Refusals close the connection: whoever sent something wrong gets no second try on it. */
	void respondError(http::status status, std::string_view text)
	{
		if (!parser_ || !parser_->is_header_done())
			parser_.emplace();
		respond(status, "text/plain; charset=utf-8", std::string(text), false, false);
	}

	/* Shut our side, then read and drop until the client closes (or the request timeout): closing with unread input would reset the connection and lose the answer. */
	void drain()
	{
		setState(State::Draining);
		ErrorCode ec;
		socket_.shutdown(tcp::socket::shutdown_send, ec);
		arm(server_.config_.requestTimeout);
		discardUntilClosed();
	}

	void discardUntilClosed()
	{
		auto self = shared_from_this();
		socket_.async_read_some(net::buffer(scratch_), [self](const ErrorCode &ec, std::size_t) {
			if (self->state_ == State::Closed)
				return;
			if (ec)
				self->close();
			else
				self->discardUntilClosed();
		});
	}

	void startStream()
	{
		server_.makeRoomForStream(this);
		setState(State::Streaming);
		lastProgress_ = since_;
		server_.recount();
		streamHead_.emplace(http::status::ok, parser_->get().version());
		setCommonHeaders(streamHead_->base());
		streamHead_->set(http::field::content_type, fmt::format("multipart/x-mixed-replace; boundary={}", kBoundary));
		streamHead_->set(http::field::pragma, "no-cache");
		/* No length: the body is every frame from now on, delimited by the connection's end. */
		streamHead_->keep_alive(false);
		serializer_.emplace(*streamHead_);
		writing_ = true;
		arm(server_.config_.streamStallTimeout);
		auto self = shared_from_this();
		http::async_write_header(socket_, *serializer_, [self](const ErrorCode &ec, std::size_t) {
			self->onPartWritten(ec);
		});
		/* The client says nothing more; a read completes only when it goes away. */
		discardUntilClosed();
	}

	void onPartWritten(const ErrorCode &ec)
	{
		writing_ = false;
		if (state_ == State::Closed)
			return;
		if (ec) {
			close();
			return;
		}
		disarm();
		lastProgress_ = Clock::now();
		sendLatest();
	}

	/* Outlives the connection: the io_context that runs (and, at the end, destroys) its handlers is the server's. */
	Server &server_;
	tcp::socket socket_;
	net::steady_timer timer_;
	beast::flat_buffer buffer_;
	std::optional<http::request_parser<http::empty_body>> parser_;
	std::optional<http::response<http::string_body>> response_;
	std::optional<http::response<http::empty_body>> streamHead_;
	std::optional<http::response_serializer<http::empty_body>> serializer_;
	std::string partHead_;
	std::shared_ptr<const std::string> part_;
	std::array<char, 1024> scratch_;
	net::ip::address local_;
	std::string peer_;
	State state_ = State::Reading;
	/* When the current state began: the age that eviction compares. */
	Clock::time_point since_;
	/* When this stream last finished writing a part (or started): the stream that took a frame longest ago goes first. */
	Clock::time_point lastProgress_{};
	uint64_t timerGeneration_ = 0;
	uint64_t sentSeq_ = 0;
	bool writing_ = false;
};

std::string HttpPreviewSink::Server::start(const net::ip::address &addr)
{
	ErrorCode ec;
	const tcp::endpoint endpoint(addr, config_.port);
	acceptor_.open(endpoint.protocol(), ec);
	if (!ec)
		acceptor_.set_option(tcp::acceptor::reuse_address(true), ec);
	if (!ec)
		acceptor_.bind(endpoint, ec);
	if (!ec)
		acceptor_.listen(net::socket_base::max_listen_connections, ec);
	if (!ec)
		port_ = acceptor_.local_endpoint(ec).port();
	if (ec)
		return ec.message();
	for (const auto &entry : config_.allowedHosts)
		if (auto hp = parseHostPort(entry, port_))
			allowed_.push_back(*hp);
	accept();
	thread_ = std::thread([this] { io_.run(); });
	return {};
}

void HttpPreviewSink::Server::stop()
{
	if (!thread_.joinable())
		return;
	net::post(io_, [this] {
		stopping_ = true;
		ErrorCode ec;
		acceptor_.close(ec);
		acceptRetry_.cancel();
		for (const auto &c : std::vector(connections_))
			c->close();
		/* Every operation is cancelled now: run() returns once their handlers have run. */
	});
	thread_.join();
}

void HttpPreviewSink::Server::publish(std::shared_ptr<const std::string> jpeg)
{
	net::post(io_, [this, jpeg = std::move(jpeg)] {
		if (stopping_)
			return;
		latest_ = jpeg;
		++latestSeq_;
		for (const auto &c : std::vector(connections_))
			c->sendLatest();
	});
}

void HttpPreviewSink::Server::accept()
{
	acceptor_.async_accept([this](const ErrorCode &ec, tcp::socket socket) { onAccept(ec, std::move(socket)); });
}

void HttpPreviewSink::Server::onAccept(const ErrorCode &ec, tcp::socket socket)
{
	if (stopping_ || ec == net::error::operation_aborted || !acceptor_.is_open())
		return;
	if (ec) {
		logLimited(churnLog_, spdlog::level::warn, "accept: {}", ec.message());
		acceptRetry_.expires_after(kAcceptRetry);
		acceptRetry_.async_wait([this](const ErrorCode &e) {
			if (!e && !stopping_)
				accept();
		});
		return;
	}
	makeRoomForConnection();
	auto connection = std::make_shared<Connection>(*this, std::move(socket));
	connections_.push_back(connection);
	bump(&HttpPreviewCounters::accepted);
	recount();
	connection->start();
	accept();
}

void HttpPreviewSink::Server::makeRoomForConnection()
{
	if (static_cast<int>(connections_.size()) < config_.maxConnections)
		return;
	/*
	 * The oldest connection waiting for a request (one that never spoke, or
	 * an idle keep-alive the browser reopens when it needs one), then the
	 * oldest being drained or answered. Never a stream: there are at most
	 * maxStreams < maxConnections of them, so something else is always open.
	 */
	const auto rank = [](Connection::State s) {
		switch (s) {
		case Connection::State::Reading: return 0;
		case Connection::State::Draining: return 1;
		case Connection::State::Responding: return 2;
		default: return 3;
		}
	};
	std::shared_ptr<Connection> victim;
	for (const auto &c : connections_) {
		if (!victim || rank(c->state()) < rank(victim->state()) ||
		    (rank(c->state()) == rank(victim->state()) && c->since() < victim->since()))
			victim = c;
	}
	bump(&HttpPreviewCounters::evicted);
	logLimited(churnLog_, spdlog::level::info, "{} connections: closed the oldest idle one ({}) for a new one",
		   config_.maxConnections, victim->peer());
	victim->close();
}

void HttpPreviewSink::Server::makeRoomForStream(const Connection *newcomer)
{
	if (streams_.load() < config_.maxStreams)
		return;
	/* The stream that last finished a part longest ago: stalled first, then the slowest, then the oldest. */
	std::shared_ptr<Connection> victim;
	for (const auto &c : connections_) {
		if (c.get() == newcomer || c->state() != Connection::State::Streaming)
			continue;
		if (!victim || c->lastProgress() < victim->lastProgress())
			victim = c;
	}
	if (!victim)
		return;
	bump(&HttpPreviewCounters::evicted);
	logLimited(churnLog_, spdlog::level::info,
		   "{} streams: closed the one that took a frame longest ago ({}) for a new viewer", config_.maxStreams,
		   victim->peer());
	victim->close();
}

void HttpPreviewSink::Server::remove(const Connection *connection)
{
	const auto it = std::find_if(connections_.begin(), connections_.end(),
				     [connection](const auto &c) { return c.get() == connection; });
	if (it == connections_.end())
		return;
	connections_.erase(it);
	recount();
}

void HttpPreviewSink::Server::recount()
{
	int streams = 0;
	for (const auto &c : connections_)
		streams += c->state() == Connection::State::Streaming;
	streams_ = streams;
	std::lock_guard lock(countersMutex_);
	counters_.connections = static_cast<int>(connections_.size());
	counters_.streams = streams;
}

bool HttpPreviewSink::Server::hostAllowed(std::string_view header, const net::ip::address &local) const
{
	/* A Host without a port means http's 80. */
	const auto hp = parseHostPort(header, 80);
	if (!hp)
		return false;
	for (const auto &a : allowed_)
		if (a.name == hp->name && a.port == hp->port)
			return true;
	if (hp->port != port_)
		return false;
	if (hp->name == "localhost")
		return local.is_loopback();
	/* An address literal cannot be rebound by DNS: accept the one this connection came in on. */
	ErrorCode ec;
	const auto addr = net::ip::make_address(hp->name, ec);
	if (ec || addr.is_v6() != hp->bracketed)
		return false;
	return unmapped(addr) == local;
}

bool HttpPreviewSink::Server::tokenAccepted(const Request &request) const
{
	if (!config_.token)
		return true;
	const std::string &token = *config_.token;
	if (const auto q = queryParam(request.target(), "token"); q && constantTimeEquals(*q, token))
		return true;
	for (auto [it, end] = request.equal_range(http::field::cookie); it != end; ++it)
		if (const auto c = cookieValue(it->value(), kTokenCookie); c && constantTimeEquals(*c, token))
			return true;
	return false;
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
	ErrorCode ec;
	const auto addr = net::ip::make_address(host, ec);
	return !ec && addr.is_loopback();
}

std::string HttpPreviewSink::validate(const HttpPreviewConfig &config)
{
	ErrorCode ec;
	if (config.host != "localhost")
		(void)net::ip::make_address(config.host, ec);
	if (ec)
		return fmt::format("'{}' is not an IP address or localhost", config.host);
	if (config.token) {
		const std::string &t = *config.token;
		if (t.size() < HttpPreviewConfig::kMinTokenLength)
			return fmt::format("the token is {} characters; use at least {} (e.g. head -c 18 /dev/urandom | "
					   "base64 | tr '+/' '-_')",
					   t.size(), HttpPreviewConfig::kMinTokenLength);
		if (!std::all_of(t.begin(), t.end(), isUnreserved))
			return "the token may hold only letters, digits and - . _ ~";
	}
	if (!isLoopbackHost(config.host) && !config.token)
		return fmt::format("'{}' is not a loopback address: anyone who can reach it could watch, so it needs a "
				   "token (token=...)",
				   config.host);
	for (const auto &name : config.allowedHosts)
		if (!parseHostPort(name, 1))
			return fmt::format("bad host name '{}' (NAME or NAME:PORT, letters, digits, - and .; or [IPv6])",
					   name);
	if (config.maxStreams < 1 || config.maxConnections <= config.maxStreams)
		return "need 1 <= maxStreams < maxConnections";
	if (config.requestTimeout.count() <= 0 || config.streamStallTimeout.count() <= 0)
		return "timeouts must be positive";
	if (config.jpegQuality < 1 || config.jpegQuality > 100 || !(config.maxFps > 0))
		return "need a JPEG quality of 1-100 and a positive frame rate";
	return {};
}

std::string HttpPreviewSink::start()
{
	if (server_)
		return {};
	if (std::string err = validate(config_); !err.empty())
		return fmt::format("{}: {}", describe(), err);
	ErrorCode ec;
	const auto addr = net::ip::make_address(config_.host == "localhost" ? "127.0.0.1" : config_.host, ec);
	auto server = std::make_unique<Server>(config_, cv::Size());
	if (std::string err = server->start(addr); !err.empty())
		return fmt::format("{}: cannot listen: {}", describe(), err);
	server->setStats(pendingStats_);
	server_ = std::move(server);
	FW_LOG(Sink, info, "preview on {}/{}", describe(), config_.token ? " (token required: add ?token=...)" : "");
	return {};
}

std::string HttpPreviewSink::open(cv::Size size, double fps)
{
	(void)fps; /* the stream runs at most maxFps, whatever the session's rate */
	if (size.width <= 0 || size.height <= 0)
		return fmt::format("{}: no frame size", describe());
	if (server_ && outputSize_.width <= 0) {
		/* Started early (the port is held from the daemon's start): the first session sets the page's size. */
		outputSize_ = size;
		server_->setSize(size);
		return {};
	}
	if (server_) {
		/* A new session: the viewers stay, the page keeps its size, the frames are letterboxed into it. */
		if (size != outputSize_)
			FW_LOG(Sink, info, "{}: new session of {}x{}, shown letterboxed in the page's {}x{}", describe(),
			       size.width, size.height, outputSize_.width, outputSize_.height);
		return {};
	}
	if (std::string err = validate(config_); !err.empty())
		return fmt::format("{}: {}", describe(), err);
	ErrorCode ec;
	const auto addr = net::ip::make_address(config_.host == "localhost" ? "127.0.0.1" : config_.host, ec);
	auto server = std::make_unique<Server>(config_, size);
	if (std::string err = server->start(addr); !err.empty())
		return fmt::format("{}: cannot listen: {}", describe(), err);
	server->setStats(pendingStats_);
	server_ = std::move(server);
	outputSize_ = size;
	FW_LOG(Sink, info, "preview on {}/{}", describe(), config_.token ? " (token required: add ?token=...)" : "");
	return {};
}

bool HttpPreviewSink::write(const cv::Mat &bgr, int64_t frame)
{
	(void)frame;
	if (!server_ || bgr.empty() || bgr.type() != CV_8UC3)
		return false;
	if (server_->streamCount() == 0)
		return true;
	const auto now = Clock::now();
	const auto minGap = std::chrono::duration<double>(1.0 / config_.maxFps);
	if (server_->framesEncoded() > 0 && now - lastEncode_ < minGap)
		return true;
	lastEncode_ = now;
	const cv::Mat *picture = &bgr;
	if (bgr.size() != outputSize_) {
		common::letterbox(bgr, outputSize_, letterboxed_);
		if (letterboxed_.empty())
			return false;
		picture = &letterboxed_;
	}
	try {
		if (!cv::imencode(".jpg", *picture, encodeBuf_, { cv::IMWRITE_JPEG_QUALITY, config_.jpegQuality }))
			return false;
	} catch (const cv::Exception &e) {
		FW_LOG(Sink, warn, "{}: JPEG encoding: {}", describe(), e.what());
		return false;
	}
	server_->countEncoded();
	server_->publish(std::make_shared<const std::string>(encodeBuf_.begin(), encodeBuf_.end()));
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
	return fmt::format("http://{}:{}", urlHost(config_.host), server_ ? server_->port() : config_.port);
}

void HttpPreviewSink::updateStats(const std::string &json)
{
	if (server_)
		server_->setStats(json);
	pendingStats_ = json;
}

uint16_t HttpPreviewSink::port() const
{
	return server_ ? server_->port() : 0;
}

int64_t HttpPreviewSink::framesEncoded() const
{
	return server_ ? server_->framesEncoded() : 0;
}

HttpPreviewCounters HttpPreviewSink::counters() const
{
	return server_ ? server_->counters() : HttpPreviewCounters{};
}

} /* namespace facewire::receiver */
