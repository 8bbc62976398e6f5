/* SPDX-License-Identifier: MIT */
/* V4l2CaptureDevice: the V4L2 capture ioctls the camera source needs, behind an interface with a fake. */
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "facewire/common/result.h"

namespace facewire::sender {

/* What went wrong, as far as the caller acts on it. */
enum class V4l2ErrorKind {
	None, /* success */
	NoDevice, /* ENOENT, ENXIO, ENODEV at open: nothing at that path */
	PermissionDenied, /* EACCES, EPERM: the user is not in group "video" */
	Busy, /* EBUSY: another program is streaming from the camera */
	NotV4l2, /* the path is not a V4L2 device node (QUERYCAP refused) */
	NotCapture, /* a V4L2 device without video capture + streaming */
	Unsupported, /* EINVAL on a format, size, rate or buffer request */
	Unplugged, /* ENODEV or POLLHUP once open: the camera went away */
	WouldBlock, /* EAGAIN on DQBUF: no buffer filled yet */
	Other,
};

/*
 * An error with its meaning: kind, the errno captured right after the failed
 * call (0 when not from a syscall) and a message naming the device and call.
 * A default-constructed V4l2Error is success; like std::error_code it is true
 * when it holds an error: `if (auto err = dev.streamOn()) return err;`.
 */
struct [[nodiscard]] V4l2Error {
	V4l2ErrorKind kind = V4l2ErrorKind::None;
	int errnum = 0;
	std::string message;

	explicit operator bool() const { return kind != V4l2ErrorKind::None; }
};

/*
 * The error for errno `err` after `call` ("open", "VIDIOC_DQBUF"...) on
 * `path`: kind chosen from the errno and the call, message with strerror and
 * what to do (permission denied says to add the user to group "video").
 * Shared by the real device and the test fake so both speak alike.
 */
V4l2Error makeV4l2Error(int err, const std::string &path, const std::string &call);

/* From VIDIOC_QUERYCAP. `capabilities` is device_caps when the driver sets it. */
struct V4l2Capability {
	std::string driver;
	std::string card;
	std::string busInfo;
	uint32_t capabilities = 0;
};

/*
 * Success if `caps` describe a single-planar video capture device with
 * streaming I/O; otherwise NotCapture with a message saying what the node
 * is instead (metadata, output, multi-planar only...).
 */
V4l2Error checkCaptureCapability(const V4l2Capability &caps, const std::string &path);

/* From VIDIOC_ENUM_FMT. */
struct V4l2FormatDescription {
	uint32_t pixelFormat = 0;
	std::string description;
	bool compressed = false;
};

/*
 * From VIDIOC_ENUM_FRAMESIZES. A discrete size has min == max; a stepwise or
 * continuous range has step >= 1 (continuous: 1).
 */
struct V4l2FrameSizeRange {
	int minWidth = 0, minHeight = 0;
	int maxWidth = 0, maxHeight = 0;
	int stepWidth = 1, stepHeight = 1;

	bool discrete() const { return minWidth == maxWidth && minHeight == maxHeight; }
};

/* A frame interval in seconds, numerator / denominator (1/30 = 30 fps). */
struct V4l2Fraction {
	uint32_t numerator = 0;
	uint32_t denominator = 0;

