/* SPDX-License-Identifier: MIT */
/* The rate sweep's further measures: GMSD, BRISQUE, landmark agreement in % of the IOD. */
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "facewire/common/landmarks.h"
#include "facewire/common/result.h"

namespace cv::quality {
class QualityBRISQUE;
}

namespace facewire::common {

/*
 * Gradient Magnitude Similarity Deviation, Xue, Zhang, Mou and Bovik 2014,
 * as their reference GMSD.m: both images 2x2 average-filtered and downsampled
 * by 2 (conv2 'same', then every second pixel: the means of non-overlapping
 * 2x2 blocks, zero padding past an odd edge), Prewitt gradients
 * [1 0 -1; 1 0 -1; 1 0 -1] / 3 and its transpose with zero padding (conv2
 * 'same'), gradient magnitudes m_r, m_d, the map
 * (2 m_r m_d + c) / (m_r^2 + m_d^2 + c) with c = 170 (for 0..255 data), and
 * GMSD = the standard deviation of that map (std2, N - 1). 0 for identical
 * images, larger is worse (about 0..0.35 in practice).
 *
 * Our own code, in double. cv::quality::QualityGMSD (4.6) does the same
 * steps (blur 2x2 with zero border, INTER_NEAREST by 1/2, Prewitt conv2
 * 'same' with zeros, c = 170) but in float and with the population std
 * (N, not N - 1); the unit test checks that the two agree to within that.
 * Ours also lets one reference's gradients be reused (GmsdReference).
 *
 * Inputs: 8UC1 (callers pass luma, as for PSNR-Y and SSIM-Y) or BGR 8UC3,
 * which is converted with toLuma. NaN if the shapes differ or either image
 * is smaller than 4x4.
 */
double gmsd(const cv::Mat &reference, const cv::Mat &distorted);

/* The reference side of gmsd(), computed once per input frame. */
struct GmsdReference {
	cv::Mat magnitude; /* 64F gradient magnitude of the downsampled image; empty if too small */
};
GmsdReference makeGmsdReference(const cv::Mat &reference);
double gmsd(const GmsdReference &reference, const cv::Mat &distorted);

inline constexpr double kGmsdC = 170.0;

/* Where Debian's opencv-data installs the BRISQUE model trained on LIVE. */
inline constexpr const char *kBrisqueModelPath = "/usr/share/opencv4/quality/brisque_model_live.yml";
inline constexpr const char *kBrisqueRangePath = "/usr/share/opencv4/quality/brisque_range_live.yml";

/*
 * BRISQUE (Mittal, Moorthy and Bovik 2012), no reference: OpenCV's
 * cv::quality::QualityBRISQUE with the LIVE model, loaded once. Scores run
 * from about 0 (natural, undistorted) to 100 (badly distorted); lower is
 * better. Not thread-safe: one scorer per thread.
 */
class BrisqueScorer
{
public:
	/* Errors: model or range file missing or unreadable. */
	static Result<std::unique_ptr<BrisqueScorer>, std::string>
	create(const std::string &modelPath = kBrisqueModelPath, const std::string &rangePath = kBrisqueRangePath);

	~BrisqueScorer();
	BrisqueScorer(const BrisqueScorer &) = delete;
	BrisqueScorer &operator=(const BrisqueScorer &) = delete;

	/* 8UC3 BGR or 8UC1; NaN for an empty image or one OpenCV refuses. */
	double score(const cv::Mat &image);

private:
	explicit BrisqueScorer(cv::Ptr<cv::quality::QualityBRISQUE> model);
	cv::Ptr<cv::quality::QualityBRISQUE> model_;
};

/*
 * Mean distance between points [first, last] of `reference` and `measured`,
 * in percent of interOcularDistance(reference). NaN if that distance is
 * below 1 px. Pixels as in landmarks.h.
 */
double pointErrorIod(const FeatureVector &reference, const FeatureVector &measured, std::size_t first,
		     std::size_t last);

/* The 68 dlib landmarks (0..67) and the two iris centres (68, 69). */
double landmarkErrorIod(const FeatureVector &reference, const FeatureVector &measured);
double irisErrorIod(const FeatureVector &reference, const FeatureVector &measured);

/*
 * The p-th percentile (0..100) of v, linear between closest ranks (numpy's
 * default); NaN values are dropped first; NaN if nothing is left.
 */
double percentile(std::vector<double> v, double p);

} /* namespace facewire::common */
