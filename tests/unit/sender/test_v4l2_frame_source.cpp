/* SPDX-License-Identifier: MIT */
/* V4l2FrameSource against a fake driver: capabilities, mode choice, the buffer cycle, colours, clock, unplug; real device skipped when absent. */
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>

#include <linux/videodev2.h>

#include "facewire/common/pixel_format_conversion.h"
#include "facewire/sender/v4l2_capture_device.h"
#include "facewire/sender/v4l2_frame_source.h"

#include "fake_v4l2_capture_device.h"

using namespace facewire;
using namespace facewire::sender;
using facewire::sender::test::FakeFormat;
using facewire::sender::test::FakeV4l2CaptureDevice;
using facewire::sender::test::FakeV4l2Script;
using facewire::sender::test::FakeV4l2Stats;

namespace {

constexpr const char *kPath = "/dev/video7";

bool contains(const std::string &s, const std::string &part)
{
	return s.find(part) != std::string::npos;
}

struct Opened {
	std::unique_ptr<V4l2FrameSource> source;
	std::shared_ptr<FakeV4l2Stats> stats;
	std::string error;
};

V4l2FrameSource::Options fastOptions()
{
	V4l2FrameSource::Options o;
	o.reopenInterval = std::chrono::milliseconds(1);
	o.frameTimeout = std::chrono::milliseconds(50);
	return o;
}

Opened openFake(FakeV4l2Script script, const CameraRequest &request = {},
		const V4l2FrameSource::Options &options = fastOptions())
{
	auto stats = std::make_shared<FakeV4l2Stats>();
	auto dev = std::make_unique<FakeV4l2CaptureDevice>(std::move(script), stats);
	auto r = V4l2FrameSource::open(kPath, request, std::move(dev), options);
	if (!r)
		return { nullptr, stats, r.error() };
	return { std::move(*r), stats, {} };
}

::testing::AssertionResult near(const cv::Vec3b &got, const cv::Vec3b &want, int tolerance)
{
	for (int c = 0; c < 3; ++c)
		if (std::abs(int(got[c]) - int(want[c])) > tolerance)
			return ::testing::AssertionFailure() << "got (" << int(got[0]) << "," << int(got[1]) << ","
							     << int(got[2]) << ") want (" << int(want[0]) << ","
							     << int(want[1]) << "," << int(want[2]) << ")";
	return ::testing::AssertionSuccess();
}

/* The two halves of the fake's picture, sampled away from the seam. */
void expectFakePicture(const cv::Mat &bgr, int tolerance)
{
	ASSERT_EQ(bgr.type(), CV_8UC3);
	const int y = bgr.rows / 2;
	EXPECT_TRUE(near(bgr.at<cv::Vec3b>(y, bgr.cols / 4), test::kFakeLeftBgr, tolerance));
	EXPECT_TRUE(near(bgr.at<cv::Vec3b>(y, bgr.cols * 3 / 4), test::kFakeRightBgr, tolerance));
	EXPECT_TRUE(near(bgr.at<cv::Vec3b>(0, 0), test::kFakeLeftBgr, tolerance));
	EXPECT_TRUE(near(bgr.at<cv::Vec3b>(bgr.rows - 1, bgr.cols - 1), test::kFakeRightBgr, tolerance));
}

V4l2FormatModes formatModes(uint32_t fourcc, std::vector<std::pair<cv::Size, std::vector<double>>> sizes)
{
	V4l2FormatModes m;
	m.format = { fourcc, common::fourccName(fourcc), fourcc == common::kFourccMjpeg };
	for (const auto &[size, rates] : sizes) {
		V4l2SizeModes sm;
		sm.size = { size.width, size.height, size.width, size.height, 1, 1 };
		for (double r : rates) {
			const V4l2Fraction f{ 1, static_cast<uint32_t>(r) };
			sm.intervals.push_back({ f, f });
		}
		m.sizes.push_back(sm);
	}
	return m;
}

/* A typical UVC webcam: YUYV is slow at 720p, MJPEG is not. */
std::vector<V4l2FormatModes> webcamModes()
{
	return {
		formatModes(common::kFourccYuyv, { { { 640, 480 }, { 30, 15 } },
						   { { 320, 240 }, { 30 } },
						   { { 1280, 720 }, { 10 } } }),
		formatModes(common::kFourccMjpeg, { { { 640, 480 }, { 30 } },
						    { { 1280, 720 }, { 30 } },
						    { { 1920, 1080 }, { 30 } } }),
	};
}

CameraRequest sized(int w, int h, std::optional<double> fps = std::nullopt)
{
	CameraRequest r;
	r.size = cv::Size(w, h);
	r.fps = fps;
	return r;
}

} /* namespace */

