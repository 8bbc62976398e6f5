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
 * The frame at `quality` when that fits budgetBytes (0 = no budget). Else
 * the largest of a fixed set of sizes (the whole frame down to a quarter)
 * that fits at quality 30, at the best quality that still fits (binary
 * search, at most `quality`); if nothing fits, a quarter of the size at
 * quality 10, whatever it weighs. Same aspect ratio always: receivers scale
 * it up.
 */
EncodedTexture encodeTexture(const cv::Mat &bgr, int quality, std::size_t budgetBytes);

} /* namespace facewire::sender */
