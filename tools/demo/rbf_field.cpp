/* SPDX-License-Identifier: MIT */
/* Gaussian RBF fit and its separable evaluation on a pixel grid. */
#include "rbf_field.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace facewire::tools {

namespace {

/* Gaussian of each grid coordinate against each centre coordinate: rows x N. */
cv::Mat axisKernel(int count, int step, const std::vector<float> &coords, float sigma)
{
	cv::Mat k(count, static_cast<int>(coords.size()), CV_32F);
	const float inv = -0.5f / (sigma * sigma);
	/* Grid point g sits where cv::resize puts source pixel g when scaling by step. */
	const float offset = 0.5f * static_cast<float>(step - 1);
	for (int g = 0; g < count; ++g) {
		float *row = k.ptr<float>(g);
		const float x = static_cast<float>(g * step) + offset;
		for (std::size_t i = 0; i < coords.size(); ++i) {
			const float d = x - coords[i];
			row[i] = std::exp(d * d * inv);
		}
	}
	return k;
}

} /* namespace */

cv::Mat rbfDisplacementField(const std::vector<cv::Point2f> &centres,
			     const std::vector<cv::Point2f> &values,
			     float sigma, float lambda, cv::Size size, int step)
{
	const int n = static_cast<int>(std::min(centres.size(), values.size()));
	if (n == 0 || sigma <= 0.0f)
		return cv::Mat::zeros(size, CV_32FC2);
	step = std::max(step, 1);

	cv::Mat k(n, n, CV_64F), rhs(n, 2, CV_64F);
	const double inv = -0.5 / (double(sigma) * sigma);
	for (int i = 0; i < n; ++i) {
		for (int j = 0; j < n; ++j) {
			const double dx = centres[i].x - centres[j].x;
			const double dy = centres[i].y - centres[j].y;
			k.at<double>(i, j) = std::exp((dx * dx + dy * dy) * inv) + (i == j ? lambda : 0.0);
		}
		rhs.at<double>(i, 0) = values[i].x;
		rhs.at<double>(i, 1) = values[i].y;
	}
	cv::Mat w;
	/* The ridge makes K positive definite; SVD only if rounding says otherwise. */
	if (!cv::solve(k, rhs, w, cv::DECOMP_CHOLESKY))
		cv::solve(k, rhs, w, cv::DECOMP_SVD);
	w.convertTo(w, CV_32F);

	std::vector<float> cx(n), cy(n);
	for (int i = 0; i < n; ++i) {
		cx[i] = centres[i].x;
		cy[i] = centres[i].y;
	}
	const int gw = (size.width + step - 1) / step;
	const int gh = (size.height + step - 1) / step;
	const cv::Mat kx = axisKernel(gw, step, cx, sigma);
	const cv::Mat ky = axisKernel(gh, step, cy, sigma);

	/* f_c = (Ky diag(w_c)) Kx^T for each component c. */
	cv::Mat comps[2];
	for (int c = 0; c < 2; ++c) {
		cv::Mat scaled = ky.clone();
		for (int r = 0; r < gh; ++r) {
			float *row = scaled.ptr<float>(r);
			for (int i = 0; i < n; ++i)
				row[i] *= w.at<float>(i, c);
		}
		cv::gemm(scaled, kx, 1.0, cv::noArray(), 0.0, comps[c], cv::GEMM_2_T);
	}
	cv::Mat grid;
	cv::merge(comps, 2, grid);
	if (step == 1)
		return grid;
	cv::Mat full;
	cv::resize(grid, full, cv::Size(gw * step, gh * step), 0, 0, cv::INTER_LINEAR);
	return full(cv::Rect(0, 0, size.width, size.height)).clone();
}

} /* namespace facewire::tools */
