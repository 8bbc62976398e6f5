/* SPDX-License-Identifier: MIT */
/* FrameClock: frame numbers on a live source's own clock, from driver timestamps or sequence numbers. */
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>

namespace facewire::sender {

/*
 * Turns what a camera driver says about each frame into the source time
 * (seconds from the first frame) and the frame number on the source clock,
 * index = round(time * nominal fps). A frame the driver or anyone downstream
 * drops leaves a gap in the numbers rather than renumbering the rest, so the
 * receiver's timing (index / fps) stays right.
 *
 * The time is the driver timestamp relative to the first frame when there is
 * one; otherwise the driver sequence number over the nominal rate. After
 * restart() (the device was reopened; its timestamps and sequence numbers may
 * start again from anything), the next frame continues from the last one by
 * the wall time that passed between them, as `now` says: the clock never
 * goes back. Indices always increase, even with jittery timestamps.
 *
 * Pure: no clock is read, `now` comes from the caller.
 */
class FrameClock
{
public:
	using TimePoint = std::chrono::steady_clock::time_point;

	struct Stamp {
		double timestampSec = 0;
		int64_t index = 0;
	};

	explicit FrameClock(double nominalFps);

	Stamp stamp(std::optional<int64_t> timestampUs, uint32_t sequence, TimePoint now);
	void restart();

	double nominalFps() const { return fps_; }
	/* Frame numbers skipped so far: frames lost before they reached us, and while a device was away. */
	int64_t skippedFrames() const { return skipped_; }

private:
	double fps_;
	bool started_ = false; /* a frame was stamped since construction or restart() */
	bool everStamped_ = false;
	bool useTimestamps_ = true;
	int64_t epochUs_ = 0;
	uint32_t epochSequence_ = 0;
	double offsetSec_ = 0; /* source time of this epoch's first frame */
	double lastSec_ = 0;
	int64_t lastIndex_ = -1;
	TimePoint lastWall_{};
	int64_t skipped_ = 0;
};

} /* namespace facewire::sender */
