/* SPDX-License-Identifier: MIT */
/* V4l2Device: the few V4L2 output-device calls the webcam sink needs, behind an interface with a fake. */
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "facewire/common/result.h"

namespace facewire::receiver {

/* The part of struct v4l2_pix_format the sink negotiates. */
struct V4l2Format {
	uint32_t pixelFormat = 0; /* a V4L2_PIX_FMT_* fourcc */
	int width = 0;
	int height = 0;
	uint32_t bytesPerLine = 0; /* of the first plane; 0 = packed */
	uint32_t sizeImage = 0; /* bytes per frame the driver expects */
};

/*
 * An output device (v4l2loopback): open() opens the node and checks with
 * VIDIOC_QUERYCAP that it is a video output that takes write(2);
 * setFormat() is VIDIOC_S_FMT then VIDIOC_G_FMT on V4L2_BUF_TYPE_VIDEO_OUTPUT
 * and returns what the driver settled on, which may differ from the request
 * (size adjusted, another pixel format); write() hands one frame of
 * sizeImage bytes. Errors carry strerror of the errno captured right after
 * the call, and say which of: no such device, not a V4L2 device, not an
 * output device, busy, format refused.
 */
class V4l2Device
{
public:
	virtual ~V4l2Device() = default;

	virtual std::string open(const std::string &path) = 0;
	virtual common::Result<V4l2Format, std::string> setFormat(const V4l2Format &wanted) = 0;
	/* Empty string on success. */
	virtual std::string write(const uint8_t *data, std::size_t size) = 0;
	virtual void close() = 0;
	/* The driver and card names from QUERYCAP, once open. */
	virtual std::string describe() const = 0;
};

/* The real device over <linux/videodev2.h> ioctls. */
std::unique_ptr<V4l2Device> createV4l2Device();

} /* namespace facewire::receiver */
