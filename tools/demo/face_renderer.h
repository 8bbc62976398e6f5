/* SPDX-License-Identifier: MIT */
/* Renders one demo frame: the warped photo plus drawn mouth interior and eyelids. */
#pragma once

#include <opencv2/core.hpp>

#include "face_rig.h"
#include "facewire/common/landmarks.h"
#include "talk_script.h"

namespace facewire::tools {

/*
 * A warp can only move pixels the photo has: an opened mouth needs an
 * interior and teeth the closed photo lacks, and a shut eye needs a lid over
 * it. Those are drawn after the warp, softly, from the posed landmarks.
 */
class FaceRenderer
{
public:
	/* `photo` is the BGR frame-sized crop the rig's landmarks refer to. */
	FaceRenderer(cv::Mat photo, const FaceRig &rig);

	/* Renders frame `p` into `out`; `posed` receives the 70 points as they appear in it. */
	void render(const TalkParams &p, cv::Mat &out, common::FeatureVector &posed) const;

private:
	void drawMouth(cv::Mat &img, const common::FeatureVector &posed) const;
	void drawLid(cv::Mat &img, const common::FeatureVector &open,
		     const common::FeatureVector &posed, bool leftEye, float blink) const;

	cv::Mat photo_;
	const FaceRig &rig_;
	float neutralGap_;
};

} /* namespace facewire::tools */
