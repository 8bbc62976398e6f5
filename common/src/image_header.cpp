/* SPDX-License-Identifier: MIT */
/* peekImageHeader: JPEG markers, PNG chunks, WebP RIFF chunks and AVIF boxes walked by their lengths, nothing decoded. */
#include "facewire/common/image_header.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <optional>
#include <string_view>
#include <vector>

/* No OpenCV here: the fuzz build compiles this file alone. */

namespace facewire::common {

namespace {

using Bytes = std::span<const uint8_t>;
using Peek = Result<ImageHeader, ImageHeaderError>;

Unexpected<ImageHeaderError> fail(ImageHeaderError e)
{
	return unexpected(e);
}

/* n bytes from `at` lie inside b; written so that at + n cannot overflow. */
bool has(Bytes b, std::size_t at, std::size_t n)
{
	return at <= b.size() && n <= b.size() - at;
}

/* Fixed byte orders with shifts; callers check has() first. */
uint32_t be16(Bytes b, std::size_t at)
{
	return static_cast<uint32_t>(b[at]) << 8 | b[at + 1];
}

uint32_t be32(Bytes b, std::size_t at)
{
	return static_cast<uint32_t>(b[at]) << 24 | static_cast<uint32_t>(b[at + 1]) << 16 |
	       static_cast<uint32_t>(b[at + 2]) << 8 | b[at + 3];
}

uint32_t le16(Bytes b, std::size_t at)
{
	return b[at] | static_cast<uint32_t>(b[at + 1]) << 8;
}

uint32_t le24(Bytes b, std::size_t at)
{
	return le16(b, at) | static_cast<uint32_t>(b[at + 2]) << 16;
}

uint32_t le32(Bytes b, std::size_t at)
{
	return le24(b, at) | static_cast<uint32_t>(b[at + 3]) << 24;
}

bool equalAt(Bytes b, std::size_t at, std::string_view tag)
{
	return has(b, at, tag.size()) && std::equal(tag.begin(), tag.end(), b.begin() + static_cast<std::ptrdiff_t>(at),
						    [](char t, uint8_t c) { return static_cast<uint8_t>(t) == c; });
}

/* ---- JPEG (ITU T.81 B.1) ---- */

constexpr uint8_t kJpegSoi = 0xD8;
constexpr uint8_t kJpegEoi = 0xD9;
constexpr uint8_t kJpegSos = 0xDA;
constexpr uint8_t kJpegTem = 0x01;

/* SOF0..SOF15 share the range C0..CF with three markers that are not frame headers. */
bool isSof(uint8_t m)
{
	return m >= 0xC0 && m <= 0xCF && m != 0xC4 /* DHT */ && m != 0xC8 /* JPG */ && m != 0xCC /* DAC */;
}

bool isRst(uint8_t m)
{
	return m >= 0xD0 && m <= 0xD7;
}

Peek peekJpeg(Bytes b)
{
	std::optional<ImageHeader> frame;
	bool scanned = false;
	std::size_t p = 2; /* after SOI */
	for (;;) {
		/* A marker: 0xFF, any number of 0xFF fill bytes (B.1.1.2), then its code. */
		if (!has(b, p, 1))
			return fail(ImageHeaderError::Truncated);
		if (b[p] != 0xFF)
			return fail(ImageHeaderError::Malformed);
		while (has(b, p, 1) && b[p] == 0xFF)
			++p;
		if (!has(b, p, 1))
			return fail(ImageHeaderError::Truncated);
		const uint8_t m = b[p++];
		if (m == kJpegEoi) {
			if (!frame || !scanned)
				return fail(ImageHeaderError::Malformed);
			return *frame;
		}
		if (m == 0x00 || m == kJpegSoi)
			return fail(ImageHeaderError::Malformed);
		if (m == kJpegTem || isRst(m))
			continue; /* the only markers without a length */

		if (!has(b, p, 2))
			return fail(ImageHeaderError::Truncated);
		const std::size_t len = be16(b, p); /* counts itself, not the marker */
		if (len < 2)
			return fail(ImageHeaderError::Malformed);
		if (!has(b, p, len))
			return fail(ImageHeaderError::Truncated);
		const Bytes seg = b.subspan(p + 2, len - 2);
		p += len;

		if (isSof(m)) {
			/* P(1) Y(2) X(2) Nf(1), then 3 bytes per component: Lf = 8 + 3 Nf. */
			if (frame)
				return fail(ImageHeaderError::Malformed); /* one frame per image */
			if (seg.size() < 6 || seg[5] == 0 || seg.size() != 6 + 3 * static_cast<std::size_t>(seg[5]))
				return fail(ImageHeaderError::Malformed);
			const uint32_t height = be16(seg, 1), width = be16(seg, 3);
			if (width == 0 || height == 0)
				return fail(ImageHeaderError::ZeroSize);
			frame = ImageHeader{ ImageCodec::Jpeg, width, height };
		} else if (m == kJpegSos) {
			if (!frame)
				return fail(ImageHeaderError::Malformed); /* a scan needs a frame header before it */
			scanned = true;
			/* Entropy-coded data runs to the next marker: an 0xFF followed by neither 0x00 (a stuffed byte) nor RSTn. */
			for (;;) {
				const auto ff = std::find(b.begin() + static_cast<std::ptrdiff_t>(p), b.end(), uint8_t{ 0xFF });
				p = static_cast<std::size_t>(ff - b.begin());
				if (!has(b, p, 2))
					return fail(ImageHeaderError::Truncated);
				const uint8_t next = b[p + 1];
				if (next == 0x00 || isRst(next))
					p += 2;
				else if (next == 0xFF)
					++p; /* fill before a marker */
				else
					break; /* p is at the marker's 0xFF */
			}
		}
		/* Any other segment (APPn, DQT, DHT, DRI, COM, DNL, ...) is skipped by its length. */
	}
}

/* ---- PNG (ISO 15948, 5.2-5.3, 11.2.2) ---- */

constexpr std::array<uint8_t, 8> kPngSignature = { 0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A };
/* PNG lengths and sizes are at most 2^31 - 1. */
constexpr uint32_t kPngMaxValue = 0x7FFFFFFFu;
constexpr std::size_t kPngChunkOverhead = 12; /* length, type, CRC */
constexpr uint32_t kPngIhdrLength = 13;

bool validPngDepth(uint8_t colourType, uint8_t depth)
{
	switch (colourType) {
	case 0: /* grey */
		return depth == 1 || depth == 2 || depth == 4 || depth == 8 || depth == 16;
	case 3: /* palette */
		return depth == 1 || depth == 2 || depth == 4 || depth == 8;
	case 2: /* RGB */
	case 4: /* grey + alpha */
	case 6: /* RGBA */
		return depth == 8 || depth == 16;
	default:
		return false;
	}
}

bool validPngType(Bytes b, std::size_t at)
{
	for (std::size_t i = 0; i < 4; ++i) {
		const uint8_t c = b[at + i];
		if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z')))
			return false;
	}
	return true;
}

Peek peekPng(Bytes b)
{
	/* IHDR first: length 13, then width(4) height(4) depth colour compression filter interlace, CRC. */
	std::size_t p = kPngSignature.size();
	if (!has(b, p, 8))
		return fail(ImageHeaderError::Truncated);
	if (be32(b, p) != kPngIhdrLength || !equalAt(b, p + 4, "IHDR"))
		return fail(ImageHeaderError::Malformed);
	if (!has(b, p + 8, kPngIhdrLength))
		return fail(ImageHeaderError::Truncated);
	const uint32_t width = be32(b, p + 8), height = be32(b, p + 12);
	const uint8_t depth = b[p + 16], colour = b[p + 17], compression = b[p + 18], filter = b[p + 19],
		      interlace = b[p + 20];
	if (width == 0 || height == 0)
		return fail(ImageHeaderError::ZeroSize);
	if (width > kPngMaxValue || height > kPngMaxValue || !validPngDepth(colour, depth) || compression != 0 ||
	    filter != 0 || interlace > 1)
		return fail(ImageHeaderError::Malformed);
	const ImageHeader header{ ImageCodec::Png, width, height };
	p += kPngChunkOverhead + kPngIhdrLength;

	bool sawData = false;
	for (;;) {
		if (!has(b, p, 8))
			return fail(ImageHeaderError::Truncated);
		const uint32_t len = be32(b, p);
		if (len > kPngMaxValue || !validPngType(b, p + 4) || equalAt(b, p + 4, "IHDR"))
			return fail(ImageHeaderError::Malformed);
		if (!has(b, p + 8, static_cast<std::size_t>(len) + 4))
			return fail(ImageHeaderError::Truncated);
		if (equalAt(b, p + 4, "IDAT"))
			sawData = true;
		if (equalAt(b, p + 4, "IEND")) {
			if (len != 0 || !sawData)
				return fail(ImageHeaderError::Malformed);
			return header;
		}
		p += kPngChunkOverhead + len;
	}
}

/* ---- WebP (RFC 9649) ---- */

constexpr std::size_t kRiffHeader = 12; /* "RIFF", size, "WEBP" */
constexpr std::size_t kChunkHeader = 8; /* fourcc, size */
constexpr std::size_t kVp8FrameHeader = 10; /* frame tag(3), start code(3), width(2), height(2) */
constexpr std::size_t kVp8lHeader = 5; /* signature, 14+14+1+3 bits */
constexpr std::size_t kVp8xPayload = 10; /* flags(1), reserved(3), canvas w-1(3), h-1(3) */
constexpr uint8_t kVp8xAnimation = 0x02;

Peek vp8Size(Bytes c)
{
	if (c.size() < kVp8FrameHeader)
		return fail(ImageHeaderError::Malformed);
	const uint32_t tag = le24(c, 0);
	const bool keyframe = (tag & 1) == 0;
	const uint32_t version = (tag >> 1) & 7;
	const bool shown = (tag >> 4) & 1;
	const uint32_t firstPartition = tag >> 5;
	/* A still image is one shown keyframe; its first partition lies inside the chunk. */
	if (!keyframe || version > 3 || !shown || firstPartition > c.size() - kVp8FrameHeader)
		return fail(ImageHeaderError::Malformed);
	if (c[3] != 0x9D || c[4] != 0x01 || c[5] != 0x2A)
		return fail(ImageHeaderError::Malformed);
	/* 14 bits of size, 2 of upscaling hint (which decoders do not apply). */
	const uint32_t width = le16(c, 6) & 0x3FFF, height = le16(c, 8) & 0x3FFF;
	if (width == 0 || height == 0)
		return fail(ImageHeaderError::ZeroSize);
	return ImageHeader{ ImageCodec::WebP, width, height };
}

Peek vp8lSize(Bytes c)
{
	if (c.size() < kVp8lHeader || c[0] != 0x2F)
		return fail(ImageHeaderError::Malformed);
	const uint32_t bits = le32(c, 1);
	if ((bits >> 29) != 0)
		return fail(ImageHeaderError::Malformed); /* version must be 0 */
	return ImageHeader{ ImageCodec::WebP, (bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1 };
}

Peek peekWebp(Bytes b)
{
	const uint32_t riff = le32(b, 4); /* bytes after the size field: "WEBP" and the chunks */
	if (riff < 4 + kChunkHeader)
		return fail(ImageHeaderError::Malformed);
	if (!has(b, 8, riff))
		return fail(ImageHeaderError::Truncated);
	const Bytes body = b.subspan(kRiffHeader, riff - 4);

	std::optional<ImageHeader> canvas, frame;
	bool animated = false;
	for (std::size_t p = 0; p < body.size();) {
		if (!has(body, p, kChunkHeader))
			return fail(ImageHeaderError::Malformed);
		const uint32_t size = le32(body, p + 4);
		/* Inside a RIFF that fits in the bytes, a chunk running past its end is a lie, not a cut. */
		if (!has(body, p + kChunkHeader, size))
			return fail(ImageHeaderError::Malformed);
		const Bytes payload = body.subspan(p + kChunkHeader, size);
		const bool first = p == 0;
		if (equalAt(body, p, "VP8 ") || equalAt(body, p, "VP8L")) {
			if (!frame) {
				auto f = equalAt(body, p, "VP8 ") ? vp8Size(payload) : vp8lSize(payload);
				if (!f)
					return fail(f.error());
				frame = *f;
			}
		} else if (equalAt(body, p, "VP8X")) {
			if (!first || size < kVp8xPayload)
				return fail(ImageHeaderError::Malformed);
			animated = payload[0] & kVp8xAnimation;
			canvas = ImageHeader{ ImageCodec::WebP, le24(payload, 4) + 1, le24(payload, 7) + 1 };
		} else if (first) {
			return fail(ImageHeaderError::Malformed); /* the first chunk says which format this is */
		}
		/* Chunks are padded to even sizes; the last pad may be left out of the RIFF size. */
		p += kChunkHeader + size + (size & 1);
	}
	if (canvas) {
		/* Animation frames lie inside the canvas (the demuxer checks); a still frame must be the canvas. */
		if (animated)
			return *canvas;
		if (!frame || frame->width != canvas->width || frame->height != canvas->height)
			return fail(ImageHeaderError::Malformed);
		return *canvas;
	}
	if (!frame)
		return fail(ImageHeaderError::Malformed);
	return *frame;
}

/* ---- AVIF (ISO/IEC 14496-12 boxes, 23008-12 HEIF items, AV1 Image File Format) ---- */

constexpr std::size_t kBoxHeader = 8;	   /* size(4), type(4) */
constexpr std::size_t kLargeBoxHeader = 16; /* size = 1, type, then a 64-bit size */
constexpr std::size_t kFullBoxHeader = 4;   /* version(1), flags(3) */
constexpr std::size_t kIspePayload = 8;	   /* width(4), height(4), after the FullBox header */

struct Box {
	std::string_view type; /* points into the bytes */
	Bytes payload;	       /* after the header, inside the parent */
	std::size_t end = 0;   /* offset of the next box in the parent */
};

/*
 * The box at `at` of `parent`. A box whose header or declared size runs past
 * the parent is Truncated at the top level (the bytes were cut) and Malformed
 * inside a box that fits (the size is a lie). Size 0 ("to the end") is only
 * valid at the top level.
 */
Result<Box, ImageHeaderError> readBox(Bytes parent, std::size_t at, bool topLevel)
{
	const ImageHeaderError cut = topLevel ? ImageHeaderError::Truncated : ImageHeaderError::Malformed;
	if (!has(parent, at, kBoxHeader))
		return fail(cut);
	uint64_t size = be32(parent, at);
	std::size_t header = kBoxHeader;
	if (size == 1) {
		if (!has(parent, at, kLargeBoxHeader))
			return fail(cut);
		size = static_cast<uint64_t>(be32(parent, at + 8)) << 32 | be32(parent, at + 12);
		header = kLargeBoxHeader;
	} else if (size == 0) {
		if (!topLevel)
			return fail(ImageHeaderError::Malformed);
		size = parent.size() - at;
	}
	if (size < header)
		return fail(ImageHeaderError::Malformed);
	if (size > parent.size() - at)
		return fail(cut);
	Box box;
	box.type = std::string_view(reinterpret_cast<const char *>(parent.data() + at + 4), 4);
	box.payload = parent.subspan(at + header, static_cast<std::size_t>(size) - header);
	box.end = at + static_cast<std::size_t>(size);
	return box;
}

/* The first child of `parent` of this type, or nothing; every child's size is checked on the way. */
Result<std::optional<Bytes>, ImageHeaderError> findChild(Bytes parent, std::string_view type)
{
	for (std::size_t p = 0; p < parent.size();) {
		auto box = readBox(parent, p, false);
		if (!box)
			return fail(box.error());
		if (box->type == type)
			return std::optional<Bytes>(box->payload);
		p = box->end;
	}
	return std::optional<Bytes>();
}

/* A still AVIF says so in its file type: 'avif' as the major or a compatible brand ('avis' alone is a sequence). */
bool hasAvifBrand(Bytes ftyp)
{
	/* major(4), minor version(4), then compatible brands of 4 bytes each. */
	if (equalAt(ftyp, 0, "avif"))
		return true;
	for (std::size_t p = 8; has(ftyp, p, 4); p += 4)
		if (equalAt(ftyp, p, "avif"))
			return true;
	return false;
}

/* pitm: the primary item's id (u16 in version 0, u32 in version 1). */
Result<uint32_t, ImageHeaderError> primaryItem(Bytes pitm)
{
	if (!has(pitm, 0, kFullBoxHeader))
		return fail(ImageHeaderError::Malformed);
	const uint8_t version = pitm[0];
	const std::size_t n = version == 0 ? 2 : 4;
	if (version > 1 || pitm.size() != kFullBoxHeader + n)
		return fail(ImageHeaderError::Malformed);
	return n == 2 ? be16(pitm, kFullBoxHeader) : be32(pitm, kFullBoxHeader);
}

/*
 * ipma: the 1-based ipco indices associated with `item`. Per entry: item id
 * (u16, u32 from version 1), a count (u8), then per association 1 byte
 * (flag bit 0 clear: essential bit + 7-bit index) or 2 (15-bit index).
 * At most kMaxAssociations are kept: nothing beyond the bytes is allocated.
 */
constexpr std::size_t kMaxAssociations = 32;

Result<std::vector<uint16_t>, ImageHeaderError> associations(Bytes ipma, uint32_t item)
{
	if (!has(ipma, 0, kFullBoxHeader + 4))
		return fail(ImageHeaderError::Malformed);
	const uint8_t version = ipma[0];
	const bool wide = ipma[3] & 1;
	if (version > 1)
		return fail(ImageHeaderError::Malformed);
	const uint32_t entries = be32(ipma, kFullBoxHeader);
	const std::size_t idSize = version == 0 ? 2 : 4, indexSize = wide ? 2 : 1;
	std::size_t p = kFullBoxHeader + 4;
	std::optional<std::vector<uint16_t>> found;
	for (uint32_t e = 0; e < entries; ++e) {
		if (!has(ipma, p, idSize + 1))
			return fail(ImageHeaderError::Malformed);
		const uint32_t id = idSize == 2 ? be16(ipma, p) : be32(ipma, p);
		const std::size_t count = ipma[p + idSize];
		p += idSize + 1;
		if (!has(ipma, p, count * indexSize))
			return fail(ImageHeaderError::Malformed);
		if (id == item) {
			if (found || count > kMaxAssociations)
				return fail(ImageHeaderError::Malformed); /* one entry per item */
			found.emplace();
			for (std::size_t i = 0; i < count; ++i) {
				const uint16_t index = static_cast<uint16_t>(
					wide ? be16(ipma, p + 2 * i) & 0x7FFF : ipma[p + i] & 0x7F);
				if (index != 0) /* 0: "no property" */
					found->push_back(index);
			}
		}
		p += count * indexSize;
	}
	if (p != ipma.size() || !found)
		return fail(ImageHeaderError::Malformed);
	return std::move(*found);
}

Peek peekAvif(Bytes b)
{
	/* Top level: ftyp first, then boxes (meta, mdat, free, ...) by their sizes, to the end of the first mdat after meta. */
	auto ftyp = readBox(b, 0, true);
	if (!ftyp)
		return fail(ftyp.error());
	if (ftyp->payload.size() < 8 || (ftyp->payload.size() - 8) % 4 != 0)
		return fail(ImageHeaderError::Malformed);
	if (!hasAvifBrand(ftyp->payload))
		return fail(ImageHeaderError::UnknownFormat); /* another ISOBMFF file: MP4, HEIC, ... */
	std::optional<Bytes> meta;
	std::size_t p = ftyp->end;
	for (;;) {
		auto box = readBox(b, p, true);
		if (!box)
			return fail(box.error());
		p = box->end;
		if (box->type == "meta") {
			if (meta)
				return fail(ImageHeaderError::Malformed);
			meta = box->payload;
		} else if (box->type == "mdat" && meta) {
			break; /* the image data; anything after is ignored, as after JPEG's EOI */
		} else if (box->type == "ftyp") {
			return fail(ImageHeaderError::Malformed);
		}
	}

	/* meta is a FullBox: version 0, then its children. */
	if (meta->size() < kFullBoxHeader || (*meta)[0] != 0)
		return fail(ImageHeaderError::Malformed);
	const Bytes children = meta->subspan(kFullBoxHeader);
	auto pitm = findChild(children, "pitm");
	auto iprp = findChild(children, "iprp");
	if (!pitm || !iprp)
		return fail(!pitm ? pitm.error() : iprp.error());
	if (!*pitm || !*iprp)
		return fail(ImageHeaderError::Malformed);
	auto item = primaryItem(**pitm);
	if (!item)
		return fail(item.error());
	auto ipco = findChild(**iprp, "ipco");
	auto ipma = findChild(**iprp, "ipma");
	if (!ipco || !ipma)
		return fail(!ipco ? ipco.error() : ipma.error());
	if (!*ipco || !*ipma)
		return fail(ImageHeaderError::Malformed);
	auto props = associations(**ipma, *item);
	if (!props)
		return fail(props.error());

	/*
	 * Walk every property: the primary item's ispe is its size. An ispe of
	 * any other item (a tile, alpha, a thumbnail) larger than that is
	 * refused: a picture that hides a bigger one is a bomb, not a texture.
	 */
	std::optional<ImageHeader> primary;
	uint32_t maxWidth = 0, maxHeight = 0;
	uint16_t index = 0;
	for (std::size_t q = 0; q < (*ipco)->size();) {
		auto prop = readBox(**ipco, q, false);
		if (!prop)
			return fail(prop.error());
		q = prop->end;
		++index;
		if (prop->type != "ispe")
			continue;
		if (prop->payload.size() != kFullBoxHeader + kIspePayload || prop->payload[0] != 0)
			return fail(ImageHeaderError::Malformed);
		const uint32_t w = be32(prop->payload, kFullBoxHeader), h = be32(prop->payload, kFullBoxHeader + 4);
		maxWidth = std::max(maxWidth, w);
		maxHeight = std::max(maxHeight, h);
		if (std::find(props->begin(), props->end(), index) != props->end()) {
			if (primary)
				return fail(ImageHeaderError::Malformed); /* one size per item */
			primary = ImageHeader{ ImageCodec::Avif, w, h };
		}
	}
	if (!primary)
		return fail(ImageHeaderError::Malformed); /* MIAF requires an ispe on every image item */
	if (primary->width == 0 || primary->height == 0)
		return fail(ImageHeaderError::ZeroSize);
	if (maxWidth > primary->width || maxHeight > primary->height)
		return fail(ImageHeaderError::Malformed);
	return *primary;
}

/* A strict prefix of a signature could still become that format: Truncated, not UnknownFormat. */
bool couldBecome(Bytes b)
{
	const auto prefixOf = [&](auto sig) {
		return b.size() < sig.size() && std::equal(b.begin(), b.end(), sig.begin());
	};
	constexpr std::array<uint8_t, 2> jpeg = { 0xFF, kJpegSoi };
	if (prefixOf(jpeg) || prefixOf(kPngSignature))
		return true;
	if (b.size() >= kRiffHeader)
		return false;
	/* "RIFF" ???? "WEBP", the size bytes being anything. */
	bool riff = true;
	for (std::size_t i = 0; i < b.size(); ++i) {
		if (i < 4 && b[i] != static_cast<uint8_t>("RIFF"[i]))
			riff = false;
		if (i >= 8 && b[i] != static_cast<uint8_t>("WEBP"[i - 8]))
			riff = false;
	}
	/* An ftyp box: a size below 2^24 (first byte 0), "ftyp", then its major brand. */
	bool ftyp = b.empty() || b[0] == 0;
	for (std::size_t i = 4; i < b.size() && i < 8; ++i)
		if (b[i] != static_cast<uint8_t>("ftyp"[i - 4]))
			ftyp = false;
	return riff || ftyp;
}

} /* namespace */

Peek peekImageHeader(std::span<const uint8_t> bytes)
{
	if (bytes.size() >= 2 && bytes[0] == 0xFF && bytes[1] == kJpegSoi)
		return peekJpeg(bytes);
	if (bytes.size() >= kPngSignature.size() && std::equal(kPngSignature.begin(), kPngSignature.end(), bytes.begin()))
		return peekPng(bytes);
	if (equalAt(bytes, 0, "RIFF") && equalAt(bytes, 8, "WEBP"))
		return peekWebp(bytes);
	if (equalAt(bytes, 4, "ftyp"))
		return peekAvif(bytes);
	return fail(couldBecome(bytes) ? ImageHeaderError::Truncated : ImageHeaderError::UnknownFormat);
}

const char *toString(ImageHeaderError error)
{
	switch (error) {
	case ImageHeaderError::Truncated:
		return "truncated";
	case ImageHeaderError::UnknownFormat:
		return "unknown format (not JPEG, PNG, WebP or AVIF)";
	case ImageHeaderError::Malformed:
		return "malformed";
	case ImageHeaderError::ZeroSize:
		return "zero width or height";
	}
	return "unknown error";
}

const char *toString(ImageCodec codec)
{
	switch (codec) {
	case ImageCodec::Jpeg:
		return "JPEG";
	case ImageCodec::Png:
		return "PNG";
	case ImageCodec::WebP:
		return "WebP";
	case ImageCodec::Avif:
		return "AVIF";
	}
	return "unknown codec";
}

} /* namespace facewire::common */
