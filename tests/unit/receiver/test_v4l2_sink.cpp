/* SPDX-License-Identifier: MIT */
/* V4l2Sink against a fake v4l2loopback: negotiation, resizing, packing, mid-stream failure, letterboxed re-opens; real device skipped when absent. */
#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include <linux/videodev2.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/pixel_format_conversion.h"
#include "facewire/receiver/v4l2_device.h"
#include "facewire/receiver/v4l2_sink.h"

using namespace facewire;
using namespace facewire::receiver;

namespace {

/*
 * Behaves like v4l2loopback as far as the sink can tell: S_FMT either refuses
 * (EINVAL-like error) or substitutes its own pixel format, clamps and aligns
 * the size, pads rows; write() checks the size and can fail after N frames.
 */
class FakeV4l2Device : public V4l2Device
{
public:
	struct Behaviour {
		std::set<uint32_t> accepted = { V4L2_PIX_FMT_YUV420, V4L2_PIX_FMT_YUYV };
		/* Substitute this format instead of refusing (0 = refuse). */
		uint32_t substitute = 0;
		int maxWidth = 1920, maxHeight = 1080;
		int align = 2;
		uint32_t extraBytesPerLine = 0;
		std::string openError;
		int failAfterFrames = -1;
	};

	explicit FakeV4l2Device(Behaviour b, std::vector<std::vector<uint8_t>> *frames)
		: b_(std::move(b)), frames_(frames)
	{
	}

	std::string open(const std::string &path) override
	{
		if (!b_.openError.empty())
			return path + ": " + b_.openError;
		open_ = true;
		return {};
	}

	common::Result<V4l2Format, std::string> setFormat(const V4l2Format &w) override
	{
		++setFormatCalls;
		V4l2Format f = w;
		if (!b_.accepted.count(w.pixelFormat)) {
			if (!b_.substitute)
				return common::unexpected("format " + common::fourccName(w.pixelFormat) + " refused (Invalid argument)");
			f.pixelFormat = b_.substitute;
		}
		f.width = std::min(w.width, b_.maxWidth) / b_.align * b_.align;
		f.height = std::min(w.height, b_.maxHeight) / b_.align * b_.align;
		const uint32_t bpp = f.pixelFormat == V4L2_PIX_FMT_YUYV ? 2 : 1;
		f.bytesPerLine = bpp * static_cast<uint32_t>(f.width) + b_.extraBytesPerLine;
		f.sizeImage = f.pixelFormat == V4L2_PIX_FMT_YUYV
				      ? f.bytesPerLine * f.height
				      : f.bytesPerLine * f.height + 2 * (f.bytesPerLine / 2) * (f.height / 2);
		current_ = f;
		return f;
	}

	std::string write(const uint8_t *data, std::size_t size) override
	{
		if (!open_)
			return "not open";
		if (size != current_.sizeImage)
			return "wrong frame size";
		if (b_.failAfterFrames >= 0 && static_cast<int>(frames_->size()) >= b_.failAfterFrames)
			return "write: No such device";
		frames_->emplace_back(data, data + size);
		return {};
	}

	void close() override { open_ = false; }
	std::string describe() const override { return "fake v4l2loopback"; }

	int setFormatCalls = 0;

private:
	Behaviour b_;
	std::vector<std::vector<uint8_t>> *frames_;
	V4l2Format current_;
	bool open_ = false;
};

cv::Mat colourFrame(cv::Size size)
{
	cv::Mat m(size, CV_8UC3);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(x * 255 / size.width), 100,
							  static_cast<uchar>(y * 255 / size.height));
	return m;
}

} /* namespace */

TEST(V4l2Sink, NegotiatesYu12AndWritesI420Frames)
{
	std::vector<std::vector<uint8_t>> frames;
	V4l2Sink sink("/dev/video42", std::make_unique<FakeV4l2Device>(FakeV4l2Device::Behaviour{}, &frames));
	ASSERT_EQ(sink.open({ 64, 48 }, 25), "");
	EXPECT_EQ(sink.format().pixelFormat, V4L2_PIX_FMT_YUV420);
	EXPECT_EQ(sink.format().width, 64);
	const cv::Mat f = colourFrame({ 64, 48 });
	ASSERT_TRUE(sink.write(f, 0));
	ASSERT_TRUE(sink.write(f, 1));
	ASSERT_EQ(frames.size(), 2u);
	cv::Mat i420;
	cv::cvtColor(f, i420, cv::COLOR_BGR2YUV_I420);
	ASSERT_EQ(frames[0].size(), i420.total());
	EXPECT_EQ(0, std::memcmp(frames[0].data(), i420.data, i420.total()));
	sink.close();
	sink.close();
	EXPECT_FALSE(sink.write(f, 2));
}

