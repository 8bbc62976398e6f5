/* SPDX-License-Identifier: MIT */
/* Classical iris-centre locator: darkness-weighted centroid in the eyelid polygon. */
#include "facewire/sender/iris_locator.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace facewire::sender {

namespace {

/* Eye opening (mean lid-to-lid distance) over eye width under which the eye is
 * taken as closed; open eyes are ~0.25-0.35, blinks go under 0.15. */
constexpr float kClosedOpeningRatio = 0.15f;
/* Below this eye width (pixels) there is no iris to find. */
constexpr float kMinEyeWidthPx = 6.0f;
/* The eye patch is resampled to about this width, so thresholds and radii
 * behave the same on small and large faces; never downscaled. */
constexpr float kPatchEyeWidthPx = 48.0f;
constexpr float kMaxPatchScale = 4.0f;
/* The polygon is shrunk toward its centre so that lashes and the dark
 * lid line on its edge do not pull the centroid. */
constexpr float kPolygonShrink = 0.85f;
/* Dark and bright reference levels of the eye, as percentiles of its pixels;
 * the threshold sits halfway. */
constexpr float kDarkPercentile = 0.05f;
constexpr float kBrightPercentile = 0.60f;
/* Without this much grey-level contrast in the eye there is no dark iris to see. */
constexpr int kMinContrast = 12;
/* Iris radius over eye width (an 11.7 mm iris in a ~30 mm eye): the window of
 * the mean-shift steps. */
constexpr float kIrisRadiusRatio = 0.2f;
constexpr int kMeanShiftSteps = 6;
/* Side of the seed window over the iris radius: a square of about the disc's area. */
constexpr float kSeedWindowRatio = 1.8f;
/* At least this many pixels must be in the polygon. */
constexpr int kMinMaskPixels = 20;

float dist(const common::Point &a, const common::Point &b)
{
	return std::hypot(a.x - b.x, a.y - b.y);
}

/* Weighted centroid of the masked pixels darker than thr, optionally in a kernel of radius r around c. */
bool darkCentroid(const cv::Mat &patch, const cv::Mat &mask, int thr, const cv::Point2f *c, float r,
		  cv::Point2f &out)
{
	double sw = 0, sx = 0, sy = 0;
	int y0 = 0, y1 = patch.rows, x0 = 0, x1 = patch.cols;
	if (c) {
		y0 = std::max(0, static_cast<int>(std::floor(c->y - r)));
		y1 = std::min(patch.rows, static_cast<int>(std::ceil(c->y + r)) + 1);
		x0 = std::max(0, static_cast<int>(std::floor(c->x - r)));
		x1 = std::min(patch.cols, static_cast<int>(std::ceil(c->x + r)) + 1);
	}
	const float r2 = r * r;
	for (int y = y0; y < y1; ++y) {
		const uint8_t *p = patch.ptr<uint8_t>(y);
		const uint8_t *m = mask.ptr<uint8_t>(y);
		for (int x = x0; x < x1; ++x) {
			if (!m[x] || p[x] >= thr)
				continue;
			double w = thr - p[x];
			if (c) {
				/* A kernel falling to zero at r: what lies at the window's
				 * edge (lashes, lid shadow) barely moves the centre. */
				const float dx = x - c->x, dy = y - c->y;
				const float d2 = dx * dx + dy * dy;
				if (d2 >= r2)
					continue;
				w *= 1.0f - d2 / r2;
			}
			sw += w;
			sx += w * x;
			sy += w * y;
		}
	}
	if (sw <= 0)
		return false;
	out = { static_cast<float>(sx / sw), static_cast<float>(sy / sw) };
	return true;
}

} /* namespace */