/* ---- Capabilities and open errors ---- */

TEST(V4l2FrameSource, MetadataNodeIsNotACaptureDevice)
{
	FakeV4l2Script s;
	s.caps.capabilities = V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING;
	const Opened o = openFake(s);
	ASSERT_FALSE(o.source);
	EXPECT_TRUE(contains(o.error, "/dev/video7: Fake Camera is not a video capture device")) << o.error;
	EXPECT_TRUE(contains(o.error, "metadata")) << o.error;
}

TEST(V4l2FrameSource, OutputDeviceIsNotACaptureDevice)
{
	FakeV4l2Script s;
	s.caps.capabilities = V4L2_CAP_VIDEO_OUTPUT | V4L2_CAP_STREAMING;
	const Opened o = openFake(s);
	EXPECT_TRUE(contains(o.error, "not a video capture device (a video output device)")) << o.error;
}

TEST(V4l2FrameSource, CaptureWithoutStreamingRefused)
{
	FakeV4l2Script s;
	s.caps.capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_READWRITE;
	const Opened o = openFake(s);
	EXPECT_TRUE(contains(o.error, "does not support streaming")) << o.error;
}

TEST(V4l2FrameSource, OpenErrorsSayWhatToDo)
{
	FakeV4l2Script s;
	s.openErrno = ENOENT;
	EXPECT_TRUE(contains(openFake(s).error, "/dev/video7: no such device")) << openFake(s).error;
	s.openErrno = EACCES;
	const std::string denied = openFake(s).error;
	EXPECT_TRUE(contains(denied, "permission denied")) << denied;
	EXPECT_TRUE(contains(denied, "group \"video\"")) << denied;
	s.openErrno = EBUSY;
	EXPECT_TRUE(contains(openFake(s).error, "device busy")) << openFake(s).error;
}

TEST(V4l2FrameSource, BusyWhenAnotherProgramStreams)
{
	FakeV4l2Script s;
	s.setFormatErrno = EBUSY;
	const Opened o = openFake(s);
	EXPECT_TRUE(contains(o.error, "device busy: another program is using the camera")) << o.error;
	EXPECT_TRUE(contains(o.error, "VIDIOC_S_FMT")) << o.error;
}

TEST(V4l2Error, KindsFromErrno)
{
	EXPECT_EQ(makeV4l2Error(ENOENT, "/d", "open").kind, V4l2ErrorKind::NoDevice);
	EXPECT_EQ(makeV4l2Error(ENODEV, "/d", "open").kind, V4l2ErrorKind::NoDevice);
	EXPECT_EQ(makeV4l2Error(ENODEV, "/d", "VIDIOC_DQBUF").kind, V4l2ErrorKind::Unplugged);
	EXPECT_EQ(makeV4l2Error(EACCES, "/d", "open").kind, V4l2ErrorKind::PermissionDenied);
	EXPECT_EQ(makeV4l2Error(EBUSY, "/d", "VIDIOC_REQBUFS").kind, V4l2ErrorKind::Busy);
	EXPECT_EQ(makeV4l2Error(ENOTTY, "/d", "VIDIOC_QUERYCAP").kind, V4l2ErrorKind::NotV4l2);
	EXPECT_EQ(makeV4l2Error(EINVAL, "/d", "VIDIOC_S_FMT").kind, V4l2ErrorKind::Unsupported);
	EXPECT_EQ(makeV4l2Error(EAGAIN, "/d", "VIDIOC_DQBUF").kind, V4l2ErrorKind::WouldBlock);
	const V4l2Error e = makeV4l2Error(EIO, "/d", "VIDIOC_DQBUF");
	EXPECT_EQ(e.kind, V4l2ErrorKind::Other);
	EXPECT_EQ(e.errnum, EIO);
	EXPECT_TRUE(contains(e.message, "VIDIOC_DQBUF")) << e.message;
	EXPECT_FALSE(V4l2Error{});
	EXPECT_TRUE(e);
}

