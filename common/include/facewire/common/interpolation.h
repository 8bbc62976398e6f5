/* SPDX-License-Identifier: MIT */
/* Feature vectors between keyframes (paper eq. 2). */
#pragma once

#include <cstdint>

#include "facewire/common/landmarks.h"

namespace facewire::common {

/*
 * FV_k = FV_i + (k - i) / (j - i) * (FV_j - FV_i), for keyframes i < j and
 * i <= k <= j. k outside [i, j] is clamped: the receiver never extrapolates
 * through this function.
 */
FeatureVector interpolateFeatures(const FeatureVector &fvI, int64_t i,
				  const FeatureVector &fvJ, int64_t j, int64_t k);

} /* namespace facewire::common */
