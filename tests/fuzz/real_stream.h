/* SPDX-License-Identifier: MIT */
/* A real SenderSession's stream (64x64 JPEG texture, a talking synthetic face) for the receiver fuzz target and its seeds. */
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/protocol/sender_session.h"

#include "../unit/protocol/synthetic_face.h"

namespace facewire_fuzz {

namespace proto = facewire::protocol;

/* The stream: a 64x64 face at 30 fps, a keyframe every third frame, BYE after kFrames (short: every frame is rendered). */
inline constexpr int kSide = 64;
inline constexpr uint32_t kFps = 30;
inline constexpr uint32_t kKeyframeGap = 3;
inline constexpr uint32_t kFrames = 30;
inline constexpr uint32_t kSessionId = 0x5eed5eed;
/* The sender's id for the receiver (its replies are addressed to it). */
inline constexpr proto::PeerId kReceiverAtSender = 1;

/* A real JPEG of a grey face-like picture, encoded once. */
inline const std::vector<uint8_t> &smallJpeg()
{
	static const std::vector<uint8_t> jpeg = [] {
		cv::Mat img(kSide, kSide, CV_8UC3, cv::Scalar(90, 120, 160));
		cv::ellipse(img, { kSide / 2, kSide / 2 }, { 14, 18 }, 0, 0, 360, cv::Scalar(150, 170, 210), -1);
		cv::circle(img, { 26, 28 }, 2, cv::Scalar(40, 40, 40), -1);
		cv::circle(img, { 38, 28 }, 2, cv::Scalar(40, 40, 40), -1);
		cv::line(img, { 27, 40 }, { 37, 40 }, cv::Scalar(60, 60, 150), 2);
		std::vector<uint8_t> out;
		cv::imencode(".jpg", img, out, { cv::IMWRITE_JPEG_QUALITY, 80 });
		return out;
	}();
	return jpeg;
}

inline proto::SessionParams streamParams()
{
	proto::SessionParams p;
	p.width = kSide;
	p.height = kSide;
	p.frameRateNum = kFps;
	p.frameRateDen = 1;
	p.quantStep = 512;
	p.lookahead = 3;
	p.baseFrame = 0;
	return p;
}

/* syntheticFace's 512x512 face scaled into 64x64 (quantStep 512: two units a pixel), its mouth moving. */
inline proto::KeyframeRecord faceRecord(uint32_t frame)
{
	proto::KeyframeRecord r;
	r.frame = frame;
	r.coords = facewire::protocol::testing::syntheticFace(512);
	for (std::size_t i = 0; i < r.coords.size(); i++) {
		r.coords[i] /= 8;
		/* Points 48-67 (the mouth): y opens and closes. */
		if (i % 2 == 1 && i / 2 >= 48 && i / 2 < 68)
			r.coords[i] += static_cast<int32_t>((frame / kKeyframeGap) % 4);
	}
	return r;
}

/* One sender session from `start` on: keyframes as the clock reaches them, BYE at the end. */
class RealStream
{
public:
	explicit RealStream(proto::SessionTime start) : start_(start), sender_(config())
	{
		if (!sender_.start(streamParams(), smallJpeg(), start))
			__builtin_trap();
	}

	/* Datagrams due at `now` (each to the receiver): keyframes up to now, the session's own. */
	std::vector<proto::Outgoing> poll(proto::SessionTime now)
	{
		std::vector<proto::Outgoing> out;
		if (done_)
			return out;
		while (nextFrame_ <= kFrames && frameTime(nextFrame_) <= now) {
			const proto::SessionTime at = frameTime(nextFrame_);
			sender_.setCaptureClock(nextFrame_, 1'700'000'000'000'000ull + static_cast<uint64_t>(at.count()));
			(void)sender_.pushKeyframe(faceRecord(nextFrame_), at);
			nextFrame_ += kKeyframeGap;
		}
		out = sender_.poll(now);
		if (nextFrame_ > kFrames && now >= frameTime(kFrames) + std::chrono::milliseconds(100)) {
			auto bye = sender_.stop(now);
			out.insert(out.end(), bye.begin(), bye.end());
			done_ = true;
		}
		return out;
	}

	void onDatagram(std::span<const uint8_t> bytes, proto::SessionTime now)
	{
		if (!done_)
			sender_.onDatagram(kReceiverAtSender, bytes, now);
	}

	/* When poll() has something to do; kNever once BYE went. */
	proto::SessionTime nextWakeup() const
	{
		if (done_)
			return proto::kNever;
		proto::SessionTime t = std::min(sender_.nextWakeup(), frameTime(nextFrame_));
		return nextFrame_ > kFrames ? std::min(t, frameTime(kFrames) + std::chrono::milliseconds(100)) : t;
	}

	bool done() const { return done_; }

private:
	static proto::SenderConfig config()
	{
		proto::SenderConfig c;
		c.sessionId = kSessionId;
		c.initialSequence = 1000;
		c.tokenKey.fill(0x42);
		return c;
	}
	proto::SessionTime frameTime(uint32_t frame) const
	{
		return start_ + std::chrono::microseconds(static_cast<int64_t>(frame) * 1'000'000 / kFps);
	}

	proto::SessionTime start_;
	proto::SenderSession sender_;
	uint32_t nextFrame_ = 0;
	bool done_ = false;
};

} /* namespace facewire_fuzz */