	/* 0 when the fraction is unset or zero. */
	double fps() const { return numerator ? static_cast<double>(denominator) / numerator : 0.0; }
};

/* From VIDIOC_ENUM_FRAMEINTERVALS: discrete when min == max. */
struct V4l2FrameIntervalRange {
	V4l2Fraction min; /* shortest interval: highest rate */
	V4l2Fraction max; /* longest interval: lowest rate */
};

/* The part of struct v4l2_pix_format that is negotiated. */
struct V4l2PixFormat {
	uint32_t pixelFormat = 0; /* a V4L2_PIX_FMT_* fourcc */
	int width = 0;
	int height = 0;
	uint32_t bytesPerLine = 0; /* 0 in a request: the driver's choice */
	uint32_t sizeImage = 0; /* bytes of one frame at most */
};

/* A buffer mapped by mapBuffer(): owned by the device, valid until requestBuffers(0) or close(). */
struct V4l2MappedBuffer {
	const uint8_t *data = nullptr;
	std::size_t length = 0;
};

/* From VIDIOC_DQBUF. */
struct V4l2DequeuedBuffer {
	uint32_t index = 0;
	uint32_t bytesUsed = 0;
	uint32_t sequence = 0;
	/* Driver timestamp in microseconds; unset when the driver gives none. */
	std::optional<int64_t> timestampUs;
	/* The driver flagged the data as corrupt (V4L2_BUF_FLAG_ERROR). */
	bool error = false;
};

/*
 * A V4L2 capture node, one call per ioctl, used from one thread. Memory-mapped
 * streaming on V4L2_BUF_TYPE_VIDEO_CAPTURE only. Every call but open() needs
 * an open device. No call throws; errors come back as V4l2Error values.
 *
 * Lifecycle: open() -> enum*() / setFormat() / setFrameInterval() ->
 * requestBuffers(n) -> mapBuffer(i) for each -> queueBuffer(i) for each ->
 * streamOn() -> { waitReadable() -> dequeueBuffer() -> queueBuffer() } ->
 * streamOff() -> requestBuffers(0) -> close(). close() may come at any point
 * and undoes everything; the device can then be opened again.
 */
class V4l2CaptureDevice
{
public:
	virtual ~V4l2CaptureDevice() = default;

	/* Opens the node non-blocking and queries its capabilities (no checks on them). */
	virtual common::Result<V4l2Capability, V4l2Error> open(const std::string &path) = 0;
	virtual common::Result<std::vector<V4l2FormatDescription>, V4l2Error> enumFormats() = 0;
	/* Empty when the driver does not enumerate sizes (any size; S_FMT decides). */
	virtual common::Result<std::vector<V4l2FrameSizeRange>, V4l2Error>
	enumFrameSizes(uint32_t pixelFormat) = 0;
	/* Empty when the driver does not enumerate intervals. */
	virtual common::Result<std::vector<V4l2FrameIntervalRange>, V4l2Error>
	enumFrameIntervals(uint32_t pixelFormat, int width, int height) = 0;
	/* VIDIOC_S_FMT then VIDIOC_G_FMT: what the driver settled on, which may differ. */
	virtual common::Result<V4l2PixFormat, V4l2Error> setFormat(const V4l2PixFormat &wanted) = 0;
	/*
	 * VIDIOC_S_PARM with timeperframe = interval: the interval the driver
	 * settled on, or nullopt when the driver cannot set its rate.
	 */
	virtual common::Result<std::optional<V4l2Fraction>, V4l2Error> setFrameInterval(V4l2Fraction interval) = 0;
	/* VIDIOC_REQBUFS (MMAP): the count granted, possibly other than asked; 0 frees them. */
	virtual common::Result<uint32_t, V4l2Error> requestBuffers(uint32_t count) = 0;
	/* VIDIOC_QUERYBUF then mmap. */
	virtual common::Result<V4l2MappedBuffer, V4l2Error> mapBuffer(uint32_t index) = 0;
	virtual V4l2Error queueBuffer(uint32_t index) = 0;
	/* VIDIOC_DQBUF, non-blocking: WouldBlock when nothing is filled yet. */
	virtual common::Result<V4l2DequeuedBuffer, V4l2Error> dequeueBuffer() = 0;
	virtual V4l2Error streamOn() = 0;
	virtual V4l2Error streamOff() = 0;
	/* poll(2) for a filled buffer: true if one is ready, false on timeout; Unplugged on hang-up. */
	virtual common::Result<bool, V4l2Error> waitReadable(int timeoutMs) = 0;
	virtual void close() = 0;
};

/* The real device over <linux/videodev2.h> ioctls. */
std::unique_ptr<V4l2CaptureDevice> createV4l2CaptureDevice();

/* Every size of a format, with the intervals the driver offers at it. */
struct V4l2SizeModes {
	V4l2FrameSizeRange size;
	/* For a range of sizes, the intervals at its largest size. */
	std::vector<V4l2FrameIntervalRange> intervals;
};

struct V4l2FormatModes {
	V4l2FormatDescription format;
	std::vector<V4l2SizeModes> sizes;
};

/* ENUM_FMT, then ENUM_FRAMESIZES and ENUM_FRAMEINTERVALS for each: everything an open device offers. */
common::Result<std::vector<V4l2FormatModes>, V4l2Error> enumerateModes(V4l2CaptureDevice &device);

} /* namespace facewire::sender */
