/* SPDX-License-Identifier: MIT */
/* FaceAnalyzer: one frame in, the feature vector of its face out. */
#pragma once

#include <array>

#include <opencv2/core/mat.hpp>

#include "facewire/common/landmarks.h"

namespace facewire::sender {

struct AnalysisResult {
	bool faceFound = false;
	/* 68 dlib landmarks + iris centres (indices 68, 69), full-frame pixels, as in landmarks.h. */
	common::FeatureVector points{};
	std::array<bool, 2> irisFound{}; /* false: the iris point fell back to the eye centre */
	/* true when this frame ran the HOG detector on the whole frame (the small
	 * periodic verification of a tracked face does not count) */
	bool detectorRan = false;
	cv::Rect faceBox; /* the box the shape predictor used */
};

/*
 * Analyses a stream of frames from one source, in order; implementations may
 * keep tracking state between calls. analyze() never throws.
 */
class FaceAnalyzer
{
public:
	virtual ~FaceAnalyzer() = default;

	/* bgr: 8UC3 (8UC1 grey is accepted too). An empty frame gives faceFound = false. */
	virtual AnalysisResult analyze(const cv::Mat &bgr) = 0;
	/* Forgets tracking state: the next frame runs the detector. */
	virtual void reset() = 0;
};

} /* namespace facewire::sender */
