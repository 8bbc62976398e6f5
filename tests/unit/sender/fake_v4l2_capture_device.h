/* SPDX-License-Identifier: MIT */
/* A fake V4L2 capture driver: formats, S_FMT rounding, a buffer ring, generated frames, scripted errors and unplug. */
#pragma once

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <linux/videodev2.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "facewire/common/pixel_format_conversion.h"
#include "facewire/sender/v4l2_capture_device.h"

namespace facewire::sender::test {

/* The picture every fake frame shows: left half red, right half blue. */
inline const cv::Vec3b kFakeLeftBgr(0, 0, 255);
inline const cv::Vec3b kFakeRightBgr(255, 0, 0);
/* The same colours in BT.601 limited-range YCbCr. */
struct FakeYuv {
	uint8_t y, u, v;
};
inline constexpr FakeYuv kFakeLeftYuv = { 81, 90, 240 };
inline constexpr FakeYuv kFakeRightYuv = { 41, 240, 110 };
/* Written into row padding; must never show in a converted frame. */
inline constexpr uint8_t kFakePadding = 0xaa;

struct FakeSize {
	cv::Size size;
	std::vector<double> fps; /* discrete rates at this size; empty: none listed */
};

struct FakeFormat {
	uint32_t fourcc = 0;
	std::vector<FakeSize> sizes;
	/* Set: one stepwise size range instead of `sizes` (whose first entry gives the rates). */
	bool stepwise = false;
	cv::Size minSize{}, maxSize{}, step{ 1, 1 };
};

/* What the fake driver offers and what goes wrong, all set before the test runs. */
struct FakeV4l2Script {
	V4l2Capability caps{ "fakecam", "Fake Camera", "usb-fake-1",
			     V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING };
	std::vector<FakeFormat> formats{
		{ common::kFourccYuyv, { { { 640, 480 }, { 30, 15 } }, { { 320, 240 }, { 30 } } } },
		{ common::kFourccNv12, { { { 640, 480 }, { 30 } } } },
		{ common::kFourccMjpeg, { { { 640, 480 }, { 30 } }, { { 1280, 720 }, { 30 } } } },
	};
	/* Padding added to every row of YUYV and NV12. */
	uint32_t extraBytesPerLine = 0;
	/* REQBUFS grants at most this many. */
	uint32_t maxBuffers = 8;
	/* S_PARM works (V4L2_CAP_TIMEPERFRAME). */
	bool rateSettable = true;

	/* The first openFailures opens fail with openErrno (-1: every open). */
	int openErrno = 0;
	int openFailures = -1;
	/* S_FMT fails with this errno (EBUSY: another program streams). */
	int setFormatErrno = 0;

	/* After this many frames handed out, the device is gone: ENODEV everywhere. */
	int unplugAfterFrames = -1;
	/* Once unplugged, this many opens fail with ENOENT before the node is back. */
	int reappearAfterOpens = 0;
	/* Before handing out the frame with these counts (0-based), the driver drops one frame. */
	std::set<int> dropBeforeFrame;
	/* Frames with these counts come flagged V4L2_BUF_FLAG_ERROR. */
	std::set<int> corruptFrames;
	/* Frames with these counts come with bytesused one short. */
	std::set<int> shortFrames;
	/* DQBUF fails with EIO once before the frame with this count (a lost frame). */
	std::set<int> eioBeforeFrame;
	/* false: no timestamps, only sequence numbers. */
	bool timestamps = true;
	int64_t firstTimestampUs = 5'000'000'000;
};

/* What the fake saw; shared with the test so it outlives the device. */
struct FakeV4l2Stats {
	int opens = 0;
	int failedOpens = 0;
	int closes = 0;
	int framesDelivered = 0;
	int dequeues = 0;
	int queues = 0;
	int userOwned = 0; /* dequeued and not yet queued again */
	int maxUserOwned = 0;
	uint32_t buffersAllocated = 0;
	bool streaming = false;
	bool unplugged = false;
	int streamOns = 0;
	V4l2PixFormat format;
	std::vector<uint32_t> setFormatRequests;
	double setFps = 0;
};

class FakeV4l2CaptureDevice : public V4l2CaptureDevice
{
public:
	explicit FakeV4l2CaptureDevice(FakeV4l2Script script,
				       std::shared_ptr<FakeV4l2Stats> stats = std::make_shared<FakeV4l2Stats>())
		: s_(std::move(script)), stats_(std::move(stats)), timeBaseUs_(s_.firstTimestampUs)
	{
	}
	~FakeV4l2CaptureDevice() override { close(); }