TEST(V4l2Sink, FallsBackToYuyvAndPacksIt)
{
	std::vector<std::vector<uint8_t>> frames;
	FakeV4l2Device::Behaviour b;
	b.accepted = { V4L2_PIX_FMT_YUYV };
	V4l2Sink sink("/dev/video42", std::make_unique<FakeV4l2Device>(b, &frames));
	ASSERT_EQ(sink.open({ 32, 16 }, 30), "");
	EXPECT_EQ(sink.format().pixelFormat, V4L2_PIX_FMT_YUYV);
	const cv::Mat f = colourFrame({ 32, 16 });
	ASSERT_TRUE(sink.write(f, 0));
	ASSERT_EQ(frames.size(), 1u);
	ASSERT_EQ(frames[0].size(), 32u * 16 * 2);
	/* Back to BGR with OpenCV's own YUYV decoder: close to the input. */
	const cv::Mat yuyv(16, 32, CV_8UC2, frames[0].data());
	cv::Mat back;
	cv::cvtColor(yuyv, back, cv::COLOR_YUV2BGR_YUYV);
	EXPECT_GT(cv::PSNR(back, f), 30.0);
}

TEST(V4l2Sink, DriverSubstitutingAnUnusableFormatIsRefused)
{
	std::vector<std::vector<uint8_t>> frames;
	FakeV4l2Device::Behaviour b;
	b.accepted = { V4L2_PIX_FMT_RGB24 };
	b.substitute = V4L2_PIX_FMT_RGB24;
	V4l2Sink sink("/dev/video42", std::make_unique<FakeV4l2Device>(b, &frames));
	const std::string err = sink.open({ 32, 16 }, 30);
	EXPECT_NE(err.find("no usable format"), std::string::npos) << err;
	EXPECT_NE(err.find("RGB3"), std::string::npos) << err;

	FakeV4l2Device::Behaviour refuse;
	refuse.accepted = {};
	V4l2Sink sink2("/dev/video42", std::make_unique<FakeV4l2Device>(refuse, &frames));
	const std::string err2 = sink2.open({ 32, 16 }, 30);
	EXPECT_NE(err2.find("refused"), std::string::npos) << err2;
}

TEST(V4l2Sink, DriverSizeAndStrideWin)
{
	std::vector<std::vector<uint8_t>> frames;
	FakeV4l2Device::Behaviour b;
	b.maxWidth = 40;
	b.maxHeight = 24;
	b.align = 8;
	b.extraBytesPerLine = 16;
	V4l2Sink sink("/dev/video42", std::make_unique<FakeV4l2Device>(b, &frames));
	ASSERT_EQ(sink.open({ 64, 48 }, 25), "");
	EXPECT_EQ(sink.format().width, 40);
	EXPECT_EQ(sink.format().height, 24);
	EXPECT_EQ(sink.format().bytesPerLine, 56u);
	const cv::Mat f(48, 64, CV_8UC3, cv::Scalar(30, 160, 90));
	ASSERT_TRUE(sink.write(f, 0));
	ASSERT_EQ(frames.size(), 1u);
	/* Luma row 5 starts at 5 * 56 and carries the flat colour's Y; the row padding is zero. */
	cv::Mat one(1, 1, CV_8UC3, cv::Scalar(30, 160, 90)), yuv;
	cv::Mat two(2, 2, CV_8UC3, cv::Scalar(30, 160, 90));
	cv::cvtColor(two, yuv, cv::COLOR_BGR2YUV_I420);
	EXPECT_EQ(frames[0][5 * 56 + 3], yuv.at<uchar>(0, 0));
	EXPECT_EQ(frames[0][5 * 56 + 45], 0);
	/* U plane after 24 rows of 56, stride 28. */
	EXPECT_EQ(frames[0][56 * 24 + 28 * 2 + 1], yuv.at<uchar>(2, 0));
}

