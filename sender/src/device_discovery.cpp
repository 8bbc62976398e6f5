/* SPDX-License-Identifier: MIT */
/* Camera discovery: the V4L2 and libcamera cameras of this machine with their modes, for --list-devices. */
#include "facewire/sender/device_discovery.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <system_error>

#include <fmt/format.h>

#include "facewire/common/log.h"
#include "facewire/common/pixel_format_conversion.h"

namespace facewire::sender {

namespace fs = std::filesystem;

namespace {

/* N of "videoN", or -1. */
int videoNodeNumber(const std::string &name)
{
	constexpr std::string_view kPrefix = "video";
	if (name.size() <= kPrefix.size() || name.compare(0, kPrefix.size(), kPrefix) != 0)
		return -1;
	int n = 0;
	for (std::size_t i = kPrefix.size(); i < name.size(); ++i) {
		if (!std::isdigit(static_cast<unsigned char>(name[i])) || n > 100000)
			return -1;
		n = n * 10 + (name[i] - '0');
	}
	return n;
}

std::vector<CameraMode> toCameraModes(const std::vector<V4l2FormatModes> &formats)
{
	std::vector<CameraMode> out;
	for (const V4l2FormatModes &f : formats) {
		const uint32_t fourcc = f.format.pixelFormat;
		const bool readable = fourcc == common::kFourccYuyv || fourcc == common::kFourccNv12 ||
				      fourcc == common::kFourccMjpeg;
		for (const V4l2SizeModes &s : f.sizes) {
			CameraMode m;
			m.pixelFormat = f.format.pixelFormat;
			m.readable = readable;
			m.size = { s.size.maxWidth, s.size.maxHeight };
			if (!s.size.discrete())
				m.minSize = cv::Size(s.size.minWidth, s.size.minHeight);
			for (const V4l2FrameIntervalRange &r : s.intervals) {
				const bool discrete = r.min.numerator == r.max.numerator &&
						      r.min.denominator == r.max.denominator;
				if (discrete) {
					if (r.min.fps() > 0)
						m.fps.push_back(r.min.fps());
				} else if (r.min.fps() > 0 && m.fps.empty()) {
					m.fps = { r.min.fps(), r.max.fps() };
					m.fpsRange = true;
					break;
				}
			}
			if (!m.fpsRange)
				std::sort(m.fps.begin(), m.fps.end(), std::greater<double>());
			out.push_back(std::move(m));
		}
		if (f.sizes.empty()) {
			CameraMode m;
			m.pixelFormat = fourcc;
			m.readable = readable;
			out.push_back(m);
		}
	}
	return out;
}

std::string formatFps(const CameraMode &m)
{
	if (m.fps.empty())
		return "rate not listed";
	if (m.fpsRange)
		return fmt::format("{:.4g}-{:.4g} fps", m.fps.back(), m.fps.front());
	std::string s;
	for (double f : m.fps) {
		if (!s.empty())
			s += ", ";
		s += fmt::format("{:.4g}", f);
	}
	return s + " fps";
}

std::string formatSize(const CameraMode &m)
{
	if (m.size.width <= 0)
		return "any size";
	if (m.minSize)
		return fmt::format("{}x{}..{}x{}", m.minSize->width, m.minSize->height, m.size.width, m.size.height);
	return fmt::format("{}x{}", m.size.width, m.size.height);
}

} /* namespace */

std::vector<CameraInfo> listV4l2Cameras(const std::string &devDirectory, const CaptureDeviceFactory &factory)
{
	std::vector<std::pair<int, std::string>> nodes;
	std::error_code ec;
	for (fs::directory_iterator it(devDirectory, ec), end; !ec && it != end; it.increment(ec)) {
		const int n = videoNodeNumber(it->path().filename().string());
		if (n >= 0)
			nodes.emplace_back(n, it->path().string());
	}
	if (ec)
		FW_LOG(Capture, debug, "{}: cannot list: {}", devDirectory, ec.message());
	std::sort(nodes.begin(), nodes.end());

	std::vector<CameraInfo> out;
	for (const auto &[n, path] : nodes) {
		std::unique_ptr<V4l2CaptureDevice> dev = factory ? factory(path) : createV4l2CaptureDevice();
		if (!dev)
			continue;
		CameraInfo info;
		info.backend = "v4l2";
		info.spec = "v4l2:" + path;

		auto caps = dev->open(path);
		if (!caps) {
			const V4l2ErrorKind k = caps.error().kind;
			if (k == V4l2ErrorKind::PermissionDenied || k == V4l2ErrorKind::Busy) {
				info.note = caps.error().message;
				out.push_back(std::move(info));
			} else {
				FW_LOG(Capture, debug, "skipping {}", caps.error().message);
			}
			continue;
		}
		if (auto err = checkCaptureCapability(*caps, path)) {
			FW_LOG(Capture, debug, "skipping {}", err.message);
			dev->close();
			continue;
		}
		info.name = caps->card;
		info.driver = caps->busInfo.empty() ? caps->driver : caps->driver + ", " + caps->busInfo;
		auto modes = enumerateModes(*dev);
		if (modes)
			info.modes = toCameraModes(*modes);
		else
			info.note = modes.error().message;
		dev->close();
		out.push_back(std::move(info));
	}
	return out;
}

#ifndef FACEWIRE_HAVE_LIBCAMERA
std::vector<CameraInfo> listLibcameraCameras()
{
	return {};
}
#endif

std::string formatCameraList(const std::vector<CameraInfo> &cameras)
{
	if (cameras.empty())
		return "no cameras found (looked in /dev/video* and libcamera)\n";

	std::string s;
	for (const CameraInfo &c : cameras) {
		s += c.spec;
		if (!c.name.empty())
			s += "  " + c.name;
		if (!c.driver.empty())
			s += " (" + c.driver + ")";
		s += "\n";
		if (!c.note.empty())
			s += "    " + c.note + "\n";
		for (const CameraMode &m : c.modes) {
			s += fmt::format("    {:<4}  {:<11}  {}{}\n", common::fourccName(m.pixelFormat), formatSize(m),
					 formatFps(m), m.readable ? "" : "  (facewire cannot read this format)");
		}
		if (c.modes.empty() && c.note.empty())
			s += "    no modes listed\n";
	}
	return s;
}

} /* namespace facewire::sender */