	std::shared_ptr<FakeV4l2Stats> stats() const { return stats_; }

	common::Result<V4l2Capability, V4l2Error> open(const std::string &path) override
	{
		close();
		path_ = path;
		if (s_.openErrno && (s_.openFailures < 0 || stats_->failedOpens < s_.openFailures)) {
			++stats_->failedOpens;
			return common::unexpected(makeV4l2Error(s_.openErrno, path, "open"));
		}
		if (stats_->unplugged) {
			if (pendingReappear_ > 0) {
				--pendingReappear_;
				++stats_->failedOpens;
				return common::unexpected(makeV4l2Error(ENOENT, path, "open"));
			}
			stats_->unplugged = false;
			/* A replugged camera counts its frames from zero again. */
			sequence_ = 0;
			timeBaseUs_ += 60'000'000;
		}
		open_ = true;
		++stats_->opens;
		return s_.caps;
	}

	common::Result<std::vector<V4l2FormatDescription>, V4l2Error> enumFormats() override
	{
		if (auto e = check("VIDIOC_ENUM_FMT"))
			return common::unexpected(std::move(e));
		std::vector<V4l2FormatDescription> out;
		for (const FakeFormat &f : s_.formats)
			out.push_back({ f.fourcc, common::fourccName(f.fourcc), f.fourcc == common::kFourccMjpeg });
		return out;
	}

	common::Result<std::vector<V4l2FrameSizeRange>, V4l2Error> enumFrameSizes(uint32_t fourcc) override
	{
		if (auto e = check("VIDIOC_ENUM_FRAMESIZES"))
			return common::unexpected(std::move(e));
		std::vector<V4l2FrameSizeRange> out;
		const FakeFormat *f = find(fourcc);
		if (!f)
			return out;
		if (f->stepwise) {
			out.push_back({ f->minSize.width, f->minSize.height, f->maxSize.width, f->maxSize.height,
					f->step.width, f->step.height });
			return out;
		}
		for (const FakeSize &s : f->sizes)
			out.push_back({ s.size.width, s.size.height, s.size.width, s.size.height, 1, 1 });
		return out;
	}

	common::Result<std::vector<V4l2FrameIntervalRange>, V4l2Error>
	enumFrameIntervals(uint32_t fourcc, int width, int height) override
	{
		if (auto e = check("VIDIOC_ENUM_FRAMEINTERVALS"))
			return common::unexpected(std::move(e));
		std::vector<V4l2FrameIntervalRange> out;
		for (double fps : ratesAt(fourcc, { width, height })) {
			const V4l2Fraction f = fraction(fps);
			out.push_back({ f, f });
		}
		return out;
	}

