/* SPDX-License-Identifier: MIT */
/* Keyframe store with eq. 2 lookups. */
#include "facewire/receiver/feature_track.h"

#include "facewire/common/interpolation.h"

namespace facewire::receiver {

void FeatureTrack::addKeyframe(int64_t frame, const common::FeatureVector &points)
{
	keys_[frame] = points;
}

TrackStatus FeatureTrack::featuresAt(int64_t frame, common::FeatureVector &out) const
{
	if (keys_.empty())
		return TrackStatus::Before;
	auto next = keys_.lower_bound(frame);
	if (next != keys_.end() && next->first == frame) {
		out = next->second;
		return TrackStatus::Keyframe;
	}
	if (next == keys_.begin())
		return TrackStatus::Before;
	auto prev = std::prev(next);
	if (next == keys_.end()) {
		out = prev->second;
		return TrackStatus::Held;
	}
	out = common::interpolateFeatures(prev->second, prev->first, next->second, next->first, frame);
	return TrackStatus::Interpolated;
}

void FeatureTrack::dropBefore(int64_t frame)
{
	/* Keep the last keyframe at or before `frame`: it is the left end of eq. 2. */
	auto it = keys_.upper_bound(frame);
	if (it == keys_.begin())
		return;
	keys_.erase(keys_.begin(), std::prev(it));
}

} /* namespace facewire::receiver */
