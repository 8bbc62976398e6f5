/* SPDX-License-Identifier: MIT */
/* Image quality metrics: the paper's MSE1/4/9 and GLCM differences, PSNR and SSIM. */
#pragma once

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "facewire/common/glcm.h"

namespace facewire::common {

/*
 * Every function here takes 8-bit images, BGR (OpenCV order) when they have
 * three channels. Mismatched sizes or types are a caller bug; they give NaN
 * (or an empty Mat), never an exception, so one bad frame cannot stop a run.
 */

/*
 * Grey as MATLAB's rgb2gray on uint8: 0.298936021293775 R + 0.587043074451121 G
 * + 0.114020904255103 B (the first row of inv(NTSC matrix); the documented
 * 0.2989/0.5870/0.1140 are these rounded), computed in double in that order and
 * rounded half away from zero, as imlincomb does. 8UC1 input is returned as is
 * (shallow copy).
 */
cv::Mat toGrey(const cv::Mat &bgr);

/*
 * BT.601 limited-range luma, Y = 16 + (65.481 R + 128.553 G + 24.966 B) / 255,
 * rounded half up, in exact integer arithmetic. This is the formula ffmpeg
 * applies when it converts bgr24 to yuv420p; swscale's own fixed-point path
 * can differ from it by 1 on some pixels. 8UC1 input is returned as is.
 */
cv::Mat toLuma(const cv::Mat &bgr);

/* MSE1: mean of (a - b)^2 over every pixel and channel. */
double mse(const cv::Mat &a, const cv::Mat &b);

/*
 * MSE over the means of non-overlapping block x block tiles (per channel),
 * the reading of the paper's MSE4 (block 2) and MSE9 (block 3) that fits its
 * MSE4 < MSE1. Tiles that would cross the right or bottom edge are dropped.
 * block 1 is MSE1. NaN if no whole tile fits.
 */
double mseBlockMeans(const cv::Mat &a, const cv::Mat &b, int block);

/* 10 log10(peak^2 / mse), capped at 100 dB (mse == 0 would be infinite). */
double psnrFromMse(double mse, double peak = 255.0);

/* PSNR over all channels of two 8-bit images. */
double psnr(const cv::Mat &a, const cv::Mat &b);

/*
 * Mean SSIM as Wang et al. 2004 (their ssim_index.m): 11x11 Gaussian window,
 * sigma 1.5, K1 = 0.01, K2 = 0.03, L = 255, population (biased) variances, and
 * the map taken only where the window fits inside the image ("valid"), which
 * is also what scikit-image's structural_similarity(gaussian_weights=True)
 * averages. Callers pass luma; a 3-channel input gives the mean over channels.
 * NaN if the image is smaller than the window.
 */
double ssim(const cv::Mat &a, const cv::Mat &b);

inline constexpr int kSsimWindow = 11;

struct FrameMetrics {
	double mse1, mse4, mse9; /* on toGrey */
	double dEnergy, dCorrelation, dContrast, dHomogeneity; /* |F(G) - F(G')| */
	double psnrDb; /* RGB, whole frame */
	double psnrYDb; /* luma, whole frame */
	double psnrFaceDb; /* RGB, inside faceBox clipped to the frame; NaN if that is empty */
	double psnrFaceYDb; /* luma, inside faceBox; NaN if empty */
	double ssim; /* on luma, whole frame */
};

/*
 * The planes compareFrames derives from the input frame. One input frame is
 * usually scored against several outputs (interp, no-interp, codecs): make
 * this once per input frame and pass it to the overload below.
 */
struct ReferenceFrame {
	cv::Mat bgr; /* 8UC3, shared with the caller's Mat */
	cv::Mat grey; /* toGrey(bgr) */
	cv::Mat luma; /* toLuma(bgr) */
	GlcmProperties glcm; /* glcmProperties(grey) */
};

ReferenceFrame makeReferenceFrame(const cv::Mat &bgr);

/*
 * input and output BGR 8UC3 of one size; faceBox: the landmark box enlarged
 * by 10% (the caller computes it). Every field NaN if the frames do not match.
 */
FrameMetrics compareFrames(const cv::Mat &input, const cv::Mat &output, const cv::Rect &faceBox);
FrameMetrics compareFrames(const ReferenceFrame &input, const cv::Mat &output, const cv::Rect &faceBox);

} /* namespace facewire::common */