/* ---- Mode choice ---- */

TEST(ChooseV4l2Mode, DefaultIsYuyvVgaAt30)
{
	auto m = chooseV4l2Mode(webcamModes(), {});
	ASSERT_TRUE(m.ok()) << m.error();
	EXPECT_EQ(m->pixelFormat, common::kFourccYuyv);
	EXPECT_EQ(m->width, 640);
	EXPECT_EQ(m->height, 480);
	EXPECT_DOUBLE_EQ(m->interval.fps(), 30);
	EXPECT_EQ(describeV4l2Mode(*m), "YUYV 640x480 at 30 fps");
}

TEST(ChooseV4l2Mode, SizeOnlyInMjpegTakesMjpeg)
{
	auto m = chooseV4l2Mode(webcamModes(), sized(1920, 1080));
	ASSERT_TRUE(m.ok());
	EXPECT_EQ(m->pixelFormat, common::kFourccMjpeg);
	EXPECT_EQ(m->width, 1920);
}

TEST(ChooseV4l2Mode, SlowUncompressedLosesToMjpegAtTheRequestedRate)
{
	auto m = chooseV4l2Mode(webcamModes(), sized(1280, 720, 30));
	ASSERT_TRUE(m.ok());
	EXPECT_EQ(m->pixelFormat, common::kFourccMjpeg);
	/* At 10 fps YUYV is enough, and preferred. */
	m = chooseV4l2Mode(webcamModes(), sized(1280, 720, 10));
	ASSERT_TRUE(m.ok());
	EXPECT_EQ(m->pixelFormat, common::kFourccYuyv);
	EXPECT_DOUBLE_EQ(m->interval.fps(), 10);
}

TEST(ChooseV4l2Mode, MissingSizeTakesTheClosestArea)
{
	/* 800x600: 640x480 is 172800 pixels away, 1280x720 441600. */
	auto m = chooseV4l2Mode(webcamModes(), sized(800, 600));
	ASSERT_TRUE(m.ok());
	EXPECT_EQ(m->pixelFormat, common::kFourccYuyv);
	EXPECT_EQ(m->width, 640);
	m = chooseV4l2Mode(webcamModes(), sized(300, 200));
	ASSERT_TRUE(m.ok());
	EXPECT_EQ(m->width, 320);
}

TEST(ChooseV4l2Mode, RateLowestAtOrAboveTheRequest)
{
	auto m = chooseV4l2Mode(webcamModes(), sized(640, 480, 15));
	ASSERT_TRUE(m.ok());
	EXPECT_DOUBLE_EQ(m->interval.fps(), 15);
	m = chooseV4l2Mode(webcamModes(), sized(640, 480, 12));
	ASSERT_TRUE(m.ok());
	EXPECT_DOUBLE_EQ(m->interval.fps(), 15);
	m = chooseV4l2Mode(webcamModes(), sized(640, 480, 20));
	ASSERT_TRUE(m.ok());
	EXPECT_DOUBLE_EQ(m->interval.fps(), 30);
	m = chooseV4l2Mode(webcamModes(), sized(640, 480, 60));
	ASSERT_TRUE(m.ok());
	EXPECT_DOUBLE_EQ(m->interval.fps(), 30);
	EXPECT_EQ(m->pixelFormat, common::kFourccYuyv);
}

TEST(ChooseV4l2Mode, RequestedFormat)
{
	CameraRequest r;
	r.pixelFormat = common::kFourccMjpeg;
	auto m = chooseV4l2Mode(webcamModes(), r);
	ASSERT_TRUE(m.ok());
	EXPECT_EQ(m->pixelFormat, common::kFourccMjpeg);
	EXPECT_EQ(m->width, 640);

	r.pixelFormat = common::kFourccNv12;
	m = chooseV4l2Mode(webcamModes(), r);
	ASSERT_FALSE(m.ok());
	EXPECT_EQ(m.error(), "unsupported format: the camera has no NV12 (it offers YUYV, MJPG)");

	r.pixelFormat = common::makeFourcc('R', 'G', 'B', '3');
	m = chooseV4l2Mode(webcamModes(), r);
	ASSERT_FALSE(m.ok());
	EXPECT_TRUE(contains(m.error(), "unsupported format RGB3")) << m.error();
}

