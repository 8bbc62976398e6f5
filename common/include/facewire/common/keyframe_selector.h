/* SPDX-License-Identifier: MIT */
/* The paper's Fig. 3 keyframe selector, run as a stream. */
#pragma once

#include <cstdint>
#include <deque>
#include <optional>

#include "facewire/common/criteria.h"

namespace facewire::common {

enum class ThresholdMode {
	Pixels,     /* the paper's: Threshold in pixels of the video */
	InterOcular /* Threshold as a fraction of the current keyframe's inter-ocular distance */
};

/* Which selector a sender runs (sender/keyframe_pipeline.h picks the class). */
enum class SelectorKind {
	Paper,       /* this header: Fig. 3, a keyframe where a criterion reverses */
	Even,        /* even_selector.h: every lookahead-th frame */
	ErrorBounded /* error_bounded_selector.h: interpolation kept within maxError */
};

struct SelectorConfig {
	/*
	 * N, the number of predictive frames; the paper's 5 is ~150 ms at 33 fps.
	 * For every kind it is the longest gap between keyframes and the most
	 * frames a decision waits for, so the receiver's playout delay follows it.
	 */
	int lookahead = 5;
	/* Minimum |Distance1 - Distance2| of a direction change; the paper's 4 px. */
	float threshold = 4.0f;
	ThresholdMode mode = ThresholdMode::Pixels;
	SelectorKind kind = SelectorKind::Paper;
	/*
	 * ErrorBounded only: the bound, in pixels or as a fraction of the frame's
	 * inter-ocular distance. 6 px at N = 5 sends about the paper's V (0.25 on
	 * the shared clips) with under half its worst error (docs/keyframe-selection.md).
	 */
	float maxError = 6.0f;
	ThresholdMode errorUnit = ThresholdMode::Pixels;
	/*
	 * ErrorBounded only: the stream's quantisation step, since the receiver
	 * interpolates rounded points. Must equal StreamSettings::quantStep
	 * (sender::syncSelector sets it); 0 models an unquantised stream.
	 */
	float quantStep = 1.0f;
};

enum class KeyframeReason {
	First,     /* the first frame of a stream (the "+1" of eq. 3) */
	Reversal,  /* a criterion changed direction by at least the threshold */
	Lookahead, /* no reversal within N predictive frames: the N-th one */
	Flush,     /* end of stream or of a face run: the last frame seen */
	Bound,     /* ErrorBounded: the furthest frame that keeps every point within the bound */
	BoundMissed /* ErrorBounded: no frame in the window keeps the bound; the one with the least error */
};

struct KeyframeDecision {
	int64_t frame = 0;
	KeyframeReason reason = KeyframeReason::First;
	/* For Reversal, the 0-based criterion that reversed first (lowest index). */
	int criterion = -1;
};

/*
 * Fig. 3 reads, for each criterion j, Select_factors(i, j) for i = 1..N and
 * flags the first i with Distance1 * Distance2 < 0 and |Distance1 - Distance2|
 * >= Threshold, the keyframe being row i+1; the next keyframe is the minimum
 * over criteria, or row N when no criterion reverses. The ambiguities
 * METHOD.md lists are answered as follows:
 *
 *  - Row 1 is the first predictive frame, not the current keyframe, and row
 *    numbers are offsets from the current keyframe. The 6th column of the
 *    11 x 6 array is the current keyframe itself, which the loop never reads.
 *    So a reversal can be found at offsets 2..N-1, using frames 1..N after
 *    the keyframe, and the gap between keyframes is 2..N frames.
 *  - "if i = N-2 then N" applies only when the loop ended without a reversal:
 *    a reversal found at the last i is kept, not overwritten with N.
 *  - The minimum over criteria of the first reversal is the first offset at
 *    which any criterion reverses, so the stream form below can decide as
 *    soon as that offset's successor frame arrives, and it gives exactly the
 *    batch result.
 *
 * In the stream form a decision comes out of push() no later than N frames
 * after the previous keyframe (earlier when a reversal is found). Feed frames
 * in increasing order; frames need not be contiguous but are treated as if
 * they were.
 */
class KeyframeSelector
{
public:
	explicit KeyframeSelector(const SelectorConfig &config);

	/* Feeds one frame. iod: its inter-ocular distance (used in InterOcular mode). */
	std::optional<KeyframeDecision> push(int64_t frame, const Criteria &criteria, float iod);

	/*
	 * Ends the stream (or a run of frames with a face): the last frame pushed
	 * becomes a keyframe unless it already is one. The next push starts a new
	 * stream with a First keyframe.
	 */
	std::optional<KeyframeDecision> flush();

	const SelectorConfig &config() const { return config_; }

private:
	struct Entry {
		int64_t frame;
		Criteria criteria;
		float iod;
	};

	KeyframeDecision take(std::size_t offset, KeyframeReason reason, int criterion);

	SelectorConfig config_;
	/* The current keyframe at [0], then the predictive frames after it. */
	std::deque<Entry> window_;
	float anchorIod_ = 0.0f;
};

} /* namespace facewire::common */
