/* SPDX-License-Identifier: MIT */
/* Classical iris-centre locator inside a dlib eye contour. */
#pragma once

#include <opencv2/core/mat.hpp>

#include "facewire/common/landmarks.h"

namespace facewire::sender {

/*
 * Finds the iris centre of one eye in an 8UC1 frame, inside the eyelid
 * polygon (dlib 36..41 for the image-left eye, 42..47 for the image-right
 * one; see landmarks.h), slightly shrunk to keep the lid line out. On the eye
 * patch resampled to ~48 px wide, pixels darker than halfway between the
 * eye's 5th and 60th grey percentiles weigh by their darkness; the seed is
 * the iris-sized window holding the most darkness, then a few mean-shift
 * steps with a kernel of the iris's expected radius (0.2 eye widths) give a
 * sub-pixel centre that lashes, lid shadow and dark corners barely pull.
 * Costs ~10 us per eye.
 *
 * Falls back to the eye-contour centre, with *found = false, when the eye is
 * closed (opening small against its width), the eye is out of the frame, or
 * the eye region has no dark blob. `found` may be null. Only reads the
 * 68 landmark entries of fv. Pixels of the frame, as in landmarks.h.
 */
common::Point locateIris(const cv::Mat &grey, const common::FeatureVector &fv, bool leftEye, bool *found);

} /* namespace facewire::sender */