TEST(ChooseV4l2Mode, NoReadableFormat)
{
	auto m = chooseV4l2Mode({ formatModes(common::makeFourcc('G', 'R', 'E', 'Y'), { { { 640, 480 }, { 30 } } }) }, {});
	ASSERT_FALSE(m.ok());
	EXPECT_TRUE(contains(m.error(), "the camera offers GREY")) << m.error();
	EXPECT_FALSE(chooseV4l2Mode({}, {}).ok());
}

TEST(ChooseV4l2Mode, StepwiseSizesAndContinuousRates)
{
	V4l2FormatModes f;
	f.format = { common::kFourccYuyv, "YUYV", false };
	V4l2SizeModes sm;
	sm.size = { 16, 16, 1920, 1080, 8, 2 };
	sm.intervals.push_back({ { 1, 60 }, { 1, 5 } });
	f.sizes.push_back(sm);
	auto m = chooseV4l2Mode({ f }, sized(645, 481, 25));
	ASSERT_TRUE(m.ok());
	EXPECT_EQ(m->width, 648);
	EXPECT_EQ(m->height, 482);
	EXPECT_DOUBLE_EQ(m->interval.fps(), 25);
	m = chooseV4l2Mode({ f }, sized(4000, 4000, 120));
	ASSERT_TRUE(m.ok());
	EXPECT_EQ(m->width, 1920);
	EXPECT_EQ(m->height, 1080);
	EXPECT_DOUBLE_EQ(m->interval.fps(), 60);
}

TEST(ChooseV4l2Mode, FormatWithoutSizeListAsksForTheTarget)
{
	V4l2FormatModes f;
	f.format = { common::kFourccNv12, "NV12", false };
	auto m = chooseV4l2Mode({ f }, sized(800, 600));
	ASSERT_TRUE(m.ok());
	EXPECT_EQ(m->width, 800);
	EXPECT_EQ(m->interval.numerator, 0u);
}

TEST(V4l2FrameSource, NegotiatesTheChosenModeWithTheDriver)
{
	Opened o = openFake({}, sized(1280, 720));
	ASSERT_TRUE(o.source) << o.error;
	EXPECT_EQ(o.source->mode().pixelFormat, common::kFourccMjpeg);
	EXPECT_EQ(o.source->size(), cv::Size(1280, 720));
	EXPECT_DOUBLE_EQ(o.source->fps(), 30);
	EXPECT_EQ(o.stats->setFormatRequests, std::vector<uint32_t>{ common::kFourccMjpeg });
	EXPECT_TRUE(contains(o.source->describe(), "MJPG 1280x720 at 30 fps")) << o.source->describe();
	EXPECT_EQ(o.source->frameCountHint(), -1);
}

TEST(V4l2FrameSource, RateFromTheDriver)
{
	Opened o = openFake({}, sized(640, 480, 15));
	ASSERT_TRUE(o.source) << o.error;
	EXPECT_DOUBLE_EQ(o.source->fps(), 15);
	EXPECT_DOUBLE_EQ(o.stats->setFps, 15);
}

TEST(V4l2FrameSource, DriverThatCannotSetItsRateKeepsTheListedOne)
{
	FakeV4l2Script s;
	s.rateSettable = false;
	Opened o = openFake(s, sized(640, 480, 15));
	ASSERT_TRUE(o.source) << o.error;
	EXPECT_DOUBLE_EQ(o.source->fps(), 15);
}

TEST(V4l2FrameSource, RequestedFormatTheCameraLacks)
{
	CameraRequest r;
	r.pixelFormat = common::kFourccNv12;
	FakeV4l2Script s;
	s.formats.erase(s.formats.begin() + 1);
	const Opened o = openFake(s, r);
	ASSERT_FALSE(o.source);
	EXPECT_EQ(o.error, "/dev/video7: unsupported format: the camera has no NV12 (it offers YUYV, MJPG)");
}

/* ---- The buffer cycle ---- */

