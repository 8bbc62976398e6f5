/* SPDX-License-Identifier: MIT */
/* Quantisation of feature vectors for the wire. */
#include "facewire/common/quantization.h"

#include <algorithm>
#include <cmath>

namespace facewire::common {

namespace {

int32_t quantiseOne(float v, float step)
{
	const double q = std::round(static_cast<double>(v) / step);
	return static_cast<int32_t>(std::clamp(q, -static_cast<double>(kMaxQuantisedCoord),
					       static_cast<double>(kMaxQuantisedCoord)));
}

} /* namespace */

std::vector<int32_t> quantise(const FeatureVector &fv, float step)
{
	std::vector<int32_t> out;
	out.reserve(2 * fv.size());
	for (const Point &p : fv) {
		out.push_back(quantiseOne(p.x, step));
		out.push_back(quantiseOne(p.y, step));
	}
	return out;
}

QuantisedRange quantiseWithin(const FeatureVector &fv, float step, float tolerance)
{
	QuantisedRange r;
	r.coords = quantise(fv, step);
	r.low = r.coords;
	r.high = r.coords;
	if (!(tolerance > 0.0f) || !std::isfinite(tolerance) || !(step > 0.0f) || !std::isfinite(step))
		return r;
	const double limit = kMaxQuantisedCoord;
	for (std::size_t i = 0; i < r.coords.size(); ++i) {
		const Point &p = fv[i / 2];
		const double v = (i & 1) ? p.y : p.x;
		if (!std::isfinite(v))
			continue;
		const double lo = std::clamp(std::ceil((v - tolerance) / step), -limit, limit);
		const double hi = std::clamp(std::floor((v + tolerance) / step), -limit, limit);
		r.low[i] = std::min(r.coords[i], static_cast<int32_t>(lo));
		r.high[i] = std::max(r.coords[i], static_cast<int32_t>(hi));
	}
	return r;
}

bool dequantise(std::span<const int32_t> coords, float step, FeatureVector &out)
{
	if (coords.size() != 2 * kFeaturePointCount)
		return false;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i)
		out[i] = Point(static_cast<float>(coords[2 * i] * static_cast<double>(step)),
			       static_cast<float>(coords[2 * i + 1] * static_cast<double>(step)));
	return true;
}

} /* namespace facewire::common */
