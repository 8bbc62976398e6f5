/* SPDX-License-Identifier: MIT */
/* From per-frame landmarks to the keyframes to send. */
#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include "facewire/common/keyframe_selector.h"
#include "facewire/common/landmarks.h"

namespace facewire::sender {

enum class KeyframeMode {
	Interp, /* the paper's selector: keyframes only, the receiver interpolates */
	Every   /* every frame's feature vector is sent (the paper's "Key" reference) */
};

struct Keyframe {
	int64_t frame = 0;
	common::FeatureVector points{};
	common::KeyframeReason reason = common::KeyframeReason::First;
};

/*
 * Runs the selector over analysed frames and hands out each decided
 * keyframe with its feature vector. It keeps the last N + 1 feature vectors,
 * since a decision names a frame up to N frames back.
 *
 * A frame without a face ends the current run: the last face frame becomes a
 * keyframe (so the receiver's interpolation ends on a real measurement) and
 * the next face frame starts a new run as a First keyframe.
 */
class KeyframePipeline
{
public:
	KeyframePipeline(const common::SelectorConfig &config, KeyframeMode mode);

	/* Feeds frame `frame`; appends the keyframes this frame decided to `out`. */
	void push(int64_t frame, bool faceFound, const common::FeatureVector &points,
		  std::vector<Keyframe> &out);
	/* As above, with the criteria measured on selectionPoints but points sent. */
	void push(int64_t frame, bool faceFound, const common::FeatureVector &points,
		  const common::FeatureVector &selectionPoints, std::vector<Keyframe> &out);

	/* End of stream: the last face frame becomes a keyframe if it is not one. */
	void finish(std::vector<Keyframe> &out);

	KeyframeMode mode() const { return mode_; }

private:
	struct Held {
		int64_t frame;
		common::FeatureVector points;
	};

	void emit(const common::KeyframeDecision &d, std::vector<Keyframe> &out);

	KeyframeMode mode_;
	common::KeyframeSelector selector_;
	std::deque<Held> recent_;
	std::size_t keep_;
};

} /* namespace facewire::sender */
