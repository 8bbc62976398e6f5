/* SPDX-License-Identifier: MIT */
/* The base texture's image codecs: AVIF (libavif), WebP (libwebp), JPEG and PNG (OpenCV); decoding checks limits first. */
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "facewire/common/image_header.h"
#include "facewire/common/result.h"

namespace facewire::common {

/* ---- Decoding ---- */

/*
 * What a decoder may be asked to produce. Checked against the image header
 * before any decoder runs, handed to the decoder as its own limits where it
 * has them (libavif), and checked again against what came out.
 */
struct ImageLimits {
	uint32_t maxWidth = 3840;
	uint32_t maxHeight = 2160;
	uint64_t maxPixels = 3840ull * 2160; /* 8.3 Mpx, the receiver's default --max-pixels */
};

enum class TextureDecodeError : uint8_t {
	BadHeader = 1,	/* peekImageHeader refused the bytes: truncated, unknown or malformed */
	OverLimits,	/* the header declares a picture beyond the limits; nothing was decoded */
	DecodeFailed,	/* the decoder refused the data behind a valid header */
	SizeMismatch,	/* the decoder produced another size than the header declared */
	Unavailable,	/* AVIF without dav1d in this build's libavif (the only decoder it limits) */
};

struct DecodedImage {
	cv::Mat bgr;	/* CV_8UC3 */
	ImageHeader header;
};

/*
 * Any of JPEG, PNG, WebP (still) and AVIF (still; dav1d, the one AV1 decoder
 * libavif gives the pixel limit to, so that AV1 data larger than its ispe
 * is refused too)
 * to BGR. peekImageHeader and the limits come first: a picture over them
 * is refused before a byte is allocated for it; the output is allocated
 * here, at the header's size, and the decoders write into it (WebP, AVIF)
 * or must produce exactly it (JPEG, PNG through cv::imdecode). Alpha is
 * dropped. No exceptions.
 */
Result<DecodedImage, TextureDecodeError> decodeImage(std::span<const uint8_t> bytes, const ImageLimits &limits);

/* ---- Encoding ---- */

/* libavif's AV1 encoders (Debian's libavif 0.11 links all three). */
enum class AvifEncoder : uint8_t { Aom, Svt, Rav1e };

struct ImageEncodeOptions {
	ImageCodec codec = ImageCodec::Jpeg;
	/*
	 * 0..100, higher is better, for every codec: JPEG and WebP take it as
	 * their quality; AVIF maps it to the AV1 quantizer
	 * round((100 - quality) * 63 / 100), so 100 is quantizer 0 (lossless
	 * only at 4:4:4, which is not used) and 0 is 63.
	 */
	int quality = 85;
	/* AVIF: which encoder, and its speed (aom 0..10, SVT 0..13, rav1e 0..10; higher is faster). */
	AvifEncoder avifEncoder = AvifEncoder::Aom;
	int avifSpeed = 6;
	/* WebP: libwebp's method 0..6 (6: smallest files, slowest). */
	int webpMethod = 6;
};

enum class ImageEncodeError : uint8_t {
	Unavailable = 1,	/* this build's libavif lacks the encoder asked for, or the codec is not encodable */
	BadInput,		/* not a non-empty CV_8UC3 picture, or options out of range */
	EncoderFailed,		/* the library reported an error */
};

Result<std::vector<uint8_t>, ImageEncodeError> encodeImage(const cv::Mat &bgr, const ImageEncodeOptions &options);

/* Whether this build can encode with that AVIF encoder / decode AVIF (dav1d) (libavif's codec table). */
bool avifEncoderAvailable(AvifEncoder encoder);
bool avifDecoderAvailable();

/* "libavif 0.11.1 (dav1d [dec]:1.0.0, ...), libwebp 1.2.4": for logs and the benchmark's context. */
std::string imageCodecVersions();

const char *toString(TextureDecodeError error);
const char *toString(ImageEncodeError error);
const char *toString(AvifEncoder encoder);

} /* namespace facewire::common */
