/* SPDX-License-Identifier: MIT */
/* The eleven criteria of paper Sec. 3.1.1 over the 70-point feature vector. */
#include "facewire/common/criteria.h"

#include <cmath>

namespace facewire::common {

namespace {

float dist(Point a, Point b)
{
	return std::hypot(a.x - b.x, a.y - b.y);
}

Point mean2(const FeatureVector &fv, std::size_t a, std::size_t b)
{
	return (fv[a] + fv[b]) * 0.5f;
}

Point mean3(const FeatureVector &fv, std::size_t a, std::size_t b, std::size_t c)
{
	return (fv[a] + fv[b] + fv[c]) * (1.0f / 3.0f);
}

} /* namespace */

Criteria computeCriteria(const FeatureVector &fv)
{
	const Point eyeTopL = mean2(fv, 37, 38), eyeTopR = mean2(fv, 43, 44);
	const Point eyeBotL = mean2(fv, 40, 41), eyeBotR = mean2(fv, 46, 47);
	const Point browL = mean3(fv, 18, 19, 20), browR = mean3(fv, 23, 24, 25);
	const Point irisL = fv[kIrisLeft], irisR = fv[kIrisRight];

	const Point eyeCL = eyeCentre(fv, true), eyeCR = eyeCentre(fv, false);
	const Point eyeMid = (eyeCL + eyeCR) * 0.5f;
	const Point nostrils = mean2(fv, 31, 35);
	/* Unit normal to the eye line, pointing down the face. */
	Point axis(-(eyeCR.y - eyeCL.y), eyeCR.x - eyeCL.x);
	const float len = std::hypot(axis.x, axis.y);
	axis = len > 0 ? axis * (1.0f / len) : Point(0.0f, 1.0f);

	Criteria c;
	c[0] = dist(eyeTopL, browL);
	c[1] = dist(eyeTopR, browR);
	c[2] = dist(eyeTopL, eyeBotL);
	c[3] = dist(eyeTopR, eyeBotR);
	c[4] = dist(irisL, fv[lm::kEyeLeftOuter]);
	c[5] = dist(irisR, fv[lm::kEyeRightInner]);
	c[6] = dist(irisL, eyeBotL);
	c[7] = dist(irisR, eyeBotR);
	c[8] = dist(fv[lm::kMouthInnerTop], fv[lm::kMouthInnerBottom]);
	c[9] = dist(fv[lm::kMouthCornerLeft], fv[lm::kMouthCornerRight]);
	c[10] = std::abs((nostrils - eyeMid).dot(axis));
	return c;
}

} /* namespace facewire::common */
