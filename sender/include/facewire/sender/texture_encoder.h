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
#include "facewire/protocol/messages.h"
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
 * With a progressive texture (docs/protocol.md 11.16) the whole texture may
 * take longer, because a coarse layer of textureBudget(maxKbps) shows first:
 * up to 16 s of half the link, but no more than kProgressiveTextureBytes
 * (AVIF at 4 KB is within 0.03 dB of the q85 JPEG's reconstruction,
 * docs/texture-coding.md) unless textureBudget alone allows more.
 */
inline constexpr std::size_t kProgressiveTextureBytes = 4000;
std::size_t progressiveTextureBudget(double maxKbps);

/*
 * The most a progressive texture's coarse layer may take when nothing fits
 * what 2 s of half the link carry (LayeredTextureConfig::coarseBytesMost):
 * at 2 kbit/s those 2 s make 250 B, which neither AVIF (286 B of container)
 * nor WebP reaches on most heads, and the texture went as one layer, its
 * first picture after 28-32 s. 0 when unlimited.
 */
inline constexpr std::size_t kCoarseLayerLeastBytes = 400;
std::size_t coarseLayerMost(double maxKbps);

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
 * PSNR over the score region and the best is kept. If nothing fits down to
 * a quarter, 3/16 and 1/8 of the size are tried; if nothing fits at all, a
 * quarter of the size at the lowest quality, whatever it weighs. Same
 * aspect ratio always. An encoder failure (none in this build) falls back
 * to the next format: AVIF, WebP, JPEG.
 */
TextureImage encodeTexture(const cv::Mat &bgr, const TextureEncoderConfig &config);

/* ---- Progressive and cropped (docs/protocol.md 11.16): SESSION v2's texture layers ---- */

struct LayeredTextureConfig {
	/* Format, quality and the score region (in frame coordinates); budgetBytes is all layers together. */
	TextureEncoderConfig texture;
	/*
	 * Layer 0's budget: a coarse picture a thin link delivers in a second or
	 * two, shown until the whole texture is in. One layer when 0, when the
	 * whole budget is under three times it (the whole arrives soon enough),
	 * or when the finest comes out no larger than it.
	 */
	std::size_t coarseBytes = 0;
	/*
	 * When nothing usable fits coarseBytes, the coarse layer is tried once
	 * more within this (if larger); the whole then passes budgetBytes by at
	 * most the difference. 0: no second try.
	 */
	std::size_t coarseBytesMost = 0;
	/* The part of the frame the texture covers; unset (or empty) = the whole frame. */
	std::optional<cv::Rect> crop;
	/*
	 * The coarse layer is also tried as WebP when the finest is AVIF, and
	 * the better of the two by PSNR over the score region is kept: at a few
	 * hundred bytes AVIF's 286-byte container is most of the file.
	 */
	bool coarseWebpToo = true;
};

struct LayeredTexture {
	common::ImageCodec codec = common::ImageCodec::Jpeg;
	/* The layers before the last (SESSION's coarseCodec): `codec` or WebP. */
	common::ImageCodec coarseCodec = common::ImageCodec::Jpeg;
	/* Coarse first; the last is the finest, a whole file of `codec`; the others of `coarseCodec`. */
	std::vector<TextureImage> layers;
	/* The frame rectangle the layers cover (the whole frame when not cropped). */
	cv::Rect crop;
	bool cropped = false;

	/* All layers, one after the other: the texture's bytes on the wire. */
	std::vector<uint8_t> bytes() const;
	/* SESSION v2's crop, layer count, layer ends and CRCs for these bytes. */
	void describe(protocol::SessionParams &params) const;
};

/*
 * The texture as up to two layers over `crop`: the finest within
 * budgetBytes - coarseBytes, then layer 0 within coarseBytes in the format
 * the finest came out in (or WebP, if that looks better).
 */
LayeredTexture encodeLayeredTexture(const cv::Mat &bgr, const LayeredTextureConfig &config);

/* The face's landmark box grown by `margin` of its size on each side, within the frame; empty for margin < 0. */
cv::Rect textureCrop(const cv::Rect2f &landmarkBox, cv::Size frame, double margin);

} /* namespace facewire::sender */
