/* SPDX-License-Identifier: MIT */
/* createSink: parses a sink spec and builds the sink. */
#include "facewire/receiver/sink_factory.h"

#include <cerrno>
#include <charconv>
#include <cstring>

#include <sys/stat.h>

#include <fmt/format.h>

#include "facewire/receiver/http_preview_sink.h"
#include "facewire/receiver/png_sink.h"
#include "facewire/receiver/v4l2_device.h"
#include "facewire/receiver/v4l2_sink.h"
#include "facewire/receiver/video_sink.h"
#include "facewire/receiver/y4m_sink.h"

namespace facewire::receiver {

namespace {

using SinkResult = common::Result<std::unique_ptr<FrameSink>, std::string>;

SinkResult fail(const std::string &spec, const std::string &why)
{
	return common::unexpected(fmt::format("--sink {}: {}", spec, why));
}

SinkResult ok(std::unique_ptr<FrameSink> sink)
{
	return SinkResult(std::move(sink));
}

/*
 * rest: HOST:PORT[/][?OPTION[&OPTION...]], HOST possibly [v6]; OPTION is
 * host=NAME[:PORT] (repeatable: more names the Host header may carry) or
 * token=TOKEN (once). Everything else is an error, so a misspelt option
 * never silently leaves the preview open.
 */
SinkResult httpSink(const std::string &spec, const std::string &rest)
{
	const auto question = rest.find('?');
	std::string hostPort = rest.substr(0, question);
	const std::string query = question == std::string::npos ? std::string() : rest.substr(question + 1);
	if (!hostPort.empty() && hostPort.back() == '/')
		hostPort.pop_back();
	std::string host, port;
	if (!hostPort.empty() && hostPort.front() == '[') {
		const auto close = hostPort.find(']');
		if (close == std::string::npos || close + 1 >= hostPort.size() || hostPort[close + 1] != ':')
			return fail(spec, "expected http://[ADDR]:PORT");
		host = hostPort.substr(1, close - 1);
		port = hostPort.substr(close + 2);
	} else {
		const auto colon = hostPort.rfind(':');
		if (colon == std::string::npos)
			return fail(spec, "expected http://HOST:PORT");
		host = hostPort.substr(0, colon);
		port = hostPort.substr(colon + 1);
	}
	if (host.empty())
		return fail(spec, "empty host");
	unsigned value = 0;
	const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
	if (port.empty() || ec != std::errc() || end != port.data() + port.size() || value > 65535)
		return fail(spec, fmt::format("bad port '{}' (0-65535)", port));
	HttpPreviewConfig config;
	config.host = host;
	config.port = static_cast<uint16_t>(value);

	if (question != std::string::npos && query.empty())
		return fail(spec, "empty options after '?'");
	std::size_t at = 0;
	while (at < query.size()) {
		const auto amp = query.find('&', at);
		const std::string option = query.substr(at, amp == std::string::npos ? std::string::npos : amp - at);
		at = amp == std::string::npos ? query.size() : amp + 1;
		const auto eq = option.find('=');
		const std::string key = option.substr(0, eq);
		const std::string val = eq == std::string::npos ? std::string() : option.substr(eq + 1);
		if (key != "host" && key != "token")
			return fail(spec, fmt::format("unknown option '{}' (host=NAME[:PORT], token=TOKEN)", key));
		if (val.empty())
			return fail(spec, fmt::format("option '{}' needs a value ({}=...)", key, key));
		if (key == "host") {
			config.allowedHosts.push_back(val);
		} else {
			if (config.token)
				return fail(spec, "token given twice");
			config.token = val;
		}
	}
	/* Address, names, token and "a token off loopback" are the sink's rules: one place for them. */
	if (std::string why = HttpPreviewSink::validate(config); !why.empty())
		return fail(spec, why);
	return ok(std::make_unique<HttpPreviewSink>(config));
}

} /* namespace */

SinkResult createSink(const std::string &spec)
{
	const auto colon = spec.find(':');
	if (colon == std::string::npos || colon == 0)
		return fail(spec, "expected SCHEME:TARGET with SCHEME one of y4m, video, png, http, v4l2");
	const std::string scheme = spec.substr(0, colon);
	const std::string rest = spec.substr(colon + 1);

	if (scheme == "http") {
		if (rest.rfind("//", 0) != 0)
			return fail(spec, "expected http://HOST:PORT");
		return httpSink(spec, rest.substr(2));
	}
	if (rest.empty())
		return fail(spec, "empty path");
	if (scheme == "y4m")
		return ok(std::make_unique<Y4mSink>(rest));
	if (scheme == "png")
		return ok(std::make_unique<PngSink>(rest));
	if (scheme == "video") {
		if (!VideoSink::encoderArgs(rest))
			return fail(spec, "unknown video extension (use .mp4, .mkv, .mov, .webm or .avi)");
		return ok(std::make_unique<VideoSink>(rest));
	}
	if (scheme == "v4l2") {
		struct stat st;
		if (::stat(rest.c_str(), &st) != 0)
			return fail(spec, fmt::format("no such device: {}", std::strerror(errno)));
		if (!S_ISCHR(st.st_mode))
			return fail(spec, "not a device node (v4l2 needs /dev/videoN of a v4l2loopback output)");
		return ok(std::make_unique<V4l2Sink>(rest, createV4l2Device()));
	}
	if (scheme == "https")
		return fail(spec, "https is not supported; put a TLS reverse proxy in front (host= names it)");
	return fail(spec, fmt::format("unknown sink '{}' (y4m, video, png, http, v4l2)", scheme));
}

} /* namespace facewire::receiver */
