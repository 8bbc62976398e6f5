/* SPDX-License-Identifier: MIT */
/* Turns scripted parameters into landmark moves and a smooth dense warp of the photo. */
#pragma once

#include <opencv2/core.hpp>

#include "facewire/common/landmarks.h"
#include "talk_script.h"

namespace facewire::tools {

/*
 * The face is moved in two layers, both smooth dense fields and neither a
 * triangle mesh (the demo must not be made of facewire's own model):
 *
 *  - expression, in the photo's own frame: mouth, lids and brows move their
 *    landmarks, and a Gaussian RBF of those landmark displacements moves the
 *    skin around them;
 *  - head pose: a turn approximated by rotating points on a vertical
 *    cylinder with a nose bump (the near side of the face widens, the far
 *    side compresses, the nose moves most), a tilt about the neck and a small
 *    shift, faded out over a soft ellipse around head and hair so that the
 *    background and shoulders stay still.
 *
 * All lengths scale with the inter-ocular distance of the photo's landmarks.
 */
class FaceRig
{
public:
	FaceRig(const common::FeatureVector &neutral, cv::Size frame);

	/* The landmarks after the expression only, in the photo's frame. */
	common::FeatureVector expression(const TalkParams &p) const;

	/* Where a point of the photo's frame lands under the head pose. */
	cv::Point2f pose(cv::Point2f point, const TalkParams &p) const;
	common::FeatureVector pose(const common::FeatureVector &fv, const TalkParams &p) const;

	/*
	 * The backward map of the whole frame for cv::remap: CV_32FC2, for each
	 * output pixel the photo pixel it shows. `expr` is expression(p).
	 */
	cv::Mat sourceMap(const TalkParams &p, const common::FeatureVector &expr) const;

	const common::FeatureVector &neutral() const { return neutral_; }
	float interOcular() const { return iod_; }

private:
	/* Horizontal position after the cylinder turn, relative to the axis. */
	float turnedX(float xr, float y, float sinYaw, float cosYaw) const;
	float depth(float xr, float y) const;
	float headMask(cv::Point2f photoPoint) const;

	common::FeatureVector neutral_;
	cv::Size frame_;
	float iod_;
	float axisX_;		/* the cylinder's axis, a vertical line */
	float radius_;
	float axisDepth_;	/* depth the head turns about, behind the face surface */
	cv::Point2f noseCentre_;
	cv::Size2f noseSigma_;
	float noseDepth_;
	cv::Point2f pivot_;	/* roll pivot in the neck */
	cv::Point2f maskCentre_;
	cv::Size2f maskRadii_;
};

} /* namespace facewire::tools */