TEST(V4l2Sink, OpenErrorAndMidStreamFailure)
{
	std::vector<std::vector<uint8_t>> frames;
	FakeV4l2Device::Behaviour busy;
	busy.openError = "device busy (Device or resource busy)";
	V4l2Sink s1("/dev/video42", std::make_unique<FakeV4l2Device>(busy, &frames));
	EXPECT_NE(s1.open({ 16, 16 }, 25).find("busy"), std::string::npos);

	FakeV4l2Device::Behaviour gone;
	gone.failAfterFrames = 3;
	V4l2Sink s2("/dev/video42", std::make_unique<FakeV4l2Device>(gone, &frames));
	ASSERT_EQ(s2.open({ 16, 16 }, 25), "");
	const cv::Mat f(16, 16, CV_8UC3, cv::Scalar(1, 2, 3));
	EXPECT_TRUE(s2.write(f, 0));
	EXPECT_TRUE(s2.write(f, 1));
	EXPECT_TRUE(s2.write(f, 2));
	EXPECT_FALSE(s2.write(f, 3));
	EXPECT_EQ(frames.size(), 3u);
}

TEST(V4l2Sink, ReopenKeepsTheFormatAndLetterboxes)
{
	std::vector<std::vector<uint8_t>> frames;
	auto device = std::make_unique<FakeV4l2Device>(FakeV4l2Device::Behaviour{}, &frames);
	FakeV4l2Device *fake = device.get();
	V4l2Sink sink("/dev/video42", std::move(device));
	ASSERT_EQ(sink.open({ 64, 48 }, 25), "");
	const cv::Mat first = colourFrame({ 64, 48 });
	ASSERT_TRUE(sink.write(first, 0));

	/* A later, taller session: no renegotiation (apps are reading), the frame fits in 64x48 with side bars. */
	ASSERT_EQ(sink.open({ 32, 48 }, 30), "");
	EXPECT_EQ(fake->setFormatCalls, 1);
	EXPECT_EQ(sink.format().width, 64);
	EXPECT_EQ(sink.format().height, 48);
	EXPECT_FALSE(sink.write(first, 1)) << "the old size is not taken any more";
	ASSERT_TRUE(sink.write(cv::Mat(48, 32, CV_8UC3, cv::Scalar(255, 255, 255)), 2));
	ASSERT_EQ(frames.size(), 2u);
	ASSERT_EQ(frames[1].size(), 64u * 48 * 3 / 2) << "still the first format's frame";
	for (int row : { 0, 24, 47 }) {
		EXPECT_EQ(frames[1][row * 64 + 3], 16) << "left bar (black), row " << row;
		EXPECT_EQ(frames[1][row * 64 + 60], 16) << "right bar, row " << row;
		EXPECT_EQ(frames[1][row * 64 + 32], 235) << "picture (white), row " << row;
	}

	/* Back to the first size: exactly the bytes the first session gave. */
	ASSERT_EQ(sink.open({ 64, 48 }, 25), "");
	ASSERT_TRUE(sink.write(first, 3));
	ASSERT_EQ(frames.size(), 3u);
	EXPECT_EQ(frames[2], frames[0]);
	EXPECT_EQ(fake->setFormatCalls, 1);
}

TEST(V4l2Device, RealDeviceErrors)
{
	auto dev = createV4l2Device();
	const std::string none = dev->open("/dev/video-facewire-absent");
	EXPECT_NE(none.find("no such device"), std::string::npos) << none;
	/* /dev/null opens but answers no V4L2 ioctl. */
	const std::string notV4l2 = dev->open("/dev/null");
	EXPECT_NE(notV4l2.find("not a V4L2 device"), std::string::npos) << notV4l2;
}

TEST(V4l2Device, RealOutputDeviceIfPresent)
{
	std::string found;
	for (int i = 0; i < 64 && found.empty(); ++i) {
		const std::string path = "/dev/video" + std::to_string(i);
		if (!std::filesystem::exists(path))
			continue;
		if (createV4l2Device()->open(path).empty())
			found = path;
	}
	if (found.empty())
		GTEST_SKIP() << "no V4L2 output device (v4l2loopback) on this machine";
	V4l2Sink sink(found, createV4l2Device());
	ASSERT_EQ(sink.open({ 320, 240 }, 30), "");
	const cv::Mat f(240, 320, CV_8UC3, cv::Scalar(0, 128, 255));
	for (int k = 0; k < 5; ++k)
		EXPECT_TRUE(sink.write(f, k));
	sink.close();
}
