/* SPDX-License-Identifier: MIT */
/* Inverse-affine texture mapping of a triangle mesh: one dense map, one cv::remap. */
#pragma once

#include <span>

#include <opencv2/core/mat.hpp>

#include "facewire/common/face_mesh.h"

namespace facewire::common {

/*
 * For each output pixel, the triangle covering it in the output layout gives
 * the inverse affine A_i^-1 back to the texture layout (paper eq. 1 read
 * backwards, so no holes). The map is written straight in OpenCV's
 * fixed-point form (CV_16SC2 integer part, CV_16UC1 1/32-pixel fraction
 * index) so that cv::remap does not convert it again. Pixels no triangle
 * covers sample the texture at their own position.
 */
class MeshWarper
{
public:
	explicit MeshWarper(cv::Size size);

	cv::Size size() const { return size_; }

	/*
	 * out: the triangle vertices in the output frame; texture: the same
	 * vertices in the texture. Triangles with an index out of range or no
	 * area in either layout are skipped.
	 */
	void buildMap(std::span<const Point> out, std::span<const Point> texture,
		      std::span<const Triangle> triangles);

	/* One cv::remap (bilinear, replicated border) of texture through the map. */
	void remap(const cv::Mat &texture, cv::Mat &out) const;

	const cv::Mat &mapIntegers() const { return map1_; }
	const cv::Mat &mapFractions() const { return map2_; }

private:
	cv::Size size_;
	cv::Mat identity1_;
	cv::Mat map1_;
	cv::Mat map2_;
};

/* How many triangles cover each pixel (CV_16UC1), by the warper's own fill rule. */
cv::Mat coverageCount(cv::Size size, std::span<const Point> vertices, std::span<const Triangle> triangles);

} /* namespace facewire::common */
