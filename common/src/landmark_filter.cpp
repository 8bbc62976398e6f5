/* SPDX-License-Identifier: MIT */
/* One-Euro landmark smoothing. */
#include "facewire/common/landmark_filter.h"

#include <cmath>
#include <numbers>

namespace facewire::common {

namespace {

/* Smoothing factor of a first-order low-pass of cut-off fc sampled every dt. */
float alpha(float fc, float dt)
{
	const float tau = 1.0f / (2.0f * std::numbers::pi_v<float> * fc);
	return 1.0f / (1.0f + tau / dt);
}

} /* namespace */

LandmarkFilter::LandmarkFilter(const LandmarkFilterConfig &config)
	: config_(config)
{
}

FeatureVector LandmarkFilter::filter(const FeatureVector &points, float dt)
{
	if (!primed_ || !(dt > 0)) {
		value_ = points;
		speed_.fill(0.0f);
		primed_ = true;
		return value_;
	}
	const float aSpeed = alpha(config_.speedCutoffHz, dt);
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		const Point d = points[i] - value_[i];
		const float rawSpeed = std::hypot(d.x, d.y) / dt;
		speed_[i] += aSpeed * (rawSpeed - speed_[i]);
		const float a = alpha(config_.minCutoffHz + config_.beta * speed_[i], dt);
		value_[i] += d * a;
	}
	return value_;
}

} /* namespace facewire::common */
