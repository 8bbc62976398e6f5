/* SPDX-License-Identifier: MIT */
/* encodeTexture: JPEG quality and size ladder against a byte budget. */
#include "facewire/sender/texture_encoder.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace facewire::sender {

namespace {

/*
 * Sizes tried, largest first. At a fixed byte count a larger picture at a
 * modest quality maps better than a smaller sharp one, down to about
 * quality 30 where JPEG's blocks start to cost more than the scaling
 * (talk_d3's first frame at 3000 bytes: 192 px at q30, 33.2 dB after
 * scaling back up; 160 px at q40, 33.1; 128 px at q60, 33.0).
 */
constexpr double kScales[] = { 1.0, 0.75, 0.625, 0.5, 0.4375, 0.375, 0.3125, 0.25 };
constexpr int kLowestGoodQuality = 30;
/* When nothing fits at kLowestGoodQuality: the smallest size at this quality, whatever it weighs. */
constexpr int kLastResortQuality = 10;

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
	const int floor = std::min(quality, kLowestGoodQuality);
	for (double scale : kScales) {
		EncodedTexture low = encodeAt(bgr, scale, floor);
		if (low.jpeg.size() > budgetBytes)
			continue;
		/* The largest size that fits at a good quality: now the best quality at that size. */
		int lo = floor, hi = scale == 1.0 ? quality - 1 : quality;
		EncodedTexture best = std::move(low);
		while (lo < hi) {
			const int mid = (lo + hi + 1) / 2;
			EncodedTexture e = encodeAt(bgr, scale, mid);
			if (e.jpeg.size() <= budgetBytes) {
				best = std::move(e);
				lo = mid;
			} else {
				hi = mid - 1;
			}
		}
		return best;
	}
	return encodeAt(bgr, kScales[std::size(kScales) - 1], std::min(quality, kLastResortQuality));
}

} /* namespace facewire::sender */
