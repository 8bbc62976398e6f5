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

SinkResult httpSink(const std::string &spec, const std::string &rest)
{
	/* rest: HOST:PORT[/], HOST possibly [v6]. */
	std::string hostPort = rest;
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
	if (!HttpPreviewSink::isLoopbackHost(host))
		return fail(spec, fmt::format("'{}' is not a loopback address; the preview has no authentication, "
					      "so it only listens on 127.0.0.1, ::1 or localhost", host));
	HttpPreviewConfig config;
	config.host = host;
	config.port = static_cast<uint16_t>(value);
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
		return fail(spec, "https is not supported; the preview is plain http on loopback");
	return fail(spec, fmt::format("unknown sink '{}' (y4m, video, png, http, v4l2)", scheme));
}

} /* namespace facewire::receiver */
