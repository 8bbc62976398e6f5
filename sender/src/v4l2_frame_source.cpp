/* SPDX-License-Identifier: MIT */
/* V4l2FrameSource: frames from a V4L2 camera (mmap streaming), converted to BGR, numbered on the camera's clock. */
#include "facewire/sender/v4l2_frame_source.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <thread>
#include <tuple>

#include <fmt/format.h>

#include "facewire/common/log.h"
#include "facewire/common/pixel_format_conversion.h"

namespace facewire::sender {

namespace {

using Clock = std::chrono::steady_clock;

/* Fewer than this and the driver cannot fill one buffer while we convert another. */
constexpr uint32_t kMinBuffers = 2;
/* This many unusable frames in a row means the stream itself is broken. */
constexpr int kMaxConsecutiveBadFrames = 30;
/* A bad frame is logged once, then every this many. */
constexpr int64_t kBadFrameLogEvery = 100;
/* Rates are equal within this (30000/1001 vs 29.97). */
constexpr double kFpsEpsilon = 0.01;

/* Lower is preferred; -1 for formats facewire cannot convert. */
int formatRank(uint32_t fourcc)
{
	switch (fourcc) {
	case common::kFourccYuyv:
		return 0;
	case common::kFourccNv12:
		return 1;
	case common::kFourccMjpeg:
		return 2;
	default:
		return -1;
	}
}

std::string offeredFormats(const std::vector<V4l2FormatModes> &modes)
{
	std::string s;
	for (const V4l2FormatModes &m : modes) {
		if (!s.empty())
			s += ", ";
		s += common::fourccName(m.format.pixelFormat);
	}
	return s.empty() ? std::string("none") : s;
}

/* `want` moved into [lo, hi] on the grid lo + k * step. */
int snap(int want, int lo, int hi, int step)
{
	if (hi < lo)
		return lo;
	const int clamped = std::clamp(want, lo, hi);
	const int k = (clamped - lo + step / 2) / step;
	return std::min(lo + k * step, hi);
}

/* An interval for `fps` as a fraction V4L2 drivers take well. */
V4l2Fraction intervalFor(double fps)
{
	const double rounded = std::round(fps);
	if (std::abs(fps - rounded) < 1e-6)
		return { 1, static_cast<uint32_t>(rounded) };
	return { 1000, static_cast<uint32_t>(std::lround(fps * 1000)) };
}

struct Candidate {
	V4l2Mode mode;
	double fps = 0; /* 0: unknown */
};

/* The rate of `ranges` closest to `target`; fps 0 if they list none. */
Candidate bestInterval(V4l2Mode mode, const std::vector<V4l2FrameIntervalRange> &ranges, double target)
{
	Candidate best{ mode, 0 };
	bool have = false;
	for (const V4l2FrameIntervalRange &r : ranges) {
		const double hi = r.min.fps(), lo = r.max.fps();
		if (hi <= 0)
			continue;
		double fps;
		V4l2Fraction interval;
		if (r.min.numerator == r.max.numerator && r.min.denominator == r.max.denominator) {
			fps = hi;
			interval = r.min;
		} else {
			fps = std::clamp(target, std::min(lo, hi), hi);
			interval = intervalFor(fps);
		}
		const double d = std::abs(fps - target), bestD = std::abs(best.fps - target);
		if (!have || d < bestD - kFpsEpsilon || (std::abs(d - bestD) <= kFpsEpsilon && fps > best.fps)) {
			best.mode.interval = interval;
			best.fps = fps;
			have = true;
		}
	}
	return best;
}

} /* namespace */

std::string describeV4l2Mode(const V4l2Mode &mode)
{
	const double fps = mode.interval.fps();
	return fmt::format("{} {}x{} at {}", common::fourccName(mode.pixelFormat), mode.width, mode.height,
			   fps > 0 ? fmt::format("{:.4g} fps", fps) : std::string("the driver's rate"));
}

common::Result<V4l2Mode, std::string> chooseV4l2Mode(const std::vector<V4l2FormatModes> &modes,
						      const CameraRequest &request)
{
	if (request.pixelFormat) {
		const uint32_t want = *request.pixelFormat;
		if (formatRank(want) < 0)
			return common::unexpected(fmt::format("unsupported format {}: facewire reads YUYV, NV12 "
							      "and MJPG",
							      common::fourccName(want)));
		const bool offered = std::any_of(modes.begin(), modes.end(), [&](const V4l2FormatModes &m) {
			return m.format.pixelFormat == want;
		});
		if (!offered)
			return common::unexpected(fmt::format("unsupported format: the camera has no {} (it offers {})",
							      common::fourccName(want), offeredFormats(modes)));
	}

	const cv::Size target = request.size.value_or(cv::Size(kDefaultCameraWidth, kDefaultCameraHeight));
	const double targetFps = request.fps.value_or(kDefaultCameraFps);
	const double targetArea = static_cast<double>(target.area());

	/* Lexicographic score, lower is better; see the header for the order. */
	using Score = std::tuple<int, double, double, int, double, double>;
	bool have = false;
	Score bestScore;
	V4l2Mode best;

	auto consider = [&](const Candidate &c) {
		const double area = static_cast<double>(c.mode.width) * c.mode.height;
		const bool exact = c.mode.width == target.width && c.mode.height == target.height;
		double shortfall = c.fps > 0 ? std::max(0.0, targetFps - c.fps) : 0.0;
		if (shortfall < kFpsEpsilon)
			shortfall = 0;
		const double fpsDistance = c.fps > 0 ? std::abs(c.fps - targetFps) : 0.0;
		const Score s{ exact ? 0 : 1, std::abs(area - targetArea), shortfall,
			       formatRank(c.mode.pixelFormat), std::round(fpsDistance / kFpsEpsilon), -c.fps };
		if (!have || s < bestScore) {
			bestScore = s;
			best = c.mode;
			have = true;
		}
	};

	for (const V4l2FormatModes &fm : modes) {
		const uint32_t fourcc = fm.format.pixelFormat;
		if (formatRank(fourcc) < 0 || (request.pixelFormat && fourcc != *request.pixelFormat))
			continue;
		if (fm.sizes.empty()) {
			/* The driver lists no sizes: ask for the target, S_FMT will adjust. */
			consider({ { fourcc, target.width, target.height, {} }, 0 });
			continue;
		}
		for (const V4l2SizeModes &sm : fm.sizes) {
			const V4l2FrameSizeRange &r = sm.size;
			V4l2Mode m{ fourcc, snap(target.width, r.minWidth, r.maxWidth, r.stepWidth),
				    snap(target.height, r.minHeight, r.maxHeight, r.stepHeight), {} };
			consider(bestInterval(m, sm.intervals, targetFps));
		}
	}

	if (!have)
		return common::unexpected(fmt::format("unsupported format: the camera offers {}, facewire reads "
						      "YUYV, NV12 and MJPG",
						      offeredFormats(modes)));
	return best;
}

common::Result<std::unique_ptr<V4l2FrameSource>, std::string>
V4l2FrameSource::open(const std::string &path, const CameraRequest &request,
		      std::unique_ptr<V4l2CaptureDevice> device)
{
	return open(path, request, std::move(device), Options{});
}

common::Result<std::unique_ptr<V4l2FrameSource>, std::string>
V4l2FrameSource::open(const std::string &path, const CameraRequest &request,
		      std::unique_ptr<V4l2CaptureDevice> device, const Options &options)
{
	if (!device)
		return common::unexpected(fmt::format("{}: no device", path));
	auto caps = device->open(path);
	if (!caps)
		return common::unexpected(caps.error().message);
	if (auto err = checkCaptureCapability(*caps, path))
		return common::unexpected(err.message);

	auto modes = enumerateModes(*device);
	if (!modes)
		return common::unexpected(modes.error().message);
	auto mode = chooseV4l2Mode(*modes, request);
	if (!mode)
		return common::unexpected(fmt::format("{}: {}", path, mode.error()));

	const double fps = mode->interval.fps() > 0 ? mode->interval.fps() : request.fps.value_or(kDefaultCameraFps);
	std::unique_ptr<V4l2FrameSource> src(
		new V4l2FrameSource(path, std::move(device), options, *caps, *mode, fps));

	if (auto err = src->configure(false))
		return common::unexpected(err.message);
	if (auto err = src->startStreaming())
		return common::unexpected(err.message);

	const cv::Size asked = request.size.value_or(cv::Size(kDefaultCameraWidth, kDefaultCameraHeight));
	FW_LOG(Capture, info, "{}: {}: streaming {} (asked {}x{} at {:.4g} fps{}), {} buffers", path, caps->card,
	       describeV4l2Mode(src->mode_), asked.width, asked.height, request.fps.value_or(kDefaultCameraFps),
	       request.size || request.fps ? "" : ", the default", src->buffers_.size());
	return src;
}

V4l2FrameSource::V4l2FrameSource(std::string path, std::unique_ptr<V4l2CaptureDevice> device,
				 const Options &options, V4l2Capability caps, V4l2Mode mode, double nominalFps)
	: path_(std::move(path)), device_(std::move(device)), options_(options), caps_(std::move(caps)),
	  mode_(mode), clock_(nominalFps)
{
}

V4l2FrameSource::~V4l2FrameSource()
{
	stopStreaming();
	device_->close();
}

V4l2Error V4l2FrameSource::configure(bool reopening)
{
	V4l2PixFormat want;
	want.pixelFormat = mode_.pixelFormat;
	want.width = mode_.width;
	want.height = mode_.height;
	auto got = device_->setFormat(want);
	if (!got)
		return got.error();
	if (got->pixelFormat != want.pixelFormat)
		return { V4l2ErrorKind::Unsupported, 0,
			 fmt::format("{}: unsupported format: the driver gave {} when asked for {}", path_,
				     common::fourccName(got->pixelFormat), common::fourccName(want.pixelFormat)) };
	if (reopening) {
		if (got->width != format_.width || got->height != format_.height)
			return { V4l2ErrorKind::Unsupported, 0,
				 fmt::format("{}: came back as {}x{}, was {}x{}", path_, got->width, got->height,
					     format_.width, format_.height) };
	} else if (got->width != want.width || got->height != want.height) {
		FW_LOG(Capture, warn, "{}: driver adjusted {}x{} to {}x{}", path_, want.width, want.height, got->width,
		       got->height);
		mode_.width = got->width;
		mode_.height = got->height;
	}
	format_ = *got;

	const V4l2Fraction interval = mode_.interval.numerator ? mode_.interval : intervalFor(clock_.nominalFps());
	auto rate = device_->setFrameInterval(interval);
	if (!rate)
		return rate.error();
	if (!reopening) {
		if (*rate && (*rate)->fps() > 0) {
			if (std::abs((*rate)->fps() - interval.fps()) > kFpsEpsilon)
				FW_LOG(Capture, warn, "{}: driver set {:.4g} fps when asked for {:.4g}", path_,
				       (*rate)->fps(), interval.fps());
			mode_.interval = **rate;
			clock_ = FrameClock((*rate)->fps());
		} else if (!mode_.interval.numerator) {
			FW_LOG(Capture, warn, "{}: the driver neither lists nor sets its rate; numbering frames at "
					      "{:.4g} fps",
			       path_, clock_.nominalFps());
		}
	}
	return {};
}

V4l2Error V4l2FrameSource::startStreaming()
{
	auto granted = device_->requestBuffers(options_.bufferCount);
	if (!granted)
		return granted.error();
	if (*granted < kMinBuffers) {
		(void)device_->requestBuffers(0);
		return { V4l2ErrorKind::Other, 0,
			 fmt::format("{}: the driver granted {} buffers, streaming needs {}", path_, *granted,
				     kMinBuffers) };
	}
	buffers_.clear();
	for (uint32_t i = 0; i < *granted; ++i) {
		auto map = device_->mapBuffer(i);
		if (!map) {
			buffers_.clear();
			(void)device_->requestBuffers(0);
			return map.error();
		}
		buffers_.push_back({ *map });
	}
	for (uint32_t i = 0; i < *granted; ++i) {
		if (auto err = device_->queueBuffer(i)) {
			stopStreaming();
			return err;
		}
	}
	if (auto err = device_->streamOn()) {
		stopStreaming();
		return err;
	}
	streaming_ = true;
	return {};
}

void V4l2FrameSource::stopStreaming()
{
	/* Errors ignored: this also runs on a device that is gone. */
	if (streaming_)
		(void)device_->streamOff();
	streaming_ = false;
	if (!buffers_.empty()) {
		buffers_.clear();
		(void)device_->requestBuffers(0);
	}
}

ReadStatus V4l2FrameSource::fail(std::string why)
{
	error_ = std::move(why);
	FW_LOG(Capture, error, "{}", error_);
	failed_ = true;
	stopStreaming();
	device_->close();
	return ReadStatus::Error;
}

ReadStatus V4l2FrameSource::handleError(const V4l2Error &e)
{
	if (e.kind == V4l2ErrorKind::Unplugged) {
		enterUnplugged(e);
		return ReadStatus::Waiting;
	}
	return fail(e.message);
}

void V4l2FrameSource::enterUnplugged(const V4l2Error &e)
{
	FW_LOG(Capture, warn, "{}; waiting for it to come back", e.message);
	error_ = fmt::format("{}: unplugged, waiting for it to come back", path_);
	stopStreaming();
	device_->close();
	unplugged_ = true;
	clock_.restart();
	nextReopen_ = Clock::now() + options_.reopenInterval;
}

bool V4l2FrameSource::tryReopen()
{
	if (Clock::now() < nextReopen_)
		std::this_thread::sleep_until(nextReopen_);
	nextReopen_ = Clock::now() + options_.reopenInterval;

	auto waiting = [&](const std::string &why) {
		error_ = fmt::format("{}: unplugged, waiting for it to come back ({})", path_, why);
		FW_LOG(Capture, debug, "{}", error_);
		stopStreaming();
		device_->close();
		return false;
	};

	auto caps = device_->open(path_);
	if (!caps)
		return waiting(caps.error().message);
	if (auto err = checkCaptureCapability(*caps, path_))
		return waiting(err.message);
	if (auto err = configure(true))
		return waiting(err.message);
	if (auto err = startStreaming())
		return waiting(err.message);

	caps_ = *caps;
	unplugged_ = false;
	error_.clear();
	FW_LOG(Capture, info, "{}: camera is back, streaming {} again", path_, describeV4l2Mode(mode_));
	return true;
}

ReadStatus V4l2FrameSource::read(Frame &out)
{
	if (failed_)
		return ReadStatus::Error;
	if (unplugged_ && !tryReopen())
		return ReadStatus::Waiting;

	const Clock::time_point deadline = Clock::now() + options_.frameTimeout;
	for (;;) {
		const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
		if (left.count() <= 0) {
			error_ = fmt::format("{}: no frame from the camera in {} ms", path_,
					     options_.frameTimeout.count());
			return ReadStatus::Waiting;
		}
		auto ready = device_->waitReadable(static_cast<int>(left.count()));
		if (!ready)
			return handleError(ready.error());
		if (!*ready)
			continue;

		auto dq = device_->dequeueBuffer();
		if (!dq) {
			if (dq.error().kind == V4l2ErrorKind::WouldBlock)
				continue;
			/* EIO: a frame lost to a transient fault (signal loss); the stream goes on. */
			if (dq.error().errnum == EIO) {
				++badFrames_;
				if (++consecutiveBadFrames_ >= kMaxConsecutiveBadFrames)
					return fail(fmt::format("{}: {} frames in a row lost ({})", path_,
								consecutiveBadFrames_, dq.error().message));
				continue;
			}
			return handleError(dq.error());
		}
		if (dq->index >= buffers_.size())
			return fail(fmt::format("{}: driver returned buffer {} of {}", path_, dq->index,
						buffers_.size()));

		/* Convert, then hand the buffer back before anything else can return. */
		const V4l2MappedBuffer &map = buffers_[dq->index].map;
		std::size_t used = std::min<std::size_t>(dq->bytesUsed, map.length);
		if (used == 0 && mode_.pixelFormat != common::kFourccMjpeg)
			used = std::min<std::size_t>(format_.sizeImage, map.length);
		common::Result<cv::Mat, common::ConversionError> bgr =
			common::unexpected(common::ConversionError::ShortBuffer);
		if (!dq->error)
			bgr = common::convertToBgr(mode_.pixelFormat, { map.data, used, format_.width, format_.height,
									 format_.bytesPerLine });
		const V4l2Error requeue = device_->queueBuffer(dq->index);

		if (!bgr) {
			++badFrames_;
			const std::string why = dq->error ? std::string("the driver flagged it corrupt")
							  : common::conversionErrorName(bgr.error());
			if (badFrames_ % kBadFrameLogEvery == 1)
				FW_LOG(Capture, warn, "{}: frame {} dropped: {} ({} so far)", path_, dq->sequence, why,
				       badFrames_);
			if (++consecutiveBadFrames_ >= kMaxConsecutiveBadFrames)
				return fail(fmt::format("{}: {} frames in a row unusable ({}, {} bytes)", path_,
							consecutiveBadFrames_, why, used));
			if (requeue)
				return handleError(requeue);
			continue;
		}
		consecutiveBadFrames_ = 0;

		const FrameClock::Stamp st = clock_.stamp(dq->timestampUs, dq->sequence, Clock::now());
		out.bgr = std::move(*bgr);
		out.index = st.index;
		out.timestampSec = st.timestampSec;
		if (requeue) {
			/* The frame is good; the next read() sees the state the error left. */
			if (requeue.kind == V4l2ErrorKind::Unplugged)
				enterUnplugged(requeue);
			else
				(void)fail(requeue.message);
		}
		return ReadStatus::Ok;
	}
}

std::string V4l2FrameSource::describe() const
{
	return fmt::format("v4l2 {}: {} ({}), {}", path_, caps_.card, caps_.driver, describeV4l2Mode(mode_));
}

} /* namespace facewire::sender */
