/* SPDX-License-Identifier: MIT */
/* V4l2Sink: format negotiation and per-frame conversion for a V4L2 output device. */
#include "facewire/receiver/v4l2_sink.h"

#include <algorithm>
#include <cstring>

#include <linux/videodev2.h>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/letterbox.h"
#include "facewire/common/log.h"
#include "facewire/common/pixel_format_conversion.h"

namespace facewire::receiver {

namespace {

uint32_t minBytesPerLine(uint32_t pixelFormat, int width)
{
	return static_cast<uint32_t>(pixelFormat == V4L2_PIX_FMT_YUYV ? 2 * width : width);
}

std::size_t frameBytes(uint32_t pixelFormat, uint32_t bpl, int height)
{
	const auto h = static_cast<std::size_t>(height);
	if (pixelFormat == V4L2_PIX_FMT_YUYV)
		return bpl * h;
	return bpl * h + 2 * (bpl / 2) * (h / 2);
}

} /* namespace */

V4l2Sink::V4l2Sink(std::string path, std::unique_ptr<V4l2Device> device)
	: path_(std::move(path)), device_(std::move(device))
{
}

V4l2Sink::~V4l2Sink()
{
	close();
}

std::string V4l2Sink::open(cv::Size size, double fps)
{
	(void)fps;
	if (!device_)
		return fmt::format("v4l2:{}: no device", path_);
	if (size.width <= 0 || size.height <= 0)
		return fmt::format("v4l2:{}: bad frame size {}x{}", path_, size.width, size.height);
	if (open_) {
		/* Apps reading the webcam negotiated its format once: keep it, fit the new frames into it. */
		if (size != inSize_ && size != firstInSize_)
			FW_LOG(Sink, info, "v4l2:{}: frames of {}x{} letterboxed into the device's {}x{}", path_,
			       size.width, size.height, outSize_.width, outSize_.height);
		inSize_ = size;
		return {};
	}
	if (std::string err = device_->open(path_); !err.empty())
		return "v4l2:" + err;

	const cv::Size even((size.width + 1) & ~1, (size.height + 1) & ~1);
	std::string why;
	bool found = false;
	for (const uint32_t pf : { V4L2_PIX_FMT_YUV420, V4L2_PIX_FMT_YUYV }) {
		V4l2Format want;
		want.pixelFormat = pf;
		want.width = even.width;
		want.height = even.height;
		auto got = device_->setFormat(want);
		if (!got) {
			why += (why.empty() ? "" : "; ") + got.error();
			continue;
		}
		if (got->pixelFormat != V4L2_PIX_FMT_YUV420 && got->pixelFormat != V4L2_PIX_FMT_YUYV) {
			why += fmt::format("{}asked {}, driver chose {}", why.empty() ? "" : "; ",
					   common::fourccName(pf), common::fourccName(got->pixelFormat));
			continue;
		}
		if (got->width <= 0 || got->height <= 0 || (got->width & 1) || (got->height & 1)) {
			why += fmt::format("{}driver chose an unusable size {}x{}", why.empty() ? "" : "; ",
					   got->width, got->height);
			continue;
		}
		format_ = *got;
		found = true;
		break;
	}
	if (!found) {
		device_->close();
		return fmt::format("v4l2:{}: no usable format: {}", path_, why);
	}

	const uint32_t minBpl = minBytesPerLine(format_.pixelFormat, format_.width);
	if (format_.bytesPerLine < minBpl)
		format_.bytesPerLine = minBpl;
	const std::size_t need = frameBytes(format_.pixelFormat, format_.bytesPerLine, format_.height);
	format_.sizeImage = static_cast<uint32_t>(std::max<std::size_t>(format_.sizeImage, need));
	buffer_.assign(format_.sizeImage, 0);
	inSize_ = size;
	firstInSize_ = size;
	outSize_ = { format_.width, format_.height };
	open_ = true;
	if (outSize_ != size)
		FW_LOG(Sink, info, "v4l2:{}: device takes {}x{}, frames of {}x{} are resized", path_,
		       outSize_.width, outSize_.height, size.width, size.height);
	FW_LOG(Sink, info, "v4l2:{}: {} {}x{}, {} bytes per frame", device_->describe(),
	       common::fourccName(format_.pixelFormat), format_.width, format_.height, format_.sizeImage);
	return {};
}

void V4l2Sink::packYu12(const cv::Mat &i420)
{
	const int w = outSize_.width, h = outSize_.height;
	const std::size_t bpl = format_.bytesPerLine, cbpl = bpl / 2;
	uint8_t *y = buffer_.data();
	uint8_t *u = y + bpl * static_cast<std::size_t>(h);
	uint8_t *v = u + cbpl * static_cast<std::size_t>(h / 2);
	const uint8_t *src = i420.data;
	for (int r = 0; r < h; ++r)
		std::memcpy(y + bpl * r, src + static_cast<std::size_t>(w) * r, static_cast<std::size_t>(w));
	const uint8_t *su = src + static_cast<std::size_t>(w) * h;
	const uint8_t *sv = su + static_cast<std::size_t>(w / 2) * (h / 2);
	for (int r = 0; r < h / 2; ++r) {
		std::memcpy(u + cbpl * r, su + static_cast<std::size_t>(w / 2) * r, static_cast<std::size_t>(w / 2));
		std::memcpy(v + cbpl * r, sv + static_cast<std::size_t>(w / 2) * r, static_cast<std::size_t>(w / 2));
	}
}

void V4l2Sink::packYuyv(const cv::Mat &i420)
{
	const int w = outSize_.width, h = outSize_.height;
	const uint8_t *sy = i420.data;
	const uint8_t *su = sy + static_cast<std::size_t>(w) * h;
	const uint8_t *sv = su + static_cast<std::size_t>(w / 2) * (h / 2);
	for (int r = 0; r < h; ++r) {
		uint8_t *d = buffer_.data() + format_.bytesPerLine * static_cast<std::size_t>(r);
		const uint8_t *yr = sy + static_cast<std::size_t>(w) * r;
		const uint8_t *ur = su + static_cast<std::size_t>(w / 2) * (r / 2);
		const uint8_t *vr = sv + static_cast<std::size_t>(w / 2) * (r / 2);
		for (int x = 0; x < w / 2; ++x) {
			d[4 * x + 0] = yr[2 * x];
			d[4 * x + 1] = ur[x];
			d[4 * x + 2] = yr[2 * x + 1];
			d[4 * x + 3] = vr[x];
		}
	}
}

bool V4l2Sink::write(const cv::Mat &bgr, int64_t frame)
{
	if (!open_ || bgr.type() != CV_8UC3 || bgr.size() != inSize_)
		return false;
	const cv::Mat *src = &bgr;
	if (inSize_ != firstInSize_ && inSize_ != outSize_) {
		/* A later session's size: whole, on black bars, in the format the readers have. */
		common::letterbox(bgr, outSize_, resized_);
		if (resized_.empty())
			return false;
		src = &resized_;
	} else if (outSize_ != inSize_) {
		const bool down = outSize_.area() < inSize_.area();
		cv::resize(bgr, resized_, outSize_, 0, 0, down ? cv::INTER_AREA : cv::INTER_LINEAR);
		src = &resized_;
	}
	cv::cvtColor(*src, i420_, cv::COLOR_BGR2YUV_I420);
	if (format_.pixelFormat == V4L2_PIX_FMT_YUYV)
		packYuyv(i420_);
	else
		packYu12(i420_);
	if (std::string err = device_->write(buffer_.data(), buffer_.size()); !err.empty()) {
		FW_LOG(Sink, warn, "v4l2:{}: frame {}: {}", path_, frame, err);
		return false;
	}
	return true;
}

void V4l2Sink::close()
{
	if (device_ && open_)
		device_->close();
	open_ = false;
}

std::string V4l2Sink::describe() const
{
	return "v4l2:" + path_;
}

} /* namespace facewire::receiver */