TEST(V4l2FrameSource, EveryBufferIsRequeuedAndFreedAtTheEnd)
{
	Opened o = openFake({});
	ASSERT_TRUE(o.source) << o.error;
	EXPECT_EQ(o.source->bufferCount(), 4u);
	EXPECT_EQ(o.stats->buffersAllocated, 4u);
	EXPECT_TRUE(o.stats->streaming);
	EXPECT_EQ(o.stats->queues, 4);
	for (int i = 0; i < 25; ++i) {
		Frame f;
		ASSERT_EQ(o.source->read(f), ReadStatus::Ok) << o.source->lastError();
		EXPECT_EQ(o.stats->userOwned, 0) << i;
	}
	EXPECT_EQ(o.stats->dequeues, 25);
	EXPECT_EQ(o.stats->queues, 4 + 25);
	EXPECT_EQ(o.stats->maxUserOwned, 1);
	o.source.reset();
	EXPECT_FALSE(o.stats->streaming);
	EXPECT_EQ(o.stats->buffersAllocated, 0u);
	EXPECT_EQ(o.stats->closes, 1);
}

TEST(V4l2FrameSource, DriverGrantsFewerBuffers)
{
	FakeV4l2Script s;
	s.maxBuffers = 3;
	Opened o = openFake(s);
	ASSERT_TRUE(o.source) << o.error;
	EXPECT_EQ(o.source->bufferCount(), 3u);
	Frame f;
	EXPECT_EQ(o.source->read(f), ReadStatus::Ok);

	s.maxBuffers = 1;
	const Opened one = openFake(s);
	ASSERT_FALSE(one.source);
	EXPECT_TRUE(contains(one.error, "granted 1 buffers")) << one.error;
	EXPECT_EQ(one.stats->buffersAllocated, 0u);
}

/* ---- Conversion of each format ---- */

TEST(V4l2FrameSource, YuyvWithRowPaddingConverts)
{
	FakeV4l2Script s;
	s.extraBytesPerLine = 64;
	Opened o = openFake(s);
	ASSERT_TRUE(o.source) << o.error;
	EXPECT_EQ(o.source->format().bytesPerLine, 640u * 2 + 64);
	Frame f;
	ASSERT_EQ(o.source->read(f), ReadStatus::Ok);
	EXPECT_EQ(f.bgr.size(), cv::Size(640, 480));
	expectFakePicture(f.bgr, 3);
}

TEST(V4l2FrameSource, Nv12WithRowPaddingConverts)
{
	FakeV4l2Script s;
	s.extraBytesPerLine = 32;
	CameraRequest r;
	r.pixelFormat = common::kFourccNv12;
	Opened o = openFake(s, r);
	ASSERT_TRUE(o.source) << o.error;
	Frame f;
	ASSERT_EQ(o.source->read(f), ReadStatus::Ok);
	EXPECT_EQ(f.bgr.size(), cv::Size(640, 480));
	expectFakePicture(f.bgr, 3);
}

TEST(V4l2FrameSource, MjpegConverts)
{
	CameraRequest r;
	r.pixelFormat = common::kFourccMjpeg;
	Opened o = openFake({}, r);
	ASSERT_TRUE(o.source) << o.error;
	Frame f;
	ASSERT_EQ(o.source->read(f), ReadStatus::Ok);
	EXPECT_EQ(f.bgr.size(), cv::Size(640, 480));
	expectFakePicture(f.bgr, 12);
}

TEST(V4l2FrameSource, CorruptAndShortFramesAreSkipped)
{
	FakeV4l2Script s;
	s.corruptFrames = { 1 };
	s.shortFrames = { 3 };
	Opened o = openFake(s);
	ASSERT_TRUE(o.source) << o.error;
	std::vector<int64_t> indices;
	for (int i = 0; i < 4; ++i) {
		Frame f;
		ASSERT_EQ(o.source->read(f), ReadStatus::Ok);
		indices.push_back(f.index);
		EXPECT_EQ(o.stats->userOwned, 0);
	}
	/* Frames 1 and 3 never reach the consumer; the clock shows them as gaps. */
	EXPECT_EQ(indices, (std::vector<int64_t>{ 0, 2, 4, 5 }));
	EXPECT_EQ(o.source->badFrames(), 2);
}

TEST(V4l2FrameSource, TransientDequeueErrorLosesOneFrame)
{
	FakeV4l2Script s;
	s.eioBeforeFrame = { 2 };
	Opened o = openFake(s);
	ASSERT_TRUE(o.source) << o.error;
	std::vector<int64_t> indices;
	for (int i = 0; i < 4; ++i) {
		Frame f;
		ASSERT_EQ(o.source->read(f), ReadStatus::Ok) << o.source->lastError();
		indices.push_back(f.index);
	}
	EXPECT_EQ(indices, (std::vector<int64_t>{ 0, 1, 3, 4 }));
	EXPECT_EQ(o.source->badFrames(), 1);
}

