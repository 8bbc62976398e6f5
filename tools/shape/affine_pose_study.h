/* SPDX-License-Identifier: MIT */
/*
 * Section 3b of docs/shape-model.md: does a pose that can turn the head
 * (an affine camera on the mean shape plus a depth column from CANDIDE-3)
 * let a model learned from a call's first seconds code the keyframes that
 * come after them?
 */
#pragma once

#include <array>
#include <span>
#include <string>
#include <vector>

#include "facewire/common/candide3_model.h"
#include "facewire/common/landmarks.h"
#include "facewire/common/result.h"
#include "facewire/common/shape_model.h"

#include <nlohmann/json.hpp>

#include "shape_study.h"

namespace facewire::tools {

/* A depth per feature point (image-oriented: larger is further from the camera), in CANDIDE-3 units. */
using PointDepth = std::array<float, common::kFeaturePointCount>;

/*
 * Depths of the 70 points from CANDIDE-3 through candide3Correspondences():
 * a point the table names takes its vertices' mean depth; the others (jaw,
 * brow and lip points between two named ones) the linear interpolation of
 * their named neighbours along the contour; the irises the depth of their
 * eye's corners (the eyeball's centre plane, which a gaze does not move).
 */
common::Result<PointDepth, std::string> candide3PointDepth(const common::Candide3Model &model);

/*
 * points = A (mean + modes c) + depth d + t, in px: A a 2x2 matrix, d and t
 * 2-vectors. A and d represent any rotation of a rigid (mean, depth) head
 * under scaled orthography; the modes (in the mean's frame) are what the
 * head does besides turning.
 */
struct AffinePoseModel {
	common::ShapeVector mean{};
	PointDepth depth{};	/* scaled to the mean's RMS, centred */
	std::vector<common::ShapeVector> modes;
	float referenceScale = 1;	/* mean px per model unit over the training frames */
};

struct AffinePoseFit {
	float a11 = 1, a12 = 0, a21 = 0, a22 = 1;
	float dx = 0, dy = 0, tx = 0, ty = 0;
	std::vector<float> coefficients;
};

/*
 * The mean from learnShapeModel (Procrustes) of the frames, then for each
 * frame the pose alone, what it leaves brought back into the mean's frame
 * (A^-1), made orthogonal to the 8 pose directions, and its PCA: K modes.
 */
common::Result<AffinePoseModel, std::string> learnAffinePoseModel(std::span<const common::FeatureVector> frames,
								  const PointDepth &depth, std::size_t modes);

/* Least squares by alternation: the pose's 8 values linear given c, then c by projection given the pose. */
common::Result<AffinePoseFit, std::string> fitAffinePose(const AffinePoseModel &model, const common::FeatureVector &points,
							 int iterations = 4);

common::FeatureVector synthesiseAffinePose(const AffinePoseModel &model, const AffinePoseFit &fit);

/*
 * The experiment: for each track and training window (1, 2, 4 s), learn
 * (A) today's model (similarity pose, K 16), (B) the affine pose with the
 * depth column and K 12, (C) the same with K 16, and score them on what the
 * window did not see: every later face frame (p99 px of the fit) and the
 * paper selector's later keyframes (share with a point over 1.5 px, such
 * points a keyframe, and a payload estimate: adaptive Rice codes of the
 * quantised values' change from the previous keyframe, 0.25 px RMS per
 * coefficient step, 0.5 px per pose step, plus the residual points at
 * 0.5 px as codeKeyframes counts them). Markdown on stdout; the numbers as
 * JSON.
 */
nlohmann::json affinePoseReport(const std::vector<ShapeTrack> &tracks, const PointDepth &depth);

} /* namespace facewire::tools */
