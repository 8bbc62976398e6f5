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
