/* SPDX-License-Identifier: MIT */
/* The base texture as JPEG, within a byte budget on thin links. */
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace facewire::sender {

struct EncodedTexture {
	std::vector<uint8_t> jpeg;
	int quality = 0;
	cv::Size size;	/* may be smaller than the frame: receivers scale it up */
};

/*
 * The texture budget for a link of maxKbps (headers included): half of what
 * the link carries in `seconds`, the other half left to keyframes and
 * SESSION repeats; 0 (no budget) when the link is unlimited.
 */
std::size_t textureBudget(double maxKbps, double seconds = 3.0);

/*
 * The frame at `quality` when that fits budgetBytes (0 = no budget), else
 * the first of a fixed ladder that fits: lower qualities at full size down
 * to 40, then 3/4, 1/2, 3/8 and 1/4 of the size (a blurred face maps better
 * than a blocky one). The last rung is taken if nothing fits.
 */
EncodedTexture encodeTexture(const cv::Mat &bgr, int quality, std::size_t budgetBytes);

} /* namespace facewire::sender */
