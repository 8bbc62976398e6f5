/* SPDX-License-Identifier: MIT */
/* Linear interpolation of feature vectors, eq. 2. */
#include "facewire/common/interpolation.h"

#include <algorithm>

namespace facewire::common {

FeatureVector interpolateFeatures(const FeatureVector &fvI, int64_t i,
				  const FeatureVector &fvJ, int64_t j, int64_t k)
{
	if (j <= i)
		return k < j ? fvI : fvJ;
	k = std::clamp(k, i, j);
	/* Computed in double so that long gaps keep the exact end points. */
	const double t = static_cast<double>(k - i) / static_cast<double>(j - i);
	return lerp(fvI, fvJ, static_cast<float>(t));
}

} /* namespace facewire::common */
