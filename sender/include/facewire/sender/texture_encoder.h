/* SPDX-License-Identifier: MIT */
/* The base texture as AVIF, WebP or JPEG, the best picture within a byte budget on thin links. */
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "facewire/common/image_codec.h"
#include "facewire/protocol/wire_format.h"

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

/* ---- Any format (issue 9, item 4): the sender daemon's --texture-format ---- */

enum class TextureFormat : uint8_t {
	Auto,	/* AVIF when this build's libavif can encode it, else WebP, else JPEG */
	Avif,
	Webp,
	Jpeg,
};

/* "auto", "avif", "webp", "jpeg" (the flag's values); nothing for anything else. */
std::optional<TextureFormat> parseTextureFormat(std::string_view name);
const char *toString(TextureFormat format);

/* The codec `format` stands for in this build (Auto resolved). */
common::ImageCodec resolveTextureFormat(TextureFormat format);

/* SESSION's textureCodec for a texture of this codec (the numbers are the same). */
protocol::TextureCodec wireCodec(common::ImageCodec codec);

struct TextureEncoderConfig {
	TextureFormat format = TextureFormat::Auto;
	/* The best quality wanted, 0..100 (common::ImageEncodeOptions: AVIF maps it to the quantizer). */
	int quality = 85;
	/* Bytes the texture may take; 0 = no budget (the frame at `quality`). */
	std::size_t budgetBytes = 0;
	/*
	 * Where "best" is judged: PSNR of the decoded texture, scaled back up to
	 * the frame as a receiver does (bicubic), over this rectangle (the face
	 * box with some margin); the whole frame when unset.
	 */
	std::optional<cv::Rect> scoreRegion;
	common::AvifEncoder avifEncoder = common::AvifEncoder::Aom;
	/* The final picture's speed. aom 6: within 0.1-0.4 dB of speed 4 at a fifth of its time (docs/texture-coding.md). */
	int avifSpeed = 6;
	/*
	 * The search's speed: sizes and qualities are compared at this speed
	 * (aom 10 took 17-23 ms where 6 took 153-204 on the astronaut), then the winner is encoded once more at
	 * avifSpeed (lowering the quality if that no longer fits). -1: search at
	 * avifSpeed.
	 */
	int avifSearchSpeed = 10;
};

struct TextureImage {
	common::ImageCodec codec = common::ImageCodec::Jpeg;
	std::vector<uint8_t> bytes;
	int quality = 0;
	cv::Size size;	/* may be smaller than the frame: receivers scale it up */
	double psnr = 0; /* dB over the score region after scaling back up; 0 when no search ran */
	int encodes = 0; /* how many encodes the search took (for logs and the benchmark) */
};

/*
 * The frame in `config.format` at `config.quality` when that fits the
 * budget (or there is none). Else, for each size of a fixed ladder (the
 * whole frame down to a quarter, largest first), the best quality that fits
 * (binary search down to the format's floor); from the first size that fits
 * at the floor, that size and the next two smaller ones are compared by
 * PSNR over the score region and the best is kept. If nothing fits, a
 * quarter of the size at the lowest quality, whatever it weighs. Same
 * aspect ratio always. An encoder failure (none in this build) falls back
 * to the next format: AVIF, WebP, JPEG.
 */
TextureImage encodeTexture(const cv::Mat &bgr, const TextureEncoderConfig &config);

} /* namespace facewire::sender */
