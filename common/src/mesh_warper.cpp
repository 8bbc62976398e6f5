/* SPDX-License-Identifier: MIT */
/* Dense inverse-affine map rasterised per triangle, then one fixed-point cv::remap. */
#include "facewire/common/mesh_warper.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <opencv2/imgproc.hpp>

#include "facewire/common/mesh_rasteriser.h"

namespace facewire::common {

namespace {

/* OpenCV's remap tables: 5 fractional bits per axis (INTER_BITS). */
constexpr int kFracBits = 5;
constexpr float kFracScale = 1 << kFracBits;
constexpr int kFracMask = (1 << kFracBits) - 1;
/* Source coordinates are clamped so that their fixed-point form fits int16 after the shift. */
constexpr float kCoordLimit = 16000.0f;

/* The 2x3 affine taking the triangle p (output) to q (texture); false if p has no area. */
bool inverseAffine(const Point p[3], const Point q[3], double m[6])
{
	const double ax = p[1].x - p[0].x, ay = p[1].y - p[0].y;
	const double bx = p[2].x - p[0].x, by = p[2].y - p[0].y;
	const double det = ax * by - bx * ay;
	if (std::abs(det) < 1e-9)
		return false;
	const double ux = q[1].x - q[0].x, uy = q[1].y - q[0].y;
	const double vx = q[2].x - q[0].x, vy = q[2].y - q[0].y;
	/* [u v] * [a b]^-1, with [a b]^-1 = [by -bx; -ay ax] / det. */
	m[0] = (ux * by - vx * ay) / det;
	m[1] = (-ux * bx + vx * ax) / det;
	m[3] = (uy * by - vy * ay) / det;
	m[4] = (-uy * bx + vy * ax) / det;
	m[2] = q[0].x - m[0] * p[0].x - m[1] * p[0].y;
	m[5] = q[0].y - m[3] * p[0].x - m[4] * p[0].y;
	return std::isfinite(m[0]) && std::isfinite(m[1]) && std::isfinite(m[2]) &&
	       std::isfinite(m[3]) && std::isfinite(m[4]) && std::isfinite(m[5]);
}

} /* namespace */

MeshWarper::MeshWarper(cv::Size size)
	: size_(size), identity1_(size, CV_16SC2), map1_(size, CV_16SC2), map2_(size, CV_16UC1)
{
	for (int y = 0; y < size.height; ++y) {
		cv::Vec2s *row = identity1_.ptr<cv::Vec2s>(y);
		for (int x = 0; x < size.width; ++x)
			row[x] = cv::Vec2s(static_cast<short>(x), static_cast<short>(y));
	}
	identity1_.copyTo(map1_);
	map2_.setTo(0);
}

void MeshWarper::buildMap(std::span<const Point> out, std::span<const Point> texture,
			  std::span<const Triangle> triangles)
{
	/* Uncovered pixels keep their own position: a copy of the texture. */
	identity1_.copyTo(map1_);
	map2_.setTo(0);

	for (const Triangle &t : triangles) {
		if (t[0] >= out.size() || t[1] >= out.size() || t[2] >= out.size() ||
		    t[0] >= texture.size() || t[1] >= texture.size() || t[2] >= texture.size())
			continue;
		const Point p[3] = { out[t[0]], out[t[1]], out[t[2]] };
		const Point q[3] = { texture[t[0]], texture[t[1]], texture[t[2]] };
		double m[6];
		if (!inverseAffine(p, q, m))
			continue;
		const float m0 = static_cast<float>(m[0] * kFracScale);
		const float m3 = static_cast<float>(m[3] * kFracScale);

		rasteriseTriangle(p[0], p[1], p[2], size_, [&](int y, int x0, int x1) {
			cv::Vec2s *row1 = map1_.ptr<cv::Vec2s>(y);
			std::uint16_t *row2 = map2_.ptr<std::uint16_t>(y);
			/* Row constant in double, per-pixel step in float: exact enough over 512 px. */
			const float cx = static_cast<float>((m[1] * y + m[2]) * kFracScale);
			const float cy = static_cast<float>((m[4] * y + m[5]) * kFracScale);
			const float lim = kCoordLimit * kFracScale;
			/* The span's ends bound its source coordinates (affine): clamp only if they may overflow. */
			const float ax = m0 * x0 + cx, bx = m0 * (x1 - 1) + cx;
			const float ay = m3 * x0 + cy, by = m3 * (x1 - 1) + cy;
			const bool safe = std::abs(ax) < lim && std::abs(bx) < lim && std::abs(ay) < lim &&
					  std::abs(by) < lim;
			for (int x = x0; x < x1; ++x) {
				float fx = m0 * x + cx, fy = m3 * x + cy;
				if (!safe) {
					fx = std::clamp(fx, -lim, lim);
					fy = std::clamp(fy, -lim, lim);
				}
				const int ix = cvRound(fx);
				const int iy = cvRound(fy);
				row1[x] = cv::Vec2s(static_cast<short>(ix >> kFracBits),
						    static_cast<short>(iy >> kFracBits));
				row2[x] = static_cast<std::uint16_t>(((iy & kFracMask) << kFracBits) |
								     (ix & kFracMask));
			}
		});
	}
}

void MeshWarper::remap(const cv::Mat &texture, cv::Mat &out) const
{
	cv::remap(texture, out, map1_, map2_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
}

cv::Mat coverageCount(cv::Size size, std::span<const Point> vertices, std::span<const Triangle> triangles)
{
	cv::Mat count(size, CV_16UC1, cv::Scalar(0));
	for (const Triangle &t : triangles) {
		if (t[0] >= vertices.size() || t[1] >= vertices.size() || t[2] >= vertices.size())
			continue;
		rasteriseTriangle(vertices[t[0]], vertices[t[1]], vertices[t[2]], size,
				  [&](int y, int x0, int x1) {
					  std::uint16_t *row = count.ptr<std::uint16_t>(y);
					  for (int x = x0; x < x1; ++x)
						  ++row[x];
				  });
	}
	return count;
}

} /* namespace facewire::common */
