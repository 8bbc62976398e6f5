/* SPDX-License-Identifier: MIT */
/* Dense displacement fields interpolated from sparse points by Gaussian radial basis functions. */
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace facewire::tools {

/*
 * Returns a CV_32FC2 field of `size` whose value at each pixel interpolates
 * `values` given at `centres` (pixel coordinates, facewire's convention):
 * f(x) = sum_i w_i exp(-|x - c_i|^2 / 2 sigma^2), with the weights solved so
 * that f(c_i) = values[i] up to the ridge `lambda` (which keeps nearly
 * coincident centres from blowing the weights up). The field falls to zero a
 * few sigma away from every centre, so the rest of the image stays put.
 *
 * The Gaussian is separable, so the field is two matrix products instead of
 * one exp() per pixel and centre; it is evaluated every `step` pixels and
 * upsampled bilinearly, which a field this smooth does not notice.
 */
cv::Mat rbfDisplacementField(const std::vector<cv::Point2f> &centres,
			     const std::vector<cv::Point2f> &values,
			     float sigma, float lambda, cv::Size size, int step);

} /* namespace facewire::tools */
