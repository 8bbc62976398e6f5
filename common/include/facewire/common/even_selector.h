/* SPDX-License-Identifier: MIT */
/* Evenly spaced keyframes: the reference the adaptive selectors must beat. */
#pragma once

#include <cstdint>
#include <optional>

#include "facewire/common/keyframe_selector.h"

namespace facewire::common {

/*
 * Keyframes at first + round(i * period), i = 0, 1, 2, ...: a fractional
 * period (e.g. 4.3) gives any keyframe count, so a comparison can match
 * another selector's count exactly. A decision comes out with the frame it
 * names (no lookahead is needed to decide), yet the receiver still waits up
 * to ceil(period) frames for the keyframe after a frame, the same delay as a
 * lookahead of that many frames. Feed frames in increasing order.
 */
class EvenSelector
{
public:
	/* period < 1 is taken as 1 (every frame). */
	explicit EvenSelector(double period);

	std::optional<KeyframeDecision> push(int64_t frame);
	/* Ends the stream (or a face run): the last frame becomes a keyframe unless it is one. */
	std::optional<KeyframeDecision> flush();

	double period() const { return period_; }

private:
	double period_;
	int64_t first_ = -1;
	int64_t last_ = -1;
	int64_t lastKey_ = -1;
	int64_t index_ = 0; /* keyframes after the first so far */
};

} /* namespace facewire::common */
