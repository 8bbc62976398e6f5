/* SPDX-License-Identifier: MIT */
/* A keyframe selector that bounds the receiver's interpolation error (beyond the paper). */
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <vector>

#include "facewire/common/keyframe_selector.h"
#include "facewire/common/landmarks.h"

namespace facewire::common {

struct ErrorBoundedConfig {
	/*
	 * The longest gap between keyframes and the most frames a decision waits
	 * for: the same playout delay as the paper's N (a frame's next keyframe is
	 * known at the latest when the frame `lookahead` after its previous
	 * keyframe arrives).
	 */
	int lookahead = 5;
	/* eps: pixels, or a fraction (0.02 = 2%) of each frame's inter-ocular distance. */
	float maxError = 1.5f;
	ThresholdMode unit = ThresholdMode::Pixels;
	/* The stream's quantisation step (common/quantization.h); 0: unquantised. */
	float quantStep = 1.0f;
};

/*
 * The receiver shows frame k between keyframes a < k < b as eq. 2 over the
 * keyframes it decoded, Q(a) and Q(b) (Q: round to quantStep and back, what
 * the wire does). This selector picks b, the next keyframe after a, as the
 * furthest frame within the lookahead for which
 *
 *     |interpolateFeatures(Q(a), a, Q(b), b, k) - ref_k| <= eps_k
 *
 * holds for every one of the 70 points (Euclidean distance) at every frame
 * a < k < b, and at b itself |Q(b) - ref_b| <= eps_b (its rounding error).
 * ref_k is the measured position (usually the points sent; see push()).
 * The test calls the receiver's own interpolation, so the bound is what the
 * receiver shows, not a model of it.
 *
 * Deciding early: every a < k <= m limits the velocity v = (Q(b) - Q(a)) /
 * (b - a) of any segment that covers k to the disc |Q(a) + (k - a) v - ref_k|
 * <= eps_k, whatever b is. Once the bounding boxes of those discs have no
 * common point for some landmark, no b > m can work, so the decision is made
 * at m instead of waiting for the window to fill: a fast, short movement
 * becomes a keyframe as soon as it is seen.
 *
 * When it cannot: b = a + 1 keeps the bound whenever eps is at least the
 * rounding error (step * sqrt(2) / 2, 0.71 px at 1 px). If no frame in the
 * window keeps it (eps below that, or a reference that is not what is sent),
 * the decision waits for the full window and takes the frame with the
 * smallest worst excess (BoundMissed, the furthest on ties), and the frames
 * over the bound are counted in framesOverBound().
 *
 * Greedy furthest-reach is not always the fewest keyframes (feasibility is
 * not monotone in b), but it is the natural stream form: every decision uses
 * only the window, and its cost is O(lookahead^2 * 70) per keyframe.
 * Feed frames in increasing order; frames need not be contiguous (times are
 * frame numbers, as in the receiver).
 */
class ErrorBoundedSelector
{
public:
	explicit ErrorBoundedSelector(const ErrorBoundedConfig &config);

	/*
	 * Feeds one frame and appends the keyframes it decided to `out` (none,
	 * one, or, after an early decision that leaves a hopeless tail, more).
	 * sent: the points a keyframe at this frame would carry; reference: the
	 * measured position the error is taken against (the same points, unless
	 * the sender sends raw points and selects on smoothed ones).
	 */
	void push(int64_t frame, const FeatureVector &sent, const FeatureVector &reference,
		  std::vector<KeyframeDecision> &out);
	void push(int64_t frame, const FeatureVector &points, std::vector<KeyframeDecision> &out)
	{
		push(frame, points, points, out);
	}

	/*
	 * Ends the stream (or a face run): keyframes are chosen over what is left
	 * in the window, ending on the last frame pushed. The next push starts a
	 * new stream with a First keyframe.
	 */
	void flush(std::vector<KeyframeDecision> &out);

	const ErrorBoundedConfig &config() const { return config_; }
	/* Frames (keyframes included) shown further than eps from their reference, so far. */
	int64_t framesOverBound() const { return framesOverBound_; }

private:
	struct Entry {
		int64_t frame;
		FeatureVector received; /* Q(sent), what the receiver decodes */
		FeatureVector reference;
		float eps;
	};
	struct Box {
		float loX, hiX, loY, hiY;
	};

	/*
	 * Worst (error - eps) over the frames a segment from window_[0] to
	 * window_[end] shows; stops early (returning a partial worst) once it
	 * passes stopAbove, since the caller then only needs to know that.
	 */
	float worstExcess(std::size_t end, float stopAbove) const;
	/*
	 * Picks the next keyframe among window_[1..last], emits it and drops the
	 * frames before it; with onlyIfKept, returns false and changes nothing
	 * when no candidate keeps the bound.
	 */
	bool decide(std::size_t last, bool onlyIfKept, std::vector<KeyframeDecision> &out);
	/* prefix_[index] = prefix_[index - 1] narrowed by window_[index]; sets boxesEmpty_ once some point's box is empty. */
	void narrow(std::size_t index);
	void rebuildBoxes();
	/* False when the segment to window_[end] surely breaks the bound (its velocity is outside the boxes). */
	bool mayKeep(std::size_t end) const;

	ErrorBoundedConfig config_;
	/* The current keyframe at [0], then the frames after it. */
	std::deque<Entry> window_;
	/*
	 * prefix_[i]: per point, the box of velocities that keep window_[1..i]
	 * within the bound ([0] unbounded). A candidate end whose own velocity
	 * falls outside prefix_[end - 1] is rejected in O(70), which keeps long
	 * lookaheads cheap.
	 */
	std::vector<std::array<Box, kFeaturePointCount>> prefix_;
	bool boxesEmpty_ = false;
	/* The boxes are empty and no frame in the window keeps the bound: wait for the full window. */
	bool hopeless_ = false;
	int64_t framesOverBound_ = 0;
};

} /* namespace facewire::common */
