/* SPDX-License-Identifier: MIT */
/* Evenly spaced keyframes. */
#include "facewire/common/even_selector.h"

#include <cmath>

namespace facewire::common {

EvenSelector::EvenSelector(double period)
	: period_(period >= 1.0 ? period : 1.0)
{
}

std::optional<KeyframeDecision> EvenSelector::push(int64_t frame)
{
	if (first_ < 0) {
		first_ = last_ = lastKey_ = frame;
		index_ = 0;
		return KeyframeDecision{ frame, KeyframeReason::First, -1 };
	}
	last_ = frame;
	const auto scheduled = [&](int64_t i) { return first_ + std::llround(static_cast<double>(i) * period_); };
	if (frame < scheduled(index_ + 1))
		return std::nullopt;
	/* A jump in frame numbers may pass several scheduled frames: one keyframe, the schedule kept. */
	while (scheduled(index_ + 1) <= frame)
		++index_;
	lastKey_ = frame;
	return KeyframeDecision{ frame, KeyframeReason::Lookahead, -1 };
}

std::optional<KeyframeDecision> EvenSelector::flush()
{
	std::optional<KeyframeDecision> out;
	if (first_ >= 0 && last_ != lastKey_)
		out = KeyframeDecision{ last_, KeyframeReason::Flush, -1 };
	first_ = last_ = lastKey_ = -1;
	index_ = 0;
	return out;
}

} /* namespace facewire::common */