TEST(V4l2FrameSource, ManyUnusableFramesInARowAreAnError)
{
	FakeV4l2Script s;
	for (int i = 0; i < 40; ++i)
		s.corruptFrames.insert(i);
	Opened o = openFake(s);
	ASSERT_TRUE(o.source) << o.error;
	Frame f;
	EXPECT_EQ(o.source->read(f), ReadStatus::Error);
	EXPECT_TRUE(contains(o.source->lastError(), "30 frames in a row unusable")) << o.source->lastError();
	EXPECT_EQ(o.source->read(f), ReadStatus::Error);
	EXPECT_EQ(o.stats->buffersAllocated, 0u);
}

/* ---- The source clock ---- */

TEST(V4l2FrameSource, IndicesFollowDriverTimestampsWithGaps)
{
	FakeV4l2Script s;
	s.dropBeforeFrame = { 3, 5 };
	Opened o = openFake(s);
	ASSERT_TRUE(o.source) << o.error;
	std::vector<int64_t> indices;
	std::vector<double> times;
	for (int i = 0; i < 7; ++i) {
		Frame f;
		ASSERT_EQ(o.source->read(f), ReadStatus::Ok);
		indices.push_back(f.index);
		times.push_back(f.timestampSec);
	}
	EXPECT_EQ(indices, (std::vector<int64_t>{ 0, 1, 2, 4, 5, 7, 8 }));
	for (std::size_t i = 0; i < indices.size(); ++i)
		EXPECT_NEAR(times[i], indices[i] / 30.0, 1e-6);
	EXPECT_EQ(o.source->skippedFrames(), 2);
}

TEST(V4l2FrameSource, IndicesFromSequenceWithoutTimestamps)
{
	FakeV4l2Script s;
	s.timestamps = false;
	s.dropBeforeFrame = { 2 };
	Opened o = openFake(s, sized(640, 480, 15));
	ASSERT_TRUE(o.source) << o.error;
	std::vector<int64_t> indices;
	for (int i = 0; i < 4; ++i) {
		Frame f;
		ASSERT_EQ(o.source->read(f), ReadStatus::Ok);
		indices.push_back(f.index);
		EXPECT_NEAR(f.timestampSec, f.index / 15.0, 1e-9);
	}
	EXPECT_EQ(indices, (std::vector<int64_t>{ 0, 1, 3, 4 }));
}

/* ---- Unplug and recovery ---- */

TEST(V4l2FrameSource, UnplugWaitsAndRecovers)
{
	FakeV4l2Script s;
	s.unplugAfterFrames = 5;
	s.reappearAfterOpens = 3;
	Opened o = openFake(s);
	ASSERT_TRUE(o.source) << o.error;
	int64_t last = -1;
	for (int i = 0; i < 5; ++i) {
		Frame f;
		ASSERT_EQ(o.source->read(f), ReadStatus::Ok);
		last = f.index;
	}

	Frame f;
	f.index = -42;
	ASSERT_EQ(o.source->read(f), ReadStatus::Waiting);
	EXPECT_EQ(f.index, -42); /* untouched */
	EXPECT_TRUE(o.source->unplugged());
	EXPECT_EQ(o.source->lastError(), "/dev/video7: unplugged, waiting for it to come back");
	EXPECT_EQ(o.stats->buffersAllocated, 0u);

	/* Three opens fail (the node is not back), each read says so. */
	for (int i = 0; i < 3; ++i) {
		ASSERT_EQ(o.source->read(f), ReadStatus::Waiting) << i;
		EXPECT_TRUE(contains(o.source->lastError(), "unplugged, waiting for it to come back (")) << o.source->lastError();
		EXPECT_TRUE(contains(o.source->lastError(), "no such device")) << o.source->lastError();
	}
	EXPECT_EQ(o.stats->failedOpens, 3);

	/* Back with the same mode; numbers continue on the clock. */
	ASSERT_EQ(o.source->read(f), ReadStatus::Ok) << o.source->lastError();
	EXPECT_FALSE(o.source->unplugged());
	EXPECT_GT(f.index, last);
	EXPECT_EQ(o.stats->streamOns, 2);
	EXPECT_EQ(o.stats->format.pixelFormat, common::kFourccYuyv);
	EXPECT_EQ(o.stats->format.width, 640);
	expectFakePicture(f.bgr, 3);
	int64_t prev = f.index;
	for (int i = 0; i < 5; ++i) {
		ASSERT_EQ(o.source->read(f), ReadStatus::Ok);
		EXPECT_EQ(f.index, prev + 1);
		prev = f.index;
		EXPECT_EQ(o.stats->userOwned, 0);
	}
}

