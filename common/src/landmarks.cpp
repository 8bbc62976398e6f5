/* SPDX-License-Identifier: MIT */
/* Feature vector helpers. */
#include "facewire/common/landmarks.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace facewire::common {

Point eyeCentre(const FeatureVector &fv, bool leftEye)
{
	const std::size_t first = leftEye ? lm::kEyeLeftFirst : lm::kEyeRightFirst;
	Point sum(0.0f, 0.0f);
	for (std::size_t i = first; i < first + 6; ++i)
		sum += fv[i];
	return sum * (1.0f / 6.0f);
}

float interOcularDistance(const FeatureVector &fv)
{
	const Point d = eyeCentre(fv, true) - eyeCentre(fv, false);
	return std::hypot(d.x, d.y);
}

cv::Rect2f landmarkBox(const FeatureVector &fv, float margin)
{
	float x0 = std::numeric_limits<float>::max(), y0 = x0;
	float x1 = std::numeric_limits<float>::lowest(), y1 = x1;
	for (std::size_t i = 0; i < kDlibPointCount; ++i) {
		x0 = std::min(x0, fv[i].x);
		y0 = std::min(y0, fv[i].y);
		x1 = std::max(x1, fv[i].x);
		y1 = std::max(y1, fv[i].y);
	}
	const float w = x1 - x0, h = y1 - y0;
	return { x0 - w * margin / 2, y0 - h * margin / 2, w * (1 + margin), h * (1 + margin) };
}

FeatureVector lerp(const FeatureVector &a, const FeatureVector &b, float t)
{
	FeatureVector out;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i)
		out[i] = a[i] + (b[i] - a[i]) * t;
	return out;
}

} /* namespace facewire::common */
