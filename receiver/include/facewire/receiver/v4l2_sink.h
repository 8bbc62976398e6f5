/* SPDX-License-Identifier: MIT */
/* V4l2Sink: frames to a v4l2loopback output device, so Zoom/Jitsi/a browser see a webcam. */
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "facewire/receiver/frame_sink.h"
#include "facewire/receiver/v4l2_device.h"

namespace facewire::receiver {

/*
 * Negotiation at open(): asks for YU12 (I420, what COLOR_BGR2YUV_I420 gives)
 * then YUYV (what most browsers and conferencing apps read best), at the
 * frame size rounded up to even. The driver's answer wins: another size
 * means every frame is resized to it (INTER_AREA down, INTER_LINEAR up), a
 * larger bytesperline means padded rows, a larger sizeimage means zero-padded
 * frames; a pixel format other than those two moves on to the next candidate,
 * and an odd or empty size is refused. Colours: BT.601 limited range (what
 * webcams send). YUYV takes each chroma row of the I420 for two lines.
 *
 * A second open() (a later session, see frame_sink.h) keeps the device and
 * its format: apps that read the webcam cannot follow a format change, so
 * frames of the first size go on as before and frames of any other size
 * are letterboxed (common/letterbox.h: whole, centred, black bars) into the
 * format negotiated at the first open().
 *
 * The sink owns its device; copying is disabled.
 */
class V4l2Sink : public FrameSink
{
public:
	/* v4l2:PATH; a later size is letterboxed into the first one's format. */
	V4l2Sink(std::string path, std::unique_ptr<V4l2Device> device);
	~V4l2Sink() override;
	V4l2Sink(const V4l2Sink &) = delete;
	V4l2Sink &operator=(const V4l2Sink &) = delete;

	std::string open(cv::Size size, double fps) override;
	bool write(const cv::Mat &bgr, int64_t frame) override;
	void close() override;
	std::string describe() const override;

	/* What open() settled on (valid after a successful open). */
	const V4l2Format &format() const { return format_; }

private:
	void packYu12(const cv::Mat &i420);
	void packYuyv(const cv::Mat &i420);

	std::string path_;
	std::unique_ptr<V4l2Device> device_;
	V4l2Format format_;
	/* The size write() takes now, the one the format was negotiated for, and the device's. */
	cv::Size inSize_;
	cv::Size firstInSize_;
	cv::Size outSize_;
	bool open_ = false;
	cv::Mat resized_;
	cv::Mat i420_;
	std::vector<uint8_t> buffer_;
};

} /* namespace facewire::receiver */
