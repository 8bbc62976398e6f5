/* SPDX-License-Identifier: MIT */
/* libFuzzer target: the receiver's texture path, peekImageHeader then decodeImage under small limits (AVIF and WebP headers first). */
#include <cstddef>
#include <cstdint>
#include <span>

#include "facewire/common/image_codec.h"
#include "facewire/common/image_header.h"

/*
 * Seeds in corpus/fuzz_texture_decode/: 32x24 AVIF (aom, speed 10) and
 * WebP (VP8, VP8L, VP8X) from encodeImage and cv::imencode, so the fuzzer
 * starts inside the ISOBMFF boxes and RIFF chunks. The limits are small
 * (64x64) so that whatever the bytes declare, the decoders only ever run
 * on small pictures: a decode larger than the limits is a bug, and so is
 * one of another size than the header said.
 */
extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, std::size_t size)
{
	using namespace facewire::common;
	const std::span<const uint8_t> bytes(data, size);
	const ImageLimits limits{ 64, 64, 64 * 64 };
	const auto header = peekImageHeader(bytes);
	const auto decoded = decodeImage(bytes, limits);
	if (!header) {
		/* No header, no decoding. */
		if (decoded.ok() || decoded.error() != TextureDecodeError::BadHeader)
			__builtin_trap();
		return 0;
	}
	const bool within = header->width <= limits.maxWidth && header->height <= limits.maxHeight &&
			    header->pixels() <= limits.maxPixels;
	if (!within) {
		if (decoded.ok() || decoded.error() != TextureDecodeError::OverLimits)
			__builtin_trap();
		return 0;
	}
	if (decoded) {
		if (decoded->header != *header || decoded->bgr.type() != CV_8UC3 ||
		    static_cast<uint32_t>(decoded->bgr.cols) != header->width ||
		    static_cast<uint32_t>(decoded->bgr.rows) != header->height)
			__builtin_trap();
	}
	return 0;
}
