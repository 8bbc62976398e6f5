/* SPDX-License-Identifier: MIT */
/* A 2D similarity (scale, rotation, translation) and its least-squares estimate. */
#pragma once

#include <optional>
#include <span>

#include "facewire/common/landmarks.h"

namespace facewire::common {

/*
 * x' = a x - b y + tx, y' = b x + a y + ty, with a = s cos(theta) and
 * b = s sin(theta). Kept in this linear form because the least-squares
 * estimate is linear in (a, b, tx, ty); angles follow the image convention
 * (y down), so a positive angle turns clockwise on screen.
 */
struct SimilarityTransform {
	float a = 1.0f;
	float b = 0.0f;
	float tx = 0.0f;
	float ty = 0.0f;

	static SimilarityTransform fromParams(float scale, float angle, Point translation);

	Point apply(Point p) const { return { a * p.x - b * p.y + tx, b * p.x + a * p.y + ty }; }
	float scale() const;
	float angle() const;
	/* Undefined (returns identity) when scale() is zero. */
	SimilarityTransform inverse() const;
	/* (this * other)(p) == this->apply(other.apply(p)). */
	SimilarityTransform compose(const SimilarityTransform &other) const;
};

/*
 * Least-squares similarity taking src[i] to dst[i] (closed form, Umeyama
 * without reflection). Empty when the spans differ in size, hold fewer than
 * two points or the source points all coincide.
 */
std::optional<SimilarityTransform> estimateSimilarity(std::span<const Point> src,
						      std::span<const Point> dst);

} /* namespace facewire::common */
