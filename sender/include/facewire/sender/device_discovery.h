/* SPDX-License-Identifier: MIT */
/* Camera discovery: the V4L2 and libcamera cameras of this machine with their modes, for --list-devices. */
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/types.hpp>

#include "facewire/sender/v4l2_capture_device.h"

namespace facewire::sender {

/* One format at one size (or range of sizes) a camera offers. */
struct CameraMode {
	uint32_t pixelFormat = 0; /* fourcc */
	cv::Size size; /* a range's largest size */
	std::optional<cv::Size> minSize; /* set for a range: any size from minSize to size */
	/* Frame rates at this size, highest first; a range lists its two ends; empty if unknown. */
	std::vector<double> fps;
	bool fpsRange = false; /* fps holds { highest, lowest } of a continuous range */
	bool readable = false; /* facewire can convert this format */
};

struct CameraInfo {
	std::string backend; /* "v4l2" or "libcamera" */
	std::string spec; /* what --input takes: "v4l2:/dev/video0", "libcamera:<id>" */
	std::string name; /* the card or model */
	std::string driver; /* V4L2 driver and bus, or empty */
	/* Set when the camera could not be asked for its modes (permission, busy). */
	std::string note;
	std::vector<CameraMode> modes;
};

/* Opens a V4L2 device node; the real one by default, a fake in tests. */
using CaptureDeviceFactory = std::function<std::unique_ptr<V4l2CaptureDevice>(const std::string &path)>;

/*
 * The capture devices among `devDirectory`/video<N>, in N order: nodes that
 * are not V4L2, not capture (uvcvideo's metadata nodes, outputs such as
 * v4l2loopback's) or gone are left out; one that cannot be opened for lack of
 * permission, or is busy, is listed with a note saying so.
 */
std::vector<CameraInfo> listV4l2Cameras(const std::string &devDirectory = "/dev",
					const CaptureDeviceFactory &factory = {});

/*
 * The cameras libcamera sees, with the formats and sizes of their viewfinder
 * stream; empty when facewire was built without libcamera or none is there.
 * Must not run while a libcamera source is open (libcamera allows one
 * CameraManager per process).
 */
std::vector<CameraInfo> listLibcameraCameras();

/*
 * A readable table: one block per camera, one line per format and size, e.g.
 *   v4l2:/dev/video0  Integrated Camera (uvcvideo, usb-0000:00:14.0-5)
 *       YUYV  640x480     30, 15 fps
 * or "no cameras found (looked in /dev/video* and libcamera)" when empty.
 * Ends with a newline.
 */
std::string formatCameraList(const std::vector<CameraInfo> &cameras);

} /* namespace facewire::sender */
