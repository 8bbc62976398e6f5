/* SPDX-License-Identifier: MIT */
/* V4l2FrameSource: frames from a V4L2 camera (mmap streaming), converted to BGR, numbered on the camera's clock. */
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "facewire/common/result.h"
#include "facewire/sender/camera_request.h"
#include "facewire/sender/frame_clock.h"
#include "facewire/sender/frame_source.h"
#include "facewire/sender/v4l2_capture_device.h"

namespace facewire::sender {

/* One capture mode: format, size and frame interval ({0, 0} when the driver lists none). */
struct V4l2Mode {
	uint32_t pixelFormat = 0;
	int width = 0;
	int height = 0;
	V4l2Fraction interval;
};

/* "YUYV 640x480 at 30 fps". */
std::string describeV4l2Mode(const V4l2Mode &mode);

/*
 * The mode of `modes` closest to `request`. Only YUYV, NV12 and MJPEG are
 * candidates (what common::convertToBgr reads). With the target size S
 * (request or kDefaultCamera{Width,Height}) and rate F (request or
 * kDefaultCameraFps), candidates are compared on, in order:
 *  1. S offered exactly (a size range offers S snapped to its steps);
 *  2. the smallest difference in area from S;
 *  3. the smallest shortfall of the rate below F (a rate at or above F has
 *     none): an uncompressed format that reaches only 10 fps at S loses to
 *     MJPEG reaching F there;
 *  4. the format: YUYV, then NV12, then MJPEG (decoding JPEG costs CPU);
 *  5. the rate closest to F, the higher one on a tie.
 * So the rate is the lowest at or above F if there is one, else the highest.
 * A rate range offers F clamped into it; a mode whose rates are not listed
 * counts as reaching F. A request.pixelFormat restricts the candidates to
 * that format.
 *
 * Errors: the requested format is not one facewire reads, or the camera lacks
 * it; the camera offers no format facewire reads. Each message lists what the
 * camera offers.
 */
common::Result<V4l2Mode, std::string> chooseV4l2Mode(const std::vector<V4l2FormatModes> &modes,
						      const CameraRequest &request);

/*
 * A V4L2 capture device as a FrameSource. open() opens `path`, checks it is
 * a streaming video capture device, chooses the mode (chooseV4l2Mode, logged
 * with what was asked), sets it, maps a ring of Options::bufferCount buffers,
 * queues them all and starts streaming.
 *
 * read() waits for the next filled buffer (up to Options::frameTimeout),
 * converts it to BGR and requeues it before returning, so every buffer is
 * back with the driver between reads. Frame.timestampSec comes from the
 * driver's buffer timestamp relative to the first frame, Frame.index is on the
 * source clock (FrameClock): a frame the driver dropped leaves a gap. Frames
 * the driver marks corrupt or that do not convert are skipped (counted in
 * badFrames()); many in a row are an Error.
 *
 * Unplugged: read() never returns End. When the device goes away (ENODEV,
 * poll hang-up) read() returns ReadStatus::Waiting with lastError() saying
 * "unplugged, waiting for it to come back", and each later read() tries to
 * reopen the same path, at most once per Options::reopenInterval (read()
 * sleeps until the attempt is due), returning Waiting until the device is back
 * with the same mode; streaming then resumes and frame numbers continue on
 * the clock, the time away showing as a gap. Any failure while reopening
 * (permission not yet granted by udev, busy) keeps it waiting.
 *
 * read() is called from one thread; fps() and size() do not change after open().
 */
class V4l2FrameSource : public FrameSource
{
public:
	struct Options {
		/* Buffers in the ring: one being converted, the rest filling. */
		uint32_t bufferCount = 4;
		/* Between attempts to reopen an unplugged device. */
		std::chrono::milliseconds reopenInterval{ 500 };
		/* Longest a read() waits for a frame before returning Waiting. */
		std::chrono::milliseconds frameTimeout{ 1000 };
	};

	static common::Result<std::unique_ptr<V4l2FrameSource>, std::string>
	open(const std::string &path, const CameraRequest &request, std::unique_ptr<V4l2CaptureDevice> device,
	     const Options &options);
	static common::Result<std::unique_ptr<V4l2FrameSource>, std::string>
	open(const std::string &path, const CameraRequest &request, std::unique_ptr<V4l2CaptureDevice> device);

	~V4l2FrameSource() override;

	V4l2FrameSource(const V4l2FrameSource &) = delete;
	V4l2FrameSource &operator=(const V4l2FrameSource &) = delete;

	ReadStatus read(Frame &out) override;
	double fps() const override { return clock_.nominalFps(); }
	cv::Size size() const override { return { format_.width, format_.height }; }
	int64_t frameCountHint() const override { return -1; }
	std::string describe() const override;
	std::string lastError() const override { return error_; }

	const V4l2Mode &mode() const { return mode_; }
	const V4l2PixFormat &format() const { return format_; }
	uint32_t bufferCount() const { return static_cast<uint32_t>(buffers_.size()); }
	bool unplugged() const { return unplugged_; }
	/* Frame numbers the driver skipped (and the time away while unplugged). */
	int64_t skippedFrames() const { return clock_.skippedFrames(); }
	/* Frames dropped because the driver flagged them or they did not convert. */
	int64_t badFrames() const { return badFrames_; }

private:
	V4l2FrameSource(std::string path, std::unique_ptr<V4l2CaptureDevice> device, const Options &options,
			V4l2Capability caps, V4l2Mode mode, double nominalFps);

	/* S_FMT and S_PARM for mode_; fills format_. On reopen, the same format or an error. */
	V4l2Error configure(bool reopening);
	V4l2Error startStreaming();
	void stopStreaming();
	ReadStatus handleError(const V4l2Error &e);
	ReadStatus fail(std::string why);
	void enterUnplugged(const V4l2Error &e);
	bool tryReopen();

	struct Buffer {
		V4l2MappedBuffer map;
	};

	std::string path_;
	std::unique_ptr<V4l2CaptureDevice> device_;
	Options options_;
	V4l2Capability caps_;
	V4l2Mode mode_;
	V4l2PixFormat format_;
	FrameClock clock_;
	std::vector<Buffer> buffers_;
	bool streaming_ = false;
	bool failed_ = false;
	bool unplugged_ = false;
	std::chrono::steady_clock::time_point nextReopen_{};
	int64_t badFrames_ = 0;
	int consecutiveBadFrames_ = 0;
	std::string error_;
};

} /* namespace facewire::sender */
