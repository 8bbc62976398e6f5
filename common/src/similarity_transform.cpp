/* SPDX-License-Identifier: MIT */
/* 2D similarity transforms and their closed-form least-squares estimate. */
#include "facewire/common/similarity_transform.h"

#include <cmath>

namespace facewire::common {

SimilarityTransform SimilarityTransform::fromParams(float scale, float angle, Point translation)
{
	return { scale * std::cos(angle), scale * std::sin(angle), translation.x, translation.y };
}

float SimilarityTransform::scale() const
{
	return std::hypot(a, b);
}

float SimilarityTransform::angle() const
{
	return std::atan2(b, a);
}

SimilarityTransform SimilarityTransform::inverse() const
{
	const float s2 = a * a + b * b;
	if (s2 <= 0.0f)
		return {};
	/* The inverse of s R is R^T / s. */
	const float ia = a / s2, ib = -b / s2;
	return { ia, ib, -(ia * tx - ib * ty), -(ib * tx + ia * ty) };
}

SimilarityTransform SimilarityTransform::compose(const SimilarityTransform &o) const
{
	const Point t = apply({ o.tx, o.ty });
	return { a * o.a - b * o.b, b * o.a + a * o.b, t.x, t.y };
}

std::optional<SimilarityTransform> estimateSimilarity(std::span<const Point> src,
						      std::span<const Point> dst)
{
	if (src.size() != dst.size() || src.size() < 2)
		return std::nullopt;

	/* Centred sums in double: landmarks are hundreds of pixels from the origin. */
	double msx = 0, msy = 0, mdx = 0, mdy = 0;
	for (std::size_t i = 0; i < src.size(); ++i) {
		msx += src[i].x;
		msy += src[i].y;
		mdx += dst[i].x;
		mdy += dst[i].y;
	}
	const double n = static_cast<double>(src.size());
	msx /= n;
	msy /= n;
	mdx /= n;
	mdy /= n;

	double ss = 0, sa = 0, sb = 0;
	for (std::size_t i = 0; i < src.size(); ++i) {
		const double x = src[i].x - msx, y = src[i].y - msy;
		const double u = dst[i].x - mdx, v = dst[i].y - mdy;
		ss += x * x + y * y;
		sa += x * u + y * v;
		sb += x * v - y * u;
	}
	if (!(ss > 1e-12) || !std::isfinite(sa) || !std::isfinite(sb))
		return std::nullopt;

	const double a = sa / ss, b = sb / ss;
	return SimilarityTransform{ static_cast<float>(a), static_cast<float>(b),
				    static_cast<float>(mdx - (a * msx - b * msy)),
				    static_cast<float>(mdy - (b * msx + a * msy)) };
}

} /* namespace facewire::common */
