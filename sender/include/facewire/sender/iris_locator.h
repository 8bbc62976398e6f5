/* SPDX-License-Identifier: MIT */
/* Classical iris-centre locator inside a dlib eye contour. */
#pragma once

#include <opencv2/core/mat.hpp>

#include "facewire/common/landmarks.h"

namespace facewire::sender {

/*
 * Finds the iris centre of one eye in an 8UC1 frame: a darkness-weighted
 * centroid inside the eyelid polygon (dlib 36..41 for the image-left eye,
 * 42..47 for the image-right one; see landmarks.h), refined by a few
 * mean-shift steps in a disc of the iris's expected radius so that shadows
 * in the eye corners do not pull it.
 *
 * Falls back to the eye-contour centre, with *found = false, when the eye is
 * closed (opening small against its width), the eye is out of the frame, or
 * the eye region has no dark blob. `found` may be null. Only reads the
 * 68 landmark entries of fv. Pixels of the frame, as in landmarks.h.
 */
common::Point locateIris(const cv::Mat &grey, const common::FeatureVector &fv, bool leftEye, bool *found);

} /* namespace facewire::sender */
