/* SPDX-License-Identifier: MIT */
/* The paper's eleven keyframe criteria: distances between feature points. */
#pragma once

#include <array>
#include <cstddef>

#include "facewire/common/landmarks.h"

namespace facewire::common {

inline constexpr std::size_t kCriteriaCount = 11;

/*
 * Criteria of one frame, in the paper's order (METHOD.md table), in pixels.
 * Index 0 is criterion 1. How each paper point maps to dlib points:
 *
 *  0, 1  top of eye (mean of the two upper-lid points 37,38 / 43,44) to the
 *        bottom of the eyebrow (mean of the middle brow points 18..20 /
 *        23..25; dlib has one brow contour, so its middle stands for the
 *        brow's lower edge; averaging three points also halves their noise)
 *  2, 3  top of eye to bottom of eye (mean of 40,41 / 46,47)
 *  4, 5  iris centre (68 / 69) to the eye's image-left corner (36 / 42)
 *  6, 7  iris centre to the bottom of the eye (mean of 40,41 / 46,47)
 *  8     inner top lip (62) to inner bottom lip (66)
 *  9     left mouth corner (48) to right mouth corner (54)
 *  10    nostrils (mean of the wings 31, 35) to the midpoint between the
 *        eye centres, measured along the face's vertical axis (normal to the
 *        eye line) so that head roll does not read as a nose raise
 */
using Criteria = std::array<float, kCriteriaCount>;

Criteria computeCriteria(const FeatureVector &fv);

} /* namespace facewire::common */
