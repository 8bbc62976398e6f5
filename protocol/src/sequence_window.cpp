/* SPDX-License-Identifier: MIT */
/* Duplicate and reorder classification over a sliding bitmap of sequence numbers. */
#include "facewire/protocol/sequence_window.h"

#include <algorithm>

namespace facewire::protocol {

SequenceWindow::SequenceWindow(uint32_t span, uint32_t maxJump)
	: span_(std::max<uint32_t>(span, 1)), maxJump_(maxJump), bits_(span_, false)
{
}

void SequenceWindow::reset()
{
	anchored_ = false;
	newest_ = 0;
	lost_ = 0;
	missingInWindow_ = 0;
	filled_ = 0;
	std::fill(bits_.begin(), bits_.end(), false);
}

SequenceVerdict SequenceWindow::accept(uint32_t sequence)
{
	if (!anchored_) {
		anchored_ = true;
		newest_ = sequence;
		bits_[sequence % span_] = true;
		filled_ = 1;
		return SequenceVerdict::Ahead;
	}

	const int32_t d = static_cast<int32_t>(sequence - newest_);
	if (d > 0) {
		if (static_cast<uint32_t>(d) > maxJump_)
			return SequenceVerdict::TooFar;
		/*
		 * Slide: each slot reused evicts the number span behind its new one;
		 * evicted numbers of this anchor that were never seen are lost.
		 */
		const uint32_t steps = static_cast<uint32_t>(d);
		const uint32_t touched = std::min(steps, span_);
		for (uint32_t i = 1; i <= touched; i++) {
			const uint32_t slot = (newest_ + i) % span_;
			if (i > span_ - filled_ && !bits_[slot]) {
				lost_++;
				missingInWindow_--;
			}
			bits_[slot] = false;
		}
		if (steps > span_)
			lost_ += steps - span_;
		missingInWindow_ += touched - 1;
		filled_ = static_cast<uint32_t>(std::min<uint64_t>(uint64_t{ filled_ } + steps, span_));
		newest_ = sequence;
		bits_[sequence % span_] = true;
		return SequenceVerdict::Ahead;
	}
	if (d == 0)
		return SequenceVerdict::Duplicate;
	const uint32_t behind = static_cast<uint32_t>(-static_cast<int64_t>(d));
	if (behind >= span_)
		return SequenceVerdict::TooOld;
	if (behind >= filled_) {
		/* Before the anchor: the window grows back to it; what lies between is unseen. */
		missingInWindow_ += behind - filled_;
		filled_ = behind + 1;
		bits_[sequence % span_] = true;
		return SequenceVerdict::Late;
	}
	if (seen(sequence))
		return SequenceVerdict::Duplicate;
	bits_[sequence % span_] = true;
	missingInWindow_--;
	return SequenceVerdict::Late;
}

} /* namespace facewire::protocol */
