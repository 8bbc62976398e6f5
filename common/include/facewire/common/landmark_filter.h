/* SPDX-License-Identifier: MIT */
/* Causal smoothing of landmark jitter: a One-Euro filter per feature point. */
#pragma once

#include <array>

#include "facewire/common/landmarks.h"

namespace facewire::common {

struct LandmarkFilterConfig {
	/*
	 * Cut-off (Hz) when a point is still: low, since a still face's landmarks
	 * jitter by 0.8-2.5 px frame to frame and none of it is motion.
	 */
	float minCutoffHz = 1.5f;
	/* How fast the cut-off rises with the point's speed (per px/s): fast motion passes with little lag. */
	float beta = 0.01f;
	/* Cut-off of the speed estimate itself. */
	float speedCutoffHz = 1.0f;
};

/*
 * One-Euro filter (Casiez, Roussel, Vogel, CHI 2012) on each of the 70
 * points, its adaptive cut-off driven by the point's speed (not per axis, so
 * a point moving along x is not smoothed harder in y). Causal: it adds no
 * frame of latency, only a lag that shrinks as motion speeds up.
 */
class LandmarkFilter
{
public:
	explicit LandmarkFilter(const LandmarkFilterConfig &config = {});

	/* Feeds the points of a frame dt seconds after the previous one; returns the smoothed points. */
	FeatureVector filter(const FeatureVector &points, float dt);

	/* Forgets the past (after a face was lost): the next frame passes unchanged. */
	void reset() { primed_ = false; }

private:
	LandmarkFilterConfig config_;
	bool primed_ = false;
	FeatureVector value_{};
	std::array<float, kFeaturePointCount> speed_{};
};

} /* namespace facewire::common */