	common::Result<V4l2PixFormat, V4l2Error> setFormat(const V4l2PixFormat &wanted) override
	{
		if (auto e = check("VIDIOC_S_FMT"))
			return common::unexpected(std::move(e));
		stats_->setFormatRequests.push_back(wanted.pixelFormat);
		if (s_.setFormatErrno)
			return common::unexpected(makeV4l2Error(s_.setFormatErrno, path_, "VIDIOC_S_FMT"));
		if (stats_->buffersAllocated)
			return common::unexpected(makeV4l2Error(EBUSY, path_, "VIDIOC_S_FMT"));
		/* Like real drivers: an unknown format becomes the first one, the size the nearest. */
		const FakeFormat *f = find(wanted.pixelFormat);
		if (!f)
			f = &s_.formats.front();
		V4l2PixFormat got;
		got.pixelFormat = f->fourcc;
		const cv::Size sz = nearestSize(*f, { wanted.width, wanted.height });
		got.width = sz.width;
		got.height = sz.height;
		if (f->fourcc == common::kFourccYuyv) {
			got.bytesPerLine = 2 * static_cast<uint32_t>(sz.width) + s_.extraBytesPerLine;
			got.sizeImage = got.bytesPerLine * static_cast<uint32_t>(sz.height);
		} else if (f->fourcc == common::kFourccNv12) {
			got.bytesPerLine = static_cast<uint32_t>(sz.width) + s_.extraBytesPerLine;
			got.sizeImage = got.bytesPerLine * static_cast<uint32_t>(sz.height) * 3 / 2;
		} else {
			got.bytesPerLine = 0;
			got.sizeImage = static_cast<uint32_t>(sz.area()) * 2;
		}
		stats_->format = got;
		fps_ = 0;
		return got;
	}

	common::Result<std::optional<V4l2Fraction>, V4l2Error> setFrameInterval(V4l2Fraction interval) override
	{
		if (auto e = check("VIDIOC_S_PARM"))
			return common::unexpected(std::move(e));
		if (!s_.rateSettable)
			return std::optional<V4l2Fraction>();
		const std::vector<double> rates =
			ratesAt(stats_->format.pixelFormat, { stats_->format.width, stats_->format.height });
		if (rates.empty())
			return std::optional<V4l2Fraction>();
		const double want = interval.fps();
		double best = rates.front();
		for (double r : rates)
			if (std::abs(r - want) < std::abs(best - want))
				best = r;
		fps_ = best;
		stats_->setFps = best;
		return std::optional<V4l2Fraction>(fraction(best));
	}

	common::Result<uint32_t, V4l2Error> requestBuffers(uint32_t count) override
	{
		if (auto e = check("VIDIOC_REQBUFS"))
			return common::unexpected(std::move(e));
		if (stats_->streaming)
			return common::unexpected(makeV4l2Error(EBUSY, path_, "VIDIOC_REQBUFS"));
		freeBuffers();
		const uint32_t n = std::min(count, s_.maxBuffers);
		buffers_.assign(n, Buffer{});
		for (Buffer &b : buffers_)
			b.data.assign(stats_->format.sizeImage, 0);
		stats_->buffersAllocated = n;
		return n;
	}

	common::Result<V4l2MappedBuffer, V4l2Error> mapBuffer(uint32_t index) override
	{
		if (auto e = check("VIDIOC_QUERYBUF"))
			return common::unexpected(std::move(e));
		if (index >= buffers_.size())
			return common::unexpected(makeV4l2Error(EINVAL, path_, "VIDIOC_QUERYBUF"));
		return V4l2MappedBuffer{ buffers_[index].data.data(), buffers_[index].data.size() };
	}

	V4l2Error queueBuffer(uint32_t index) override
	{
		if (auto e = check("VIDIOC_QBUF"))
			return e;
		if (index >= buffers_.size() || buffers_[index].queued)
			return makeV4l2Error(EINVAL, path_, "VIDIOC_QBUF");
		if (buffers_[index].userOwned) {
			buffers_[index].userOwned = false;
			--stats_->userOwned;
		}
		buffers_[index].queued = true;
		queue_.push_back(index);
		++stats_->queues;
		return {};
	}

