/* SPDX-License-Identifier: MIT */
/* Feature vector <-> integer coordinates in units of the session's quantisation step. */
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "facewire/common/landmarks.h"

namespace facewire::common {

/*
 * Coordinates become round(v / step) (half away from zero), laid out as
 * x0, y0, x1, y1, ... in feature-vector order: what KEYFRAME carries.
 * Values are clamped to +-(2^20 - 1) so any frame up to 65535 px wide at a
 * step down to 1/16 px fits the wire's range.
 */
inline constexpr int32_t kMaxQuantisedCoord = (1 << 20) - 1;

std::vector<int32_t> quantise(const FeatureVector &fv, float step);

/*
 * The codes a coordinate may go as when it may be off by up to tolerance
 * px: low[i] = ceil((v - tolerance) / step) and high[i] = floor((v +
 * tolerance) / step), widened to take in coords[i] (quantise()'s), all
 * clamped as quantise() clamps. A tolerance below step / 2 (0 too) leaves
 * only the rounded code.
 */
struct QuantisedRange {
	std::vector<int32_t> coords, low, high;
};
QuantisedRange quantiseWithin(const FeatureVector &fv, float step, float tolerance);

/* The inverse; coords must hold 2 * kFeaturePointCount values (false otherwise). */
bool dequantise(std::span<const int32_t> coords, float step, FeatureVector &out);

} /* namespace facewire::common */
