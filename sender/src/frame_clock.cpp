/* SPDX-License-Identifier: MIT */
/* FrameClock: frame numbers on a live source's own clock, from driver timestamps or sequence numbers. */
#include "facewire/sender/frame_clock.h"

#include <algorithm>
#include <cmath>

namespace facewire::sender {

FrameClock::FrameClock(double nominalFps) : fps_(nominalFps > 0 ? nominalFps : 30.0) {}

FrameClock::Stamp FrameClock::stamp(std::optional<int64_t> timestampUs, uint32_t sequence, TimePoint now)
{
	if (!started_) {
		started_ = true;
		/* Timestamps or sequence numbers for the whole epoch: mixing them would jump. */
		useTimestamps_ = timestampUs.has_value();
		epochUs_ = timestampUs.value_or(0);
		epochSequence_ = sequence;
		if (everStamped_) {
			const double gap = std::chrono::duration<double>(now - lastWall_).count();
			offsetSec_ = lastSec_ + std::max(gap, 1.0 / fps_);
		} else {
			offsetSec_ = 0;
		}
	}

	double t;
	if (useTimestamps_ && timestampUs)
		t = offsetSec_ + static_cast<double>(*timestampUs - epochUs_) * 1e-6;
	else
		t = offsetSec_ + static_cast<double>(static_cast<uint32_t>(sequence - epochSequence_)) / fps_;
	/* A timestamp running backwards within an epoch is a driver bug; hold the clock. */
	t = std::max(t, lastSec_);

	int64_t index = std::llround(t * fps_);
	if (index <= lastIndex_)
		index = lastIndex_ + 1;
	if (lastIndex_ >= 0)
		skipped_ += index - lastIndex_ - 1;

	everStamped_ = true;
	lastSec_ = t;
	lastIndex_ = index;
	lastWall_ = now;
	return { t, index };
}

void FrameClock::restart()
{
	started_ = false;
}

} /* namespace facewire::sender */
