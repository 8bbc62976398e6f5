/* SPDX-License-Identifier: MIT */
/* The receiver's keyframes and the feature vector of any frame between them. */
#pragma once

#include <cstdint>
#include <map>

#include "facewire/common/landmarks.h"

namespace facewire::receiver {

enum class TrackStatus {
	Keyframe,     /* the frame is a keyframe */
	Interpolated, /* between two keyframes (eq. 2) */
	Held,         /* after the last keyframe: its feature vector is held */
	Before,       /* before the first keyframe: nothing to show yet */
};

/*
 * Keyframes arrive in any order (a network reorders) and are kept by frame
 * number; frames between two keyframes get eq. 2. A bounded history keeps
 * memory flat on a long session: keyframes older than the one before the
 * playout point are dropped by dropBefore().
 */
class FeatureTrack
{
public:
	/* Adds or replaces the keyframe of `frame`. */
	void addKeyframe(int64_t frame, const common::FeatureVector &points);

	TrackStatus featuresAt(int64_t frame, common::FeatureVector &out) const;

	/* Forgets keyframes no longer needed to render frames >= frame. */
	void dropBefore(int64_t frame);

	std::size_t size() const { return keys_.size(); }
	bool empty() const { return keys_.empty(); }
	int64_t lastFrame() const { return keys_.empty() ? -1 : keys_.rbegin()->first; }

private:
	std::map<int64_t, common::FeatureVector> keys_;
};

} /* namespace facewire::receiver */
