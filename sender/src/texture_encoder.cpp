/* SPDX-License-Identifier: MIT */
/* encodeTexture: JPEG quality and size ladder against a byte budget. */
#include "facewire/sender/texture_encoder.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace facewire::sender {

namespace {

struct Rung {
	double scale;
	int quality;
};

/* Quality first while the face stays sharp, then size; ordered by falling byte count. */
constexpr Rung kLadder[] = {
	{ 1.0, 70 }, { 1.0, 55 }, { 1.0, 40 }, { 0.75, 55 }, { 0.75, 40 }, { 0.5, 60 },
	{ 0.5, 45 }, { 0.5, 30 }, { 0.375, 40 }, { 0.25, 40 }, { 0.25, 25 },
};

EncodedTexture encodeAt(const cv::Mat &bgr, double scale, int quality)
{
	EncodedTexture t;
	cv::Mat img = bgr;
	if (scale < 1.0) {
		const cv::Size s(std::max(16, static_cast<int>(std::lround(bgr.cols * scale))),
				 std::max(16, static_cast<int>(std::lround(bgr.rows * scale))));
		cv::resize(bgr, img, s, 0, 0, cv::INTER_AREA);
	}
	cv::imencode(".jpg", img, t.jpeg, { cv::IMWRITE_JPEG_QUALITY, quality });
	t.quality = quality;
	t.size = img.size();
	return t;
}

} /* namespace */

std::size_t textureBudget(double maxKbps, double seconds)
{
	if (maxKbps <= 0)
		return 0;
	return static_cast<std::size_t>(maxKbps * 1000.0 / 8.0 * seconds * 0.5);
}

EncodedTexture encodeTexture(const cv::Mat &bgr, int quality, std::size_t budgetBytes)
{
	EncodedTexture t = encodeAt(bgr, 1.0, quality);
	if (budgetBytes == 0 || t.jpeg.size() <= budgetBytes)
		return t;
	for (const Rung &r : kLadder) {
		if (r.scale == 1.0 && r.quality >= quality)
			continue;
		t = encodeAt(bgr, r.scale, r.quality);
		if (t.jpeg.size() <= budgetBytes)
			return t;
	}
	return t;
}

} /* namespace facewire::sender */
