/* SPDX-License-Identifier: MIT */
/* Triangle scan conversion into row spans with a top-left fill rule. */
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/core/types.hpp>

#include "facewire/common/landmarks.h"

namespace facewire::common {

/*
 * Calls span(y, x0, x1) for every pixel row y of the triangle, covering the
 * pixel centres x0 <= x < x1 (integers, clipped to size). A pixel centre is
 * inside when it is strictly inside, or on a left or top edge: two triangles
 * sharing an edge therefore cover each pixel along it exactly once. Each edge
 * is evaluated from its endpoints sorted the same way whichever triangle asks,
 * so the neighbours compute bit-identical crossings. Works for either
 * orientation; degenerate triangles cover nothing.
 */
template<typename SpanFn>
void rasteriseTriangle(Point a, Point b, Point c, cv::Size size, SpanFn &&span)
{
	std::array<Point, 3> v{ a, b, c };
	const auto below = [](const Point &p, const Point &q) {
		return p.y < q.y || (p.y == q.y && p.x < q.x);
	};
	std::sort(v.begin(), v.end(), below);
	if (!(v[2].y > v[0].y))
		return;

	/* x where the row y crosses the edge p->q, p above q. */
	const auto crossing = [](const Point &p, const Point &q, double y) {
		return static_cast<double>(p.x) +
		       (y - p.y) * (static_cast<double>(q.x) - p.x) / (static_cast<double>(q.y) - p.y);
	};

	const int yBegin = std::max(0, static_cast<int>(std::ceil(v[0].y)));
	const int yEnd = std::min(size.height, static_cast<int>(std::ceil(v[2].y)));
	for (int y = yBegin; y < yEnd; ++y) {
		const double xl = crossing(v[0], v[2], y);
		const double xs = y < v[1].y ? crossing(v[0], v[1], y) : crossing(v[1], v[2], y);
		const double lo = std::min(xl, xs), hi = std::max(xl, xs);
		const int x0 = static_cast<int>(std::max(0.0, std::ceil(lo)));
		const int x1 = static_cast<int>(std::min<double>(size.width, std::ceil(hi)));
		if (x0 < x1)
			span(y, x0, x1);
	}
}

} /* namespace facewire::common */
