/* SPDX-License-Identifier: MIT */
/* Loads the still photo, finds its face once and crops it to a talking-head framing. */
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "facewire/common/landmarks.h"
#include "facewire/common/result.h"

namespace facewire::tools {

/* The framed photo and its landmarks, in the framed image's pixels. */
struct PhotoFace {
	cv::Mat image;	/* BGR, size x size */
	common::FeatureVector landmarks;
};

/*
 * Reads `imagePath`, detects the face with dlib's HOG detector and the 68
 * points with the model at `modelPath`, then crops a square around the face
 * so that brows-to-chin is about half the frame height (as in the shared
 * clips) and scales it to `size`. Iris centres are the eye-contour centres:
 * the script never moves the gaze. Errors are messages for the user.
 */
common::Result<PhotoFace, std::string> loadPhotoFace(const std::string &imagePath,
						     const std::string &modelPath, int size);

} /* namespace facewire::tools */
