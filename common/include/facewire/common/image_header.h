/* SPDX-License-Identifier: MIT */
/* peekImageHeader: an image's codec and declared size from its bytes, before any decoder sees them. */
#pragma once

#include <cstdint>
#include <span>

#include "facewire/common/result.h"

namespace facewire::common {

/* The values are the wire's textureCodec (docs/protocol.md section 3). */
enum class ImageCodec : uint8_t { Jpeg = 1, Png, WebP, Avif };

/* One class per kind of bad input; none of them may be handed to a decoder. */
enum class ImageHeaderError : uint8_t {
	Truncated = 1,	/* the bytes end before the header, or before the container's declared end */
	UnknownFormat,	/* no JPEG, PNG, WebP or AVIF signature */
	Malformed,	/* a signature, but a length, marker, chunk or field that breaks the format */
	ZeroSize,	/* the header declares a width or height of 0 (e.g. JPEG's DNL form) */
};

struct ImageHeader {
	ImageCodec codec = ImageCodec::Jpeg;
	uint32_t width = 0;
	uint32_t height = 0;

	/* 64-bit, so a 60000x60000 bomb compares honestly against a pixel budget. */
	uint64_t pixels() const { return static_cast<uint64_t>(width) * height; }
	bool operator==(const ImageHeader &) const = default;
};

/*
 * An image bomb is a few kilobytes that declare a huge size: a decoder would
 * allocate for the declared size before it finds the data missing. The
 * caller checks the size from here against its budget, and only then
 * decodes. Nothing is decoded or allocated here; every length is checked
 * against what remains before it is used; no exceptions.
 *
 * The size is the header's:
 *   JPEG  the first SOFn (C0..CF except DHT C4, JPG C8, DAC CC), reached by
 *         skipping the segments before it by their lengths;
 *   PNG   the IHDR chunk, which must come first after the signature;
 *   WebP  RIFF/WEBP with a first chunk "VP8 " (lossy keyframe header),
 *         "VP8L" (lossless) or "VP8X" (the canvas; a still image's VP8/VP8L
 *         frame must match it, since decoders size by the frame);
 *   AVIF  an ISOBMFF file whose ftyp names the brand 'avif' (a still
 *         image): the ispe property the meta box's ipma associates with
 *         the primary item (pitm). An ispe of any other item larger than
 *         it (tile, alpha, thumbnail) is Malformed: a bigger hidden picture.
 * Then the rest of the container is walked by its lengths (never decoded)
 * to its end, so a cut-off image is Truncated rather than a size:
 *   JPEG  segments and entropy-coded scans to EOI (at least one SOS);
 *   PNG   chunks to IEND (at least one IDAT);
 *   WebP  the RIFF size must fit in the bytes, its chunks inside it;
 *   AVIF  top-level boxes by their sizes to the end of the first mdat after
 *         meta; every box inside meta within its parent.
 * Bytes after the container's end (after EOI, IEND, the RIFF size or mdat) are
 * ignored, as decoders do.
 */
Result<ImageHeader, ImageHeaderError> peekImageHeader(std::span<const uint8_t> bytes);

const char *toString(ImageHeaderError error);
const char *toString(ImageCodec codec);

} /* namespace facewire::common */
