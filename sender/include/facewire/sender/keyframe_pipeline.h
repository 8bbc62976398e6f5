/* SPDX-License-Identifier: MIT */
/* From per-frame landmarks to the keyframes to send. */
#pragma once

#include <cstdint>
#include <deque>
#include <variant>
#include <vector>

#include "facewire/common/error_bounded_selector.h"
#include "facewire/common/even_selector.h"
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
	/* The frame whose push decided it, and the keyframe before it in the run (-1: it starts one). */
	int64_t decidedAt = 0;
	int64_t previous = -1;
};

/*
 * How many frame periods after its decision the keyframe may wait, at no cost
 * in latency, to share a datagram. A receiver shows frame previous + 1, the
 * first that needs it, the lookahead's frames after that frame's capture, and
 * its playout clock is set by the keyframes that come earliest: those decided
 * at their own frame, a whole lookahead after the one before. So a keyframe
 * that went no later than such a one would (previous + lookahead) is never
 * the one that sets the clock and never late. 0 for the first keyframe of a
 * run, and when the decision came that late anyway.
 */
int64_t keyframeSlackFrames(const Keyframe &k, int lookahead);

/*
 * Runs the selector config.kind names over analysed frames and hands out
 * each decided keyframe with its feature vector: the paper's (criteria of
 * the selection points), evenly spaced (every lookahead-th frame) or
 * error-bounded (the receiver's interpolation of the sent points kept within
 * config.maxError of the selection points; config.quantStep must be the
 * stream's). It keeps the last N + 1 feature vectors, since a decision names
 * a frame up to N frames back.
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
	/* Error-bounded only: frames the receiver will show further than the bound (0 otherwise). */
	int64_t framesOverBound() const;

private:
	struct Held {
		int64_t frame;
		common::FeatureVector points;
	};

	using Selector = std::variant<common::KeyframeSelector, common::EvenSelector, common::ErrorBoundedSelector>;

	static Selector makeSelector(const common::SelectorConfig &config);
	/* Ends the selector's run; emits what it decided. */
	void flushSelector(std::vector<Keyframe> &out);
	void emit(const common::KeyframeDecision &d, std::vector<Keyframe> &out);

	KeyframeMode mode_;
	Selector selector_;
	/* Scratch for the decisions of one push, kept to avoid an allocation per frame. */
	std::vector<common::KeyframeDecision> decisions_;
	std::deque<Held> recent_;
	std::size_t keep_;
	/* The frame being pushed, and the last keyframe emitted in this run (-1: none yet). */
	int64_t current_ = 0;
	int64_t lastEmitted_ = -1;
};

} /* namespace facewire::sender */
