/* SPDX-License-Identifier: MIT */
/* The shape-model study: a point distribution model learned from a clip's first seconds, scored on its every frame and keyframe. */
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "facewire/common/landmark_filter.h"
#include "facewire/common/landmarks.h"
#include "facewire/common/result.h"
#include "facewire/common/shape_model.h"

namespace facewire::tools {

/* A clip's landmark track as facewire-eval --landmarks writes it, smoothed as the sender sends it. */
struct ShapeTrack {
	std::string name;
	std::vector<common::FeatureVector> points;
	std::vector<bool> faceFound;
	double fps = 0;
};

/*
 * Reads `frame,face,x0,y0,...,x69,y69` (one header line, one line per frame,
 * frames in order). facewire-eval writes the detector's raw points; with
 * `smooth` they go through the sender's One-Euro filter (reset where the face
 * is lost) at 1 / fps, which is what the sender sends.
 */
common::Result<ShapeTrack, std::string> readLandmarkCsv(const std::string &path, double fps, bool smooth,
							const common::LandmarkFilterConfig &filter = {});

/* Point errors |shown - measured| over a set of frames. */
struct ErrorStats {
	int64_t frames = 0;
	double meanPx = 0, p99Px = 0, maxPx = 0;
	double meanIod = 0, p99Iod = 0, maxIod = 0; /* in % of the measured frame's inter-ocular distance */
	/* Share of frames whose worst point is further than 1.0, 1.5, 2.0 px. */
	double overBound[3] = { 0, 0, 0 };
	/* p99 px of the points of each group (kPointGroups order). */
	std::vector<double> groupP99Px;
};

/* Point groups for the error breakdown: name and first..last point index. */
struct PointGroup {
	const char *name;
	std::size_t first, last;
};
inline constexpr PointGroup kPointGroups[] = {
	{ "jaw", 0, 16 },  { "brows", 17, 26 },	       { "nose", 27, 35 }, { "eyes", 36, 47 },
	{ "mouth_outer", 48, 59 }, { "mouth_inner", 60, 67 }, { "irises", 68, 69 },
};
inline constexpr float kResidualBounds[3] = { 1.0f, 1.5f, 2.0f };

/* Collects errors frame by frame. */
class ErrorAccumulator
{
public:
	void add(const common::FeatureVector &measured, const common::FeatureVector &shown);
	ErrorStats stats() const;

private:
	std::vector<double> px_, iod_;
	std::vector<std::vector<double>> groups_ = std::vector<std::vector<double>>(std::size(kPointGroups));
	double sumPx_ = 0, sumIod_ = 0;
	int64_t frames_ = 0;
	int64_t over_[3] = { 0, 0, 0 };
};

/* The first `seconds` of face frames of a track (all of them for seconds <= 0). */
std::vector<common::FeatureVector> trainingFrames(const ShapeTrack &track, double seconds);

/* Fits every face frame of [first, last) with the model; errors against the track. */
common::Result<ErrorStats, std::string> fitError(const common::ShapeModel &model, const ShapeTrack &track,
						 std::size_t first = 0, std::size_t last = SIZE_MAX);

/*
 * Fits every face frame from `first` on with a model that changes as the call
 * goes: at frame f, the model of the first T seconds for the largest T of
 * `schedule` (ascending, seconds) with T * fps <= f. Frames before the first
 * T are not scored (the keyframes there would be coded as today).
 */
common::Result<ErrorStats, std::string> scheduledFitError(const ShapeTrack &track, const std::vector<double> &schedule,
							  std::size_t modes);

/*
 * A donor's frames re-expressed around another face: each frame brought into
 * the donor model's frame (fitShapeModel, pose only), its deviation from the
 * donor's mean added to `target`'s mean, at target's reference scale. What
 * the donor's expressions and head motion would look like on the target's
 * face shape (to learn expression modes from other people).
 */
common::Result<std::vector<common::FeatureVector>, std::string> transplant(const common::ShapeModel &donor,
									   std::span<const common::FeatureVector> frames,
									   const common::ShapeModel &target);

/* The paper's selector (sender::KeyframePipeline, default SelectorConfig: N = 5, 4 px) over the track: keyframe numbers. */
std::vector<int64_t> paperKeyframes(const ShapeTrack &track);

/* Every `period`-th face frame, the first and last included. */
std::vector<int64_t> evenKeyframes(const ShapeTrack &track, int period);

/* Coding of the keyframes with a quantised model. */
struct CodingStats {
	int64_t keyframes = 0;
	double keyframesPerSecond = 0;
	/* Decoded keyframes (model only) against the measured ones. */
	ErrorStats decoded;
	/* Zero-order empirical entropy of each parameter's difference to the previous keyframe's code, summed (bits/keyframe; the first keyframe not counted). */
	double coefficientEntropyBits = 0, poseEntropyBits = 0;
	/* The same streams through an adaptive Rice code (LOCO-I style k per parameter): what a simple coder does pay. */
	double coefficientRiceBits = 0, poseRiceBits = 0;
	/* Per residual bound (kResidualBounds): share of keyframes with a residual, its bits per keyframe (averaged over all keyframes), and the decoded error after it. */
	double residualShare[3] = { 0, 0, 0 };
	double residualBits[3] = { 0, 0, 0 };
	ErrorStats withResidual[3];
	/* Every face frame as the receiver interpolates the decoded keyframes: without residuals, with those at 1.5 px, and of the exact keyframes (the selector's own error). */
	ErrorStats interpolated, interpolatedResidual, interpolatedExact;
};

/*
 * Fits each keyframe with the model as transmitted (dequantiseShapeModel of
 * `model`), quantises it, decodes it with synthesiseQuantised and scores it;
 * residual points are coded as a 7-bit index and se() of dx, dy in the
 * model's translation step, plus 1 flag bit and ue(count) per keyframe.
 */
common::Result<CodingStats, std::string> codeKeyframes(const common::QuantisedShapeModel &model, const ShapeTrack &track,
						       const std::vector<int64_t> &keyframes);

/* Zero-order entropy (bits per symbol) of a sample of integers. */
double entropyBits(const std::vector<int32_t> &values);
/* Bits of an adaptive Rice code over the sequence (zigzag, k from the running mean of past values). */
double adaptiveRiceBits(const std::vector<int32_t> &values);
/* Bits of se(v) (signed Exp-Golomb, docs/protocol.md 5.1). */
int expGolombBits(int32_t v);

/* The p-quantile (0..1) of v by nearest rank; 0 for an empty v. */
double quantileOf(std::vector<double> v, double p);

} /* namespace facewire::tools */
