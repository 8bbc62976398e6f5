/* SPDX-License-Identifier: MIT */
/* Grey-level co-occurrence matrix and its four properties, as MATLAB's graycomatrix/graycoprops. */
#pragma once

#include <array>
#include <cstdint>

#include <opencv2/core/mat.hpp>

namespace facewire::common {

/*
 * MATLAB's graycomatrix defaults for a uint8 image: 8 levels, GrayLimits
 * [0 255], offset [0 1] (each pixel paired with its right-hand neighbour),
 * not symmetric.
 *
 * MATLAB quantises with SI = floor(v * 8/255 + 1), then clips SI to [1, 8].
 * For 8-bit v the 0-based level floor(v * 8/255) only reaches an integer at
 * v = 0 and v = 255 (255 k / 8 is not an integer for k = 1..7), and the clip
 * folds 255 (level 8) into level 7, so the rule is exactly v >> 5:
 * 0..31 -> 0, 32..63 -> 1, ..., 224..255 -> 7. The unit test checks this
 * against the double-precision formula for all 256 values.
 */
inline constexpr int kGlcmLevels = 8;

constexpr int glcmLevel(std::uint8_t v) { return v >> 5; }

/* p(i, j): row i is the level of the left pixel, column j its right neighbour's. */
using GlcmMatrix = std::array<std::array<double, kGlcmLevels>, kGlcmLevels>;

struct GlcmProperties {
	double energy;
	double correlation;
	double contrast;
	double homogeneity;
};

/*
 * The co-occurrence counts of an 8UC1 image, normalised to sum to 1 (as
 * graycoprops normalises before it computes anything). An image with fewer
 * than two columns, or not 8UC1, has no pairs: all zeros.
 */
GlcmMatrix glcmMatrix(const cv::Mat &grey8);

/*
 * graycoprops on a normalised matrix:
 *   energy      = sum p^2
 *   correlation = sum (i - mu_i)(j - mu_j) p / (sigma_i sigma_j)
 *   contrast    = sum |i - j|^2 p
 *   homogeneity = sum p / (1 + |i - j|)
 * MATLAB returns NaN for the correlation of a matrix whose rows or columns
 * have zero spread (a flat image); here it is 1, as scikit-image does, so
 * that per-frame differences and their means stay finite.
 */
GlcmProperties glcmProperties(const GlcmMatrix &p);

/* glcmProperties(glcmMatrix(grey8)). */
GlcmProperties glcmProperties(const cv::Mat &grey8);

} /* namespace facewire::common */
