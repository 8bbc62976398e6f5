/* SPDX-License-Identifier: MIT */
/* Grey-level co-occurrence matrix and graycoprops. */
#include "facewire/common/glcm.h"

#include <cmath>
#include <cstdlib>

namespace facewire::common {

GlcmMatrix glcmMatrix(const cv::Mat &grey8)
{
	GlcmMatrix p{};
	if (grey8.empty() || grey8.type() != CV_8UC1 || grey8.cols < 2)
		return p;

	/*
	 * Two interleaved count tables so that runs of equal pairs (flat
	 * regions) do not serialise on one memory location.
	 */
	std::array<std::uint32_t, 2 * kGlcmLevels * kGlcmLevels> counts{};
	constexpr int kTable = kGlcmLevels * kGlcmLevels;
	for (int y = 0; y < grey8.rows; ++y) {
		const std::uint8_t *row = grey8.ptr<std::uint8_t>(y);
		int prev = glcmLevel(row[0]);
		int x = 1;
		for (; x + 1 < grey8.cols; x += 2) {
			const int a = glcmLevel(row[x]);
			const int b = glcmLevel(row[x + 1]);
			++counts[prev * kGlcmLevels + a];
			++counts[kTable + a * kGlcmLevels + b];
			prev = b;
		}
		if (x < grey8.cols)
			++counts[prev * kGlcmLevels + glcmLevel(row[x])];
	}

	const double total = static_cast<double>(grey8.rows) * (grey8.cols - 1);
	for (int i = 0; i < kGlcmLevels; ++i)
		for (int j = 0; j < kGlcmLevels; ++j)
			p[i][j] = (counts[i * kGlcmLevels + j] +
				   counts[kTable + i * kGlcmLevels + j]) / total;
	return p;
}

GlcmProperties glcmProperties(const GlcmMatrix &p)
{
	double muI = 0.0, muJ = 0.0;
	for (int i = 0; i < kGlcmLevels; ++i)
		for (int j = 0; j < kGlcmLevels; ++j) {
			muI += i * p[i][j];
			muJ += j * p[i][j];
		}

	GlcmProperties props{ 0.0, 0.0, 0.0, 0.0 };
	double varI = 0.0, varJ = 0.0, cov = 0.0;
	for (int i = 0; i < kGlcmLevels; ++i)
		for (int j = 0; j < kGlcmLevels; ++j) {
			const double v = p[i][j];
			const int d = std::abs(i - j);
			props.energy += v * v;
			props.contrast += d * d * v;
			props.homogeneity += v / (1.0 + d);
			varI += (i - muI) * (i - muI) * v;
			varJ += (j - muJ) * (j - muJ) * v;
			cov += (i - muI) * (j - muJ) * v;
		}

	/* Zero spread: see the header. The threshold is far below one pair's weight. */
	if (varI < 1e-15 || varJ < 1e-15)
		props.correlation = 1.0;
	else
		props.correlation = cov / std::sqrt(varI * varJ);
	return props;
}

GlcmProperties glcmProperties(const cv::Mat &grey8)
{
	return glcmProperties(glcmMatrix(grey8));
}

} /* namespace facewire::common */
