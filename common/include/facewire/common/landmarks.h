/* SPDX-License-Identifier: MIT */
/* The feature vector: 68 iBUG/dlib landmarks plus two iris centres. */
#pragma once

#include <array>
#include <cstddef>

#include <opencv2/core/types.hpp>

namespace facewire::common {

/*
 * Coordinate convention, used everywhere in facewire: image pixels, origin at
 * the top-left pixel's centre, x to the right, y down (OpenCV's and dlib's).
 *
 * "Left" and "right" always mean the image's left and right, not the
 * subject's: the image-left eye is dlib points 36..41 (the subject's right eye).
 * The paper's "left eye" is read the same way.
 */
using Point = cv::Point2f;

inline constexpr std::size_t kDlibPointCount = 68;
/* Iris centre inside the image-left eye contour (dlib 36..41). */
inline constexpr std::size_t kIrisLeft = 68;
/* Iris centre inside the image-right eye contour (dlib 42..47). */
inline constexpr std::size_t kIrisRight = 69;
inline constexpr std::size_t kFeaturePointCount = 70;

/* The feature vector of one frame, in the layout above. */
using FeatureVector = std::array<Point, kFeaturePointCount>;

/* Named dlib 68-point indices the criteria and the mesh rely on. */
namespace lm {
inline constexpr std::size_t kJawFirst = 0, kJawLast = 16;
inline constexpr std::size_t kBrowLeftFirst = 17, kBrowLeftLast = 21;
inline constexpr std::size_t kBrowRightFirst = 22, kBrowRightLast = 26;
inline constexpr std::size_t kNoseBridgeFirst = 27, kNoseBridgeLast = 30;
inline constexpr std::size_t kNostrilFirst = 31, kNostrilLast = 35;
inline constexpr std::size_t kEyeLeftFirst = 36, kEyeLeftLast = 41;
inline constexpr std::size_t kEyeRightFirst = 42, kEyeRightLast = 47;
inline constexpr std::size_t kMouthOuterFirst = 48, kMouthOuterLast = 59;
inline constexpr std::size_t kMouthInnerFirst = 60, kMouthInnerLast = 67;
/* Eye corners: outer (temporal) and inner (nasal) of each eye. */
inline constexpr std::size_t kEyeLeftOuter = 36, kEyeLeftInner = 39;
inline constexpr std::size_t kEyeRightInner = 42, kEyeRightOuter = 45;
inline constexpr std::size_t kMouthCornerLeft = 48, kMouthCornerRight = 54;
inline constexpr std::size_t kMouthInnerTop = 62, kMouthInnerBottom = 66;
} /* namespace lm */

/* Centre of an eye: the mean of its six contour points. */
Point eyeCentre(const FeatureVector &fv, bool leftEye);

/* Distance between the two eye centres, the scale every relative threshold uses. */
float interOcularDistance(const FeatureVector &fv);

/* Axis-aligned box of the 68 landmarks, enlarged by `margin` (0.1 = 10%) on each axis. */
cv::Rect2f landmarkBox(const FeatureVector &fv, float margin = 0.0f);

/* Linear blend a + t (b - a), point by point. */
FeatureVector lerp(const FeatureVector &a, const FeatureVector &b, float t);

} /* namespace facewire::common */