	common::Result<V4l2DequeuedBuffer, V4l2Error> dequeueBuffer() override
	{
		if (auto e = check("VIDIOC_DQBUF"))
			return common::unexpected(std::move(e));
		if (unplugNow())
			return common::unexpected(makeV4l2Error(ENODEV, path_, "VIDIOC_DQBUF"));
		if (!stats_->streaming)
			return common::unexpected(makeV4l2Error(EINVAL, path_, "VIDIOC_DQBUF"));
		if (queue_.empty())
			return common::unexpected(makeV4l2Error(EAGAIN, path_, "VIDIOC_DQBUF"));

		const int n = stats_->framesDelivered;
		if (s_.eioBeforeFrame.erase(n)) {
			++sequence_;
			return common::unexpected(makeV4l2Error(EIO, path_, "VIDIOC_DQBUF"));
		}
		if (s_.dropBeforeFrame.count(n))
			++sequence_;
		const uint32_t index = queue_.front();
		queue_.pop_front();
		Buffer &b = buffers_[index];
		b.queued = false;
		b.userOwned = true;
		++stats_->userOwned;
		stats_->maxUserOwned = std::max(stats_->maxUserOwned, stats_->userOwned);
		++stats_->dequeues;

		V4l2DequeuedBuffer d;
		d.index = index;
		d.bytesUsed = fill(b.data);
		if (s_.shortFrames.count(n))
			d.bytesUsed -= 1;
		d.sequence = sequence_;
		const double fps = fps_ > 0 ? fps_ : 30.0;
		if (s_.timestamps)
			d.timestampUs = timeBaseUs_ + std::llround(sequence_ * 1e6 / fps);
		d.error = s_.corruptFrames.count(n) > 0;
		++sequence_;
		++stats_->framesDelivered;
		return d;
	}

	V4l2Error streamOn() override
	{
		if (auto e = check("VIDIOC_STREAMON"))
			return e;
		if (buffers_.empty())
			return makeV4l2Error(EINVAL, path_, "VIDIOC_STREAMON");
		stats_->streaming = true;
		++stats_->streamOns;
		return {};
	}

	V4l2Error streamOff() override
	{
		if (auto e = check("VIDIOC_STREAMOFF"))
			return e;
		stopStream();
		return {};
	}

	common::Result<bool, V4l2Error> waitReadable(int) override
	{
		if (auto e = check("poll"))
			return common::unexpected(std::move(e));
		if (unplugNow())
			return common::unexpected(V4l2Error{ V4l2ErrorKind::Unplugged, ENODEV, path_ + ": unplugged (poll: hang-up)" });
		/* As videobuf2: POLLERR when nothing can ever become ready. */
		if (!stats_->streaming || queue_.empty())
			return common::unexpected(V4l2Error{ V4l2ErrorKind::Other, 0,
							     path_ + ": poll reported an error: no buffer queued or not streaming" });
		return true;
	}

	void close() override
	{
		if (!open_)
			return;
		stopStream();
		freeBuffers();
		open_ = false;
		++stats_->closes;
	}

private:
	struct Buffer {
		std::vector<uint8_t> data;
		bool queued = false;
		bool userOwned = false;
	};

	static V4l2Fraction fraction(double fps)
	{
		if (std::abs(fps - std::round(fps)) < 1e-6)
			return { 1, static_cast<uint32_t>(std::lround(fps)) };
		return { 1000, static_cast<uint32_t>(std::lround(fps * 1000)) };
	}

	V4l2Error check(const char *call)
	{
		if (stats_->unplugged)
			return makeV4l2Error(ENODEV, path_, call);
		if (!open_)
			return makeV4l2Error(EBADF, path_, call);
		return {};
	}

	bool unplugNow()
	{
		if (s_.unplugAfterFrames < 0 || stats_->framesDelivered < s_.unplugAfterFrames)
			return false;
		s_.unplugAfterFrames = -1;
		stats_->unplugged = true;
		pendingReappear_ = s_.reappearAfterOpens;
		return true;
	}

	const FakeFormat *find(uint32_t fourcc) const
	{
		for (const FakeFormat &f : s_.formats)
			if (f.fourcc == fourcc)
				return &f;
		return nullptr;
	}

	std::vector<double> ratesAt(uint32_t fourcc, cv::Size size) const
	{
		const FakeFormat *f = find(fourcc);
		if (!f)
			return {};
		if (f->stepwise)
			return f->sizes.empty() ? std::vector<double>{} : f->sizes.front().fps;
		for (const FakeSize &s : f->sizes)
			if (s.size == size)
				return s.fps;
		return {};
	}

