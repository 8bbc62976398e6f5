/* SPDX-License-Identifier: MIT */
/* Fitting CANDIDE-3 to a feature vector: the dlib <-> MPEG-4 feature point table and weak-perspective pose. */
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include <opencv2/core/matx.hpp>

#include "facewire/common/landmarks.h"

namespace facewire::common {

/*
 * One correspondence: the mean of up to two feature points (landmarks.h
 * indices) matches the mean of up to four CANDIDE-3 vertices.
 */
struct Candide3Correspondence {
	std::uint8_t landmarkCount;
	std::array<std::uint8_t, 2> landmarks;
	std::uint8_t vertexCount;
	std::array<std::uint8_t, 4> vertices;
};

/* The table, built from Appendices A and B of the CANDIDE-3 report (one FP per entry). */
std::span<const Candide3Correspondence> candide3Correspondences();

/*
 * Weak perspective (scaled orthographic) pose: image = scale * R[0..1] * X + t
 * with X in image-oriented model coordinates (x right, y down, z away from
 * the camera: the file's y and z negated).
 */
struct Candide3Pose {
	cv::Matx33f rotation = cv::Matx33f::eye();
	float scale = 1.0f;
	cv::Point2f translation{ 0.0f, 0.0f };
};

/*
 * Least-squares pose fit: affine camera by linear least squares over the
 * correspondences, then its 2x3 part replaced by the nearest scaled
 * orthonormal one (SVD) and the translation refitted. Empty when the fit is
 * degenerate or model has fewer vertices than the table needs.
 */
std::optional<Candide3Pose> fitCandide3Pose(std::span<const cv::Point3f> model, const FeatureVector &fv);

/* Projects every model vertex (file coordinates) with pose into out. */
void projectCandide3(std::span<const cv::Point3f> model, const Candide3Pose &pose, std::vector<Point> &out);

} /* namespace facewire::common */
