/* SPDX-License-Identifier: MIT */
/* Test fixtures shared by the receiver's tests: a real face's landmarks and a busy texture. */
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/landmarks.h"

namespace facewire::test {

using common::FeatureVector;
using common::Point;

/* dlib 68 points of talk_d0.mp4 frame 0 (512x512), irises at the eye centres. */
inline FeatureVector clipFace()
{
	static const int kPts[68][2] = {
		{ 140, 255 }, { 141, 286 }, { 146, 317 }, { 152, 347 }, { 163, 374 }, { 180, 398 },
		{ 201, 419 }, { 226, 435 }, { 254, 439 }, { 283, 435 }, { 308, 420 }, { 330, 400 },
		{ 348, 376 }, { 360, 347 }, { 366, 316 }, { 371, 285 }, { 374, 254 }, { 166, 223 },
		{ 180, 211 }, { 198, 209 }, { 216, 212 }, { 233, 220 }, { 278, 220 }, { 296, 212 },
		{ 313, 210 }, { 331, 212 }, { 345, 224 }, { 255, 249 }, { 254, 270 }, { 253, 290 },
		{ 252, 310 }, { 233, 327 }, { 243, 331 }, { 253, 334 }, { 264, 330 }, { 275, 327 },
		{ 191, 251 }, { 202, 244 }, { 216, 245 }, { 227, 255 }, { 214, 257 }, { 201, 256 },
		{ 286, 255 }, { 296, 245 }, { 309, 245 }, { 320, 252 }, { 310, 257 }, { 297, 257 },
		{ 219, 373 }, { 231, 363 }, { 244, 358 }, { 255, 360 }, { 264, 357 }, { 279, 363 },
		{ 292, 372 }, { 280, 383 }, { 266, 389 }, { 255, 390 }, { 244, 389 }, { 231, 384 },
		{ 225, 373 }, { 244, 372 }, { 255, 372 }, { 265, 371 }, { 286, 372 }, { 265, 372 },
		{ 255, 373 }, { 245, 372 },
	};
	FeatureVector fv;
	for (int i = 0; i < 68; ++i)
		fv[i] = Point(kPts[i][0], kPts[i][1]);
	fv[common::kIrisLeft] = common::eyeCentre(fv, true);
	fv[common::kIrisRight] = common::eyeCentre(fv, false);
	return fv;
}

/* Smooth but busy texture: random blocks blurred, plus gradients. */
inline cv::Mat syntheticTexture(cv::Size size)
{
	cv::Mat small(size.height / 16, size.width / 16, CV_8UC3);
	cv::RNG rng(5);
	rng.fill(small, cv::RNG::UNIFORM, 0, 255);
	cv::Mat tex;
	cv::resize(small, tex, size, 0, 0, cv::INTER_CUBIC);
	cv::GaussianBlur(tex, tex, { 0, 0 }, 2.0);
	for (int y = 0; y < size.height; ++y) {
		for (int x = 0; x < size.width; ++x) {
			cv::Vec3b &p = tex.at<cv::Vec3b>(y, x);
			p[0] = cv::saturate_cast<uchar>(p[0] / 2 + x / 4);
			p[1] = cv::saturate_cast<uchar>(p[1] / 2 + y / 4);
		}
	}
	return tex;
}

} /* namespace facewire::test */
