/* SPDX-License-Identifier: MIT */
/* GMSD (Xue et al. 2014), BRISQUE through OpenCV's quality module, landmark errors in % of the IOD. */
#include "facewire/common/quality_measures.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/quality/qualitybrisque.hpp>

#include "facewire/common/image_metrics.h"

namespace facewire::common {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/* Below this the 2x downsampled image has no interior for the 3x3 Prewitt kernel. */
constexpr int kGmsdMinSide = 4;

cv::Mat lumaOf(const cv::Mat &img)
{
	if (img.empty() || img.depth() != CV_8U)
		return {};
	if (img.channels() == 1)
		return img;
	if (img.channels() == 3)
		return toLuma(img);
	return {};
}

/* GMSD.m: conv2(Y, ones(2)/4, 'same'), Y(1:2:end, 1:2:end), Prewitt, magnitude. */
cv::Mat gradientMagnitude(const cv::Mat &luma)
{
	const int w = (luma.cols + 1) / 2, h = (luma.rows + 1) / 2;
	cv::Mat down(h, w, CV_64F);
	for (int y = 0; y < h; ++y) {
		const int y0 = 2 * y, y1 = std::min(2 * y + 1, luma.rows);
		for (int x = 0; x < w; ++x) {
			const int x0 = 2 * x;
			double s = 0;
			for (int yy = y0; yy <= y1 && yy < luma.rows; ++yy)
				for (int xx = x0; xx <= x0 + 1 && xx < luma.cols; ++xx)
					s += luma.at<std::uint8_t>(yy, xx);
			down.at<double>(y, x) = s / 4.0; /* zeros past an odd edge, as conv2 */
		}
	}
	/* Correlation with the Prewitt kernel; conv2 flips it, which only changes the sign. */
	const cv::Matx33d px(1. / 3, 0, -1. / 3, 1. / 3, 0, -1. / 3, 1. / 3, 0, -1. / 3);
	const cv::Matx33d py = px.t();
	cv::Mat gx, gy, mag;
	cv::filter2D(down, gx, CV_64F, px, cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
	cv::filter2D(down, gy, CV_64F, py, cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
	cv::magnitude(gx, gy, mag);
	return mag;
}

} /* namespace */

GmsdReference makeGmsdReference(const cv::Mat &reference)
{
	const cv::Mat luma = lumaOf(reference);
	if (luma.empty() || luma.cols < kGmsdMinSide || luma.rows < kGmsdMinSide)
		return {};
	return { gradientMagnitude(luma) };
}

double gmsd(const GmsdReference &reference, const cv::Mat &distorted)
{
	const cv::Mat luma = lumaOf(distorted);
	if (reference.magnitude.empty() || luma.empty() || (luma.cols + 1) / 2 != reference.magnitude.cols ||
	    (luma.rows + 1) / 2 != reference.magnitude.rows)
		return kNaN;
	const cv::Mat &mr = reference.magnitude;
	const cv::Mat md = gradientMagnitude(luma);
	double sum = 0, sq = 0;
	const double n = static_cast<double>(mr.total());
	for (int y = 0; y < mr.rows; ++y) {
		const double *a = mr.ptr<double>(y), *b = md.ptr<double>(y);
		for (int x = 0; x < mr.cols; ++x) {
			const double q = (2 * a[x] * b[x] + kGmsdC) / (a[x] * a[x] + b[x] * b[x] + kGmsdC);
			sum += q;
			sq += q * q;
		}
	}
	const double mean = sum / n;
	return std::sqrt(std::max(0.0, (sq - n * mean * mean) / (n - 1)));
}

double gmsd(const cv::Mat &reference, const cv::Mat &distorted)
{
	const cv::Mat a = lumaOf(reference), b = lumaOf(distorted);
	if (a.empty() || b.empty() || a.size() != b.size())
		return kNaN;
	return gmsd(makeGmsdReference(a), b);
}

Result<std::unique_ptr<BrisqueScorer>, std::string> BrisqueScorer::create(const std::string &modelPath,
									 const std::string &rangePath)
{
	for (const std::string &p : { modelPath, rangePath }) {
		std::error_code ec;
		if (!std::filesystem::is_regular_file(p, ec))
			return unexpected("BRISQUE: no file " + p + " (Debian package opencv-data)");
	}
	try {
		auto model = cv::quality::QualityBRISQUE::create(modelPath, rangePath);
		if (!model)
			return unexpected("BRISQUE: cannot load " + modelPath);
		return std::unique_ptr<BrisqueScorer>(new BrisqueScorer(model));
	} catch (const cv::Exception &e) {
		return unexpected("BRISQUE: " + modelPath + ": " + e.what());
	}
}

BrisqueScorer::BrisqueScorer(cv::Ptr<cv::quality::QualityBRISQUE> model) : model_(std::move(model)) {}

BrisqueScorer::~BrisqueScorer() = default;

double BrisqueScorer::score(const cv::Mat &image)
{
	if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
		return kNaN;
	try {
		return model_->compute(image)[0];
	} catch (const cv::Exception &) {
		return kNaN;
	}
}

double pointErrorIod(const FeatureVector &reference, const FeatureVector &measured, std::size_t first,
		     std::size_t last)
{
	const double iod = interOcularDistance(reference);
	if (!(iod >= 1.0) || first > last || last >= kFeaturePointCount)
		return kNaN;
	double sum = 0;
	for (std::size_t i = first; i <= last; ++i)
		sum += std::hypot(static_cast<double>(reference[i].x) - measured[i].x,
				  static_cast<double>(reference[i].y) - measured[i].y);
	return 100.0 * sum / static_cast<double>(last - first + 1) / iod;
}

double landmarkErrorIod(const FeatureVector &reference, const FeatureVector &measured)
{
	return pointErrorIod(reference, measured, 0, kDlibPointCount - 1);
}

double irisErrorIod(const FeatureVector &reference, const FeatureVector &measured)
{
	return pointErrorIod(reference, measured, kIrisLeft, kIrisRight);
}

double percentile(std::vector<double> v, double p)
{
	v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
	if (v.empty())
		return kNaN;
	std::sort(v.begin(), v.end());
	const double rank = std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(v.size() - 1);
	const std::size_t lo = static_cast<std::size_t>(std::floor(rank));
	const std::size_t hi = std::min(lo + 1, v.size() - 1);
	return v[lo] + (rank - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

} /* namespace facewire::common */