	static cv::Size nearestSize(const FakeFormat &f, cv::Size want)
	{
		if (f.stepwise) {
			auto snap = [](int v, int lo, int hi, int step) {
				v = std::clamp(v, lo, hi);
				return std::min(lo + (v - lo + step / 2) / step * step, hi);
			};
			return { snap(want.width, f.minSize.width, f.maxSize.width, f.step.width),
				 snap(want.height, f.minSize.height, f.maxSize.height, f.step.height) };
		}
		cv::Size best = f.sizes.front().size;
		for (const FakeSize &s : f.sizes)
			if (std::abs(s.size.area() - want.area()) < std::abs(best.area() - want.area()))
				best = s.size;
		return best;
	}

	/* Writes the test picture in the current format; returns bytesused. */
	uint32_t fill(std::vector<uint8_t> &data)
	{
		const V4l2PixFormat &f = stats_->format;
		const int w = f.width, h = f.height;
		std::fill(data.begin(), data.end(), kFakePadding);
		if (f.pixelFormat == common::kFourccYuyv) {
			for (int y = 0; y < h; ++y) {
				uint8_t *row = data.data() + static_cast<std::size_t>(y) * f.bytesPerLine;
				for (int x = 0; x < w; x += 2) {
					const FakeYuv c = x < w / 2 ? kFakeLeftYuv : kFakeRightYuv;
					uint8_t *p = row + 2 * x;
					p[0] = c.y;
					p[1] = c.u;
					p[2] = c.y;
					p[3] = c.v;
				}
			}
			return f.sizeImage;
		}
		if (f.pixelFormat == common::kFourccNv12) {
			for (int y = 0; y < h; ++y) {
				uint8_t *row = data.data() + static_cast<std::size_t>(y) * f.bytesPerLine;
				for (int x = 0; x < w; ++x)
					row[x] = x < w / 2 ? kFakeLeftYuv.y : kFakeRightYuv.y;
			}
			uint8_t *uv = data.data() + static_cast<std::size_t>(h) * f.bytesPerLine;
			for (int y = 0; y < h / 2; ++y) {
				uint8_t *row = uv + static_cast<std::size_t>(y) * f.bytesPerLine;
				for (int x = 0; x < w; x += 2) {
					const FakeYuv c = x < w / 2 ? kFakeLeftYuv : kFakeRightYuv;
					row[x] = c.u;
					row[x + 1] = c.v;
				}
			}
			return f.sizeImage;
		}
		/* MJPEG: one JPEG per size, encoded once. */
		std::vector<uint8_t> &jpeg = jpegs_[{ w, h }];
		if (jpeg.empty()) {
			cv::Mat bgr(h, w, CV_8UC3, cv::Scalar(kFakeLeftBgr));
			bgr(cv::Rect(w / 2, 0, w - w / 2, h)).setTo(cv::Scalar(kFakeRightBgr));
			cv::imencode(".jpg", bgr, jpeg, { cv::IMWRITE_JPEG_QUALITY, 90 });
		}
		const std::size_t n = std::min(jpeg.size(), data.size());
		std::copy(jpeg.begin(), jpeg.begin() + static_cast<long>(n), data.begin());
		return static_cast<uint32_t>(n);
	}

	void stopStream()
	{
		stats_->streaming = false;
		for (Buffer &b : buffers_)
			b.queued = false;
		queue_.clear();
	}

	void freeBuffers()
	{
		for (Buffer &b : buffers_)
			if (b.userOwned)
				--stats_->userOwned;
		buffers_.clear();
		queue_.clear();
		stats_->buffersAllocated = 0;
	}

	FakeV4l2Script s_;
	std::shared_ptr<FakeV4l2Stats> stats_;
	int64_t timeBaseUs_;
	std::string path_;
	bool open_ = false;
	double fps_ = 0;
	std::vector<Buffer> buffers_;
	std::deque<uint32_t> queue_;
	uint32_t sequence_ = 0;
	int pendingReappear_ = 0;
	std::map<std::pair<int, int>, std::vector<uint8_t>> jpegs_;
};

} /* namespace facewire::sender::test */