common::Point locateIris(const cv::Mat &grey, const common::FeatureVector &fv, bool leftEye, bool *found)
{
	const std::size_t first = leftEye ? common::lm::kEyeLeftFirst : common::lm::kEyeRightFirst;
	const common::Point centre = common::eyeCentre(fv, leftEye);
	if (found)
		*found = false;

	if (grey.empty() || grey.type() != CV_8UC1)
		return centre;

	std::array<common::Point, 6> eye;
	for (std::size_t i = 0; i < 6; ++i)
		eye[i] = fv[first + i];

	/* dlib's eye: 0 and 3 are the corners, 1-2 the upper lid, 5-4 the lower one. */
	const float width = dist(eye[0], eye[3]);
	const float opening = 0.5f * (dist(eye[1], eye[5]) + dist(eye[2], eye[4]));
	if (!(width >= kMinEyeWidthPx) || opening < kClosedOpeningRatio * width)
		return centre;

	float minX = eye[0].x, maxX = eye[0].x, minY = eye[0].y, maxY = eye[0].y;
	for (const auto &p : eye) {
		minX = std::min(minX, p.x);
		maxX = std::max(maxX, p.x);
		minY = std::min(minY, p.y);
		maxY = std::max(maxY, p.y);
	}
	const cv::Rect roi(cv::Point(static_cast<int>(std::floor(minX)) - 1, static_cast<int>(std::floor(minY)) - 1),
			   cv::Point(static_cast<int>(std::ceil(maxX)) + 2, static_cast<int>(std::ceil(maxY)) + 2));
	/* An eye cut by the frame border has no reliable iris. */
	if ((roi & cv::Rect(0, 0, grey.cols, grey.rows)) != roi)
		return centre;

	const float scale = std::clamp(kPatchEyeWidthPx / width, 1.0f, kMaxPatchScale);
	cv::Mat patch;
	if (scale > 1.0f)
		cv::resize(grey(roi), patch, cv::Size(), scale, scale, cv::INTER_LINEAR);
	else
		patch = grey(roi);

	/* Patch pixel q sees frame point origin + (q + 0.5) / scale - 0.5 (cv::resize's mapping). */
	const auto toPatch = [&](const common::Point &p) {
		return cv::Point2f((p.x - roi.x + 0.5f) * scale - 0.5f, (p.y - roi.y + 0.5f) * scale - 0.5f);
	};
	const auto toFrame = [&](const cv::Point2f &q) {
		return common::Point((q.x + 0.5f) / scale - 0.5f + roi.x, (q.y + 0.5f) / scale - 0.5f + roi.y);
	};

	constexpr int kShift = 4;
	const cv::Point2f pc = toPatch(centre);
	std::array<cv::Point, 6> poly;
	for (std::size_t i = 0; i < 6; ++i) {
		const cv::Point2f q = pc + (toPatch(eye[i]) - pc) * kPolygonShrink;
		poly[i] = cv::Point(cvRound(q.x * (1 << kShift)), cvRound(q.y * (1 << kShift)));
	}
	cv::Mat mask = cv::Mat::zeros(patch.size(), CV_8UC1);
	cv::fillConvexPoly(mask, poly.data(), static_cast<int>(poly.size()), cv::Scalar(255), cv::LINE_8, kShift);

	std::array<int, 256> hist{};
	int n = 0;
	for (int y = 0; y < patch.rows; ++y) {
		const uint8_t *p = patch.ptr<uint8_t>(y);
		const uint8_t *m = mask.ptr<uint8_t>(y);
		for (int x = 0; x < patch.cols; ++x) {
			if (m[x]) {
				++hist[p[x]];
				++n;
			}
		}
	}
	if (n < kMinMaskPixels)
		return centre;

	const auto percentile = [&](float f) {
		const int target = std::max(1, static_cast<int>(f * n));
		int acc = 0;
		for (int v = 0; v < 256; ++v) {
			acc += hist[v];
			if (acc >= target)
				return v;
		}
		return 255;
	};
	const int lo = percentile(kDarkPercentile);
	const int hi = percentile(kBrightPercentile);
	if (hi - lo < kMinContrast)
		return centre;
	const int thr = (lo + hi + 1) / 2;

	/* Seed: the window of the iris's size holding the most darkness. A disc
	 * beats a thin band of lashes or lid shadow there, which a plain centroid
	 * over the whole eye does not. */
	const float radius = kIrisRadiusRatio * width * scale;
	cv::Mat darkness(patch.size(), CV_32FC1, cv::Scalar(0));
	for (int y = 0; y < patch.rows; ++y) {
		const uint8_t *p = patch.ptr<uint8_t>(y);
		const uint8_t *m = mask.ptr<uint8_t>(y);
		float *d = darkness.ptr<float>(y);
		for (int x = 0; x < patch.cols; ++x)
			d[x] = m[x] && p[x] < thr ? static_cast<float>(thr - p[x]) : 0.0f;
	}
	const int side = std::max(3, static_cast<int>(std::lround(kSeedWindowRatio * radius)) | 1);
	cv::boxFilter(darkness, darkness, -1, cv::Size(side, side), cv::Point(-1, -1), false,
		      cv::BORDER_CONSTANT);
	double best = 0;
	cv::Point seed;
	cv::minMaxLoc(darkness, nullptr, &best, nullptr, &seed, mask);
	if (!(best > 0))
		return centre;
	cv::Point2f c(static_cast<float>(seed.x), static_cast<float>(seed.y));
	for (int i = 0; i < kMeanShiftSteps; ++i) {
		cv::Point2f next;
		if (!darkCentroid(patch, mask, thr, &c, radius, next))
			break;
		const bool settled = std::hypot(next.x - c.x, next.y - c.y) < 0.05f;
		c = next;
		if (settled)
			break;
	}

	const common::Point result = toFrame(c);
	std::array<cv::Point2f, 6> contour;
	std::copy(eye.begin(), eye.end(), contour.begin());
	if (cv::pointPolygonTest(cv::Mat(6, 1, CV_32FC2, contour.data()), result, false) < 0)
		return centre;

	if (found)
		*found = true;
	return result;
}

} /* namespace facewire::sender */
