/* SPDX-License-Identifier: MIT */
/* Scoring a keyframe selector on an analysed clip: what the receiver's interpolation shows against the measured points. */
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "facewire/common/keyframe_selector.h"
#include "facewire/common/landmarks.h"

namespace facewire::tools {

/* A clip's landmark track: one entry per frame (faceFound false: no points). */
struct LandmarkTrack {
	std::vector<common::FeatureVector> points; /* what the sender sends (smoothed unless --no-smooth) */
	std::vector<bool> faceFound;
	double fps = 0; /* of the track, after any frame step */
};

struct SelectorScore {
	int64_t keyframes = 0;
	int64_t faceFrames = 0;
	/* eq. 3 for one sequence: keyframes (the first included) / frames. */
	double volumeRatio = 0;
	/* Point errors |shown - measured| over every point of every face frame, px and % IOD. */
	double meanPx = 0, p99Px = 0, maxPx = 0;
	double meanIod = 0, p99Iod = 0, maxIod = 0;
	/* p99 over frames of each frame's worst point, px. */
	double frameWorstP99Px = 0;
	/* KEYFRAME datagrams as the sender encodes them (predictive, one record each) + 28 B UDP/IPv4. */
	double keyframeKbps = 0;
	/* Frames between a frame and the push that decided its next keyframe: the playout delay it needs. */
	int64_t waitMaxFrames = 0;
	double waitMeanFrames = 0;
	int64_t framesOverBound = 0;
	std::vector<int64_t> keyframeNumbers;
};

/*
 * Runs sender::KeyframePipeline with `selector` over the track, rounds the
 * keyframes to quantStep as the wire does, interpolates them with the
 * receiver's FeatureTrack and scores every face frame against the track.
 */
SelectorScore scoreSelector(const LandmarkTrack &track, const common::SelectorConfig &selector, float quantStep);

/* Only the keyframe count of scoreSelector (for searches). */
int64_t countKeyframes(const LandmarkTrack &track, const common::SelectorConfig &selector);

/* Evenly spaced keyframes at a fractional period (common::EvenSelector per face run), scored the same way. */
SelectorScore scoreEven(const LandmarkTrack &track, double period, float quantStep);

/* The p-quantile (0..1) of v by nearest rank; 0 for an empty v. */
double quantile(std::vector<double> v, double p);

} /* namespace facewire::tools */
