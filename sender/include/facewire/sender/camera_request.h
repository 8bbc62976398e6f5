/* SPDX-License-Identifier: MIT */
/* CameraRequest: the capture mode a user asks a camera for; every field may be left unset. */
#pragma once

#include <cstdint>
#include <optional>

#include <opencv2/core/types.hpp>

namespace facewire::sender {

/* Used when the request leaves the size unset: enough for landmarks, cheap to analyse. */
inline constexpr int kDefaultCameraWidth = 640;
inline constexpr int kDefaultCameraHeight = 480;
/* Used when the request leaves the rate unset. */
inline constexpr double kDefaultCameraFps = 30.0;

/*
 * What the camera should deliver. The source picks the closest mode the
 * camera has (see chooseV4l2Mode) and logs it; only a pixel format the camera
 * lacks is an error, since the user named it explicitly.
 */
struct CameraRequest {
	std::optional<cv::Size> size; /* unset: kDefaultCameraWidth x kDefaultCameraHeight */
	std::optional<double> fps; /* unset: kDefaultCameraFps */
	/* A V4L2 / libcamera fourcc: YUYV, NV12 or MJPG (common::kFourcc*); unset: the source chooses. */
	std::optional<uint32_t> pixelFormat;
};

} /* namespace facewire::sender */
