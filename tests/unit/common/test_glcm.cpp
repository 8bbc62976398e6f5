/* SPDX-License-Identifier: MIT */
/* GLCM quantisation, matrix and graycoprops against hand-computed values. */
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "facewire/common/glcm.h"

using namespace facewire::common;

namespace {

cv::Mat tinyImage()
{
	/*
	 * Levels (v >> 5):     0  1  2  7
	 *                      1  0  6  3
	 *                      2  2  2  0
	 */
	return (cv::Mat_<std::uint8_t>(3, 4) << 0, 40, 80, 255,
		33, 31, 200, 100,
		64, 64, 64, 10);
}

} /* namespace */

TEST(Glcm, LevelMatchesMatlabScalingForEveryByte)
{
	/* graycomatrix: SI = floor(v * NL / (255 - 0) + 1), clipped to [1, NL]. */
	for (int v = 0; v < 256; ++v) {
		const double slope = 8.0 / 255.0;
		double si = std::floor(slope * v + 1.0);
		si = std::min(si, 8.0);
		si = std::max(si, 1.0);
		EXPECT_EQ(glcmLevel(static_cast<std::uint8_t>(v)), static_cast<int>(si) - 1) << v;
	}
	EXPECT_EQ(glcmLevel(31), 0);
	EXPECT_EQ(glcmLevel(32), 1);
	EXPECT_EQ(glcmLevel(224), 7);
	EXPECT_EQ(glcmLevel(255), 7);
}

TEST(Glcm, MatrixOfTinyImage)
{
	/*
	 * Right-neighbour pairs, 3 rows x 3 = 9:
	 * row 0: (0,1) (1,2) (2,7); row 1: (1,0) (0,6) (6,3); row 2: (2,2) (2,2) (2,0).
	 */
	const GlcmMatrix p = glcmMatrix(tinyImage());
	GlcmMatrix expected{};
	expected[0][1] = expected[1][2] = expected[2][7] = 1.0 / 9;
	expected[1][0] = expected[0][6] = expected[6][3] = 1.0 / 9;
	expected[2][2] = 2.0 / 9;
	expected[2][0] = 1.0 / 9;
	double sum = 0.0;
	for (int i = 0; i < kGlcmLevels; ++i)
		for (int j = 0; j < kGlcmLevels; ++j) {
			EXPECT_DOUBLE_EQ(p[i][j], expected[i][j]) << i << "," << j;
			sum += p[i][j];
		}
	EXPECT_DOUBLE_EQ(sum, 1.0);
}

TEST(Glcm, OddAndEvenWidthsCountEveryPair)
{
	/* Width 5 exercises the tail of the two-at-a-time loop: levels 0 1 2 3 4. */
	const cv::Mat odd = (cv::Mat_<std::uint8_t>(1, 5) << 0, 32, 64, 96, 128);
	const GlcmMatrix p = glcmMatrix(odd);
	for (int i = 0; i < 4; ++i)
		EXPECT_DOUBLE_EQ(p[i][i + 1], 0.25);
	EXPECT_DOUBLE_EQ(p[4][4], 0.0);

	const cv::Mat one = (cv::Mat_<std::uint8_t>(2, 1) << 0, 255);
	EXPECT_DOUBLE_EQ(glcmMatrix(one)[0][0], 0.0);
}

TEST(Glcm, PropertiesOfTinyImage)
{
	const GlcmProperties g = glcmProperties(tinyImage());

	/* Energy = 7 (1/9)^2 + (2/9)^2 = 11/81. */
	EXPECT_NEAR(g.energy, 11.0 / 81.0, 1e-12);

	/* Contrast = (1 + 1 + 25 + 1 + 36 + 9 + 0 + 0 + 4) / 9 = 77/9. */
	EXPECT_NEAR(g.contrast, 77.0 / 9.0, 1e-12);

	/*
	 * Homogeneity = (1/2 + 1/2 + 1/6 + 1/2 + 1/7 + 1/4 + 1 + 1 + 1/3) / 9
	 *             = (369/84) / 9 = 41/84 (MATLAB's 1/(1+|i-j|), not skimage's).
	 */
	EXPECT_NEAR(g.homogeneity, 41.0 / 84.0, 1e-12);

	/*
	 * i: 0 1 2 1 0 6 2 2 2 -> mu_i = 16/9, var_i = 54/9 - 256/81 = 230/81
	 * j: 1 2 7 0 6 3 2 2 0 -> mu_j = 23/9, var_j = 107/9 - 529/81 = 434/81
	 * E[ij] = 42/9, cov = 378/81 - 368/81 = 10/81
	 * corr = 10 / sqrt(230 * 434) = 0.0316513 (skimage agrees).
	 */
	EXPECT_NEAR(g.correlation, 10.0 / std::sqrt(230.0 * 434.0), 1e-12);
	EXPECT_NEAR(g.correlation, 0.03165127558002233, 1e-12);
}

TEST(Glcm, FlatImage)
{
	const cv::Mat flat(8, 8, CV_8UC1, cv::Scalar(100));
	const GlcmProperties g = glcmProperties(flat);
	/* All pairs at (3,3): p = 1 there. */
	EXPECT_DOUBLE_EQ(g.energy, 1.0);
	EXPECT_DOUBLE_EQ(g.contrast, 0.0);
	EXPECT_DOUBLE_EQ(g.homogeneity, 1.0);
	/* MATLAB gives NaN; we define 1 (see glcm.h). */
	EXPECT_DOUBLE_EQ(g.correlation, 1.0);
}

TEST(Glcm, RejectsWrongType)
{
	const cv::Mat colour(4, 4, CV_8UC3, cv::Scalar(1, 2, 3));
	const GlcmMatrix p = glcmMatrix(colour);
	for (const auto &row : p)
		for (double v : row)
			EXPECT_EQ(v, 0.0);
}