TEST(V4l2FrameSource, ReopenAttemptsAreSpacedByTheInterval)
{
	FakeV4l2Script s;
	s.unplugAfterFrames = 0;
	s.reappearAfterOpens = 1000;
	V4l2FrameSource::Options opt = fastOptions();
	opt.reopenInterval = std::chrono::milliseconds(30);
	Opened o = openFake(s, {}, opt);
	ASSERT_TRUE(o.source) << o.error;
	Frame f;
	ASSERT_EQ(o.source->read(f), ReadStatus::Waiting);
	const auto t0 = std::chrono::steady_clock::now();
	for (int i = 0; i < 3; ++i)
		ASSERT_EQ(o.source->read(f), ReadStatus::Waiting);
	const auto elapsed = std::chrono::steady_clock::now() - t0;
	EXPECT_GE(elapsed, std::chrono::milliseconds(85));
	EXPECT_EQ(o.stats->failedOpens, 3);
}

TEST(V4l2FrameSource, NeverEndsWhileUnplugged)
{
	FakeV4l2Script s;
	s.unplugAfterFrames = 1;
	s.reappearAfterOpens = 1000;
	Opened o = openFake(s);
	ASSERT_TRUE(o.source) << o.error;
	Frame f;
	ASSERT_EQ(o.source->read(f), ReadStatus::Ok);
	for (int i = 0; i < 20; ++i)
		ASSERT_EQ(o.source->read(f), ReadStatus::Waiting);
}

/* ---- The real device ---- */

TEST(V4l2CaptureDevice, RealDeviceErrors)
{
	auto dev = createV4l2CaptureDevice();
	auto none = dev->open("/dev/video-facewire-absent");
	ASSERT_FALSE(none.ok());
	EXPECT_EQ(none.error().kind, V4l2ErrorKind::NoDevice);
	EXPECT_TRUE(contains(none.error().message, "no such device")) << none.error().message;
	/* /dev/null opens but answers no V4L2 ioctl. */
	auto notV4l2 = dev->open("/dev/null");
	ASSERT_FALSE(notV4l2.ok());
	EXPECT_EQ(notV4l2.error().kind, V4l2ErrorKind::NotV4l2);
	EXPECT_TRUE(contains(notV4l2.error().message, "not a V4L2 device")) << notV4l2.error().message;
	/* Not a character device at all. */
	auto dir = dev->open("/tmp");
	ASSERT_FALSE(dir.ok());
	EXPECT_EQ(dir.error().kind, V4l2ErrorKind::NotV4l2) << dir.error().message;
	/* Calls on a closed device fail cleanly. */
	dev->close();
	EXPECT_FALSE(dev->enumFormats().ok());
	EXPECT_TRUE(dev->streamOn());
}

TEST(V4l2CaptureDevice, RealCaptureDeviceIfPresent)
{
	const std::string path = "/dev/video0";
	if (!std::filesystem::exists(path))
		GTEST_SKIP() << "no " << path << " on this machine";
	{
		auto dev = createV4l2CaptureDevice();
		auto caps = dev->open(path);
		if (!caps)
			GTEST_SKIP() << caps.error().message;
		if (auto err = checkCaptureCapability(*caps, path))
			GTEST_SKIP() << err.message;
	}
	auto src = V4l2FrameSource::open(path, {}, createV4l2CaptureDevice());
	ASSERT_TRUE(src.ok()) << src.error();
	int ok = 0;
	for (int i = 0; i < 10; ++i) {
		Frame f;
		const ReadStatus st = (*src)->read(f);
		ASSERT_NE(st, ReadStatus::Error) << (*src)->lastError();
		if (st == ReadStatus::Ok) {
			EXPECT_EQ(f.bgr.type(), CV_8UC3);
			EXPECT_EQ(f.bgr.size(), (*src)->size());
			++ok;
		}
	}
	EXPECT_GT(ok, 0);
}
