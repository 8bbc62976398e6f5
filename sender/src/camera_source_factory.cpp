/* SPDX-License-Identifier: MIT */
/* Camera sources by name: "v4l2:/dev/videoN", "libcamera:" or "libcamera:ID", for the sender's --input. */
#include "facewire/sender/camera_source_factory.h"

#include <string_view>

#include <fmt/format.h>

#include "facewire/sender/v4l2_capture_device.h"
#include "facewire/sender/v4l2_frame_source.h"
#ifdef FACEWIRE_HAVE_LIBCAMERA
#include "facewire/sender/libcamera_frame_source.h"
#endif

namespace facewire::sender {

namespace {

constexpr std::string_view kV4l2Prefix = "v4l2:";
constexpr std::string_view kLibcameraPrefix = "libcamera:";

bool startsWith(const std::string &s, std::string_view prefix)
{
	return s.size() >= prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}

} /* namespace */

bool isCameraSpec(const std::string &spec)
{
	return startsWith(spec, kV4l2Prefix) || startsWith(spec, kLibcameraPrefix);
}

common::Result<std::unique_ptr<FrameSource>, std::string> openCameraSource(const std::string &spec,
									  const CameraRequest &request)
{
	if (startsWith(spec, kV4l2Prefix)) {
		const std::string path = spec.substr(kV4l2Prefix.size());
		if (path.empty())
			return common::unexpected(fmt::format("{}: needs a device path, e.g. v4l2:/dev/video0", spec));
		auto src = V4l2FrameSource::open(path, request, createV4l2CaptureDevice());
		if (!src)
			return common::unexpected(src.error());
		return std::unique_ptr<FrameSource>(std::move(*src));
	}
	if (startsWith(spec, kLibcameraPrefix)) {
#ifdef FACEWIRE_HAVE_LIBCAMERA
		auto src = LibcameraFrameSource::open(spec.substr(kLibcameraPrefix.size()), request);
		if (!src)
			return common::unexpected(src.error());
		return std::unique_ptr<FrameSource>(std::move(*src));
#else
		return common::unexpected(fmt::format("{}: this facewire was built without libcamera "
						      "(install libcamera-dev and rebuild)",
						      spec));
#endif
	}
	return common::unexpected(fmt::format("{}: not a camera; use v4l2:/dev/videoN, libcamera: or libcamera:ID",
					      spec));
}

} /* namespace facewire::sender */
