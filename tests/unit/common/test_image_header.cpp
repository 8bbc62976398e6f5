/* SPDX-License-Identifier: MIT */
/* peekImageHeader: real encoder output, patched bombs, every truncated prefix, each error class, random bytes. */
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/image_codec.h"
#include "facewire/common/image_header.h"

using namespace facewire::common;

namespace {

using Bytes = std::vector<uint8_t>;

/* A textured picture, so the encoders produce real entropy-coded data (0xFF bytes, stuffing) and not a few flat bytes. */
cv::Mat picture(cv::Size size, int channels = 3)
{
	cv::Mat m(size, CV_8UC3);
	cv::randu(m, 0, 255);
	cv::GaussianBlur(m, m, { 0, 0 }, 1.5);
	cv::circle(m, { size.width / 2, size.height / 2 }, std::max(1, size.width / 4), { 20, 200, 90 }, cv::FILLED);
	if (channels == 1)
		cv::cvtColor(m, m, cv::COLOR_BGR2GRAY);
	else if (channels == 4) {
		/* A real alpha gradient: an opaque alpha is dropped by libwebp, and there would be no VP8X. */
		cv::cvtColor(m, m, cv::COLOR_BGR2BGRA);
		for (int y = 0; y < size.height; ++y)
			for (int x = 0; x < size.width; ++x)
				m.at<cv::Vec4b>(y, x)[3] = static_cast<uchar>(x * 255 / size.width);
	}
	return m;
}

Bytes encode(const std::string &ext, const cv::Mat &m, const std::vector<int> &params = {})
{
	std::vector<uchar> out;
	EXPECT_TRUE(cv::imencode(ext, m, out, params)) << ext;
	return { out.begin(), out.end() };
}

ImageHeader ok(const Bytes &b)
{
	const auto r = peekImageHeader(b);
	EXPECT_TRUE(r.ok()) << (r.ok() ? "" : toString(r.error()));
	return r.ok() ? *r : ImageHeader{};
}

ImageHeaderError err(const Bytes &b)
{
	const auto r = peekImageHeader(b);
	EXPECT_FALSE(r.ok()) << "accepted " << (r.ok() ? r->width : 0) << "x" << (r.ok() ? r->height : 0);
	return r.ok() ? ImageHeaderError{} : r.error();
}

Bytes avif(cv::Size size, int quality = 50);

/* Offset of the first SOF0 marker, walking the segments the way a decoder does (not a byte search). */
std::size_t sof0Offset(const Bytes &jpeg)
{
	std::size_t p = 2;
	while (p + 4 <= jpeg.size() && jpeg[p] == 0xFF) {
		if (jpeg[p + 1] == 0xC0)
			return p;
		p += 2 + (static_cast<std::size_t>(jpeg[p + 2]) << 8 | jpeg[p + 3]);
	}
	ADD_FAILURE() << "no SOF0";
	return 0;
}

void putBe16(Bytes &b, std::size_t at, uint32_t v)
{
	b[at] = static_cast<uint8_t>(v >> 8);
	b[at + 1] = static_cast<uint8_t>(v);
}

void putBe32(Bytes &b, std::size_t at, uint32_t v)
{
	for (int i = 0; i < 4; ++i)
		b[at + i] = static_cast<uint8_t>(v >> (24 - 8 * i));
}

/* PNG's CRC-32 (ISO 3309), so the patched IHDR is one a careful bomb maker would send. */
uint32_t crc32(const uint8_t *data, std::size_t n)
{
	uint32_t c = 0xFFFFFFFFu;
	for (std::size_t i = 0; i < n; ++i) {
		c ^= data[i];
		for (int k = 0; k < 8; ++k)
			c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1)));
	}
	return c ^ 0xFFFFFFFFu;
}

void expectEveryPrefixRefused(const Bytes &image, const char *what)
{
	for (std::size_t n = 0; n < image.size(); ++n) {
		const auto r = peekImageHeader(std::span<const uint8_t>(image.data(), n));
		if (r.ok()) {
			ADD_FAILURE() << what << ": prefix of " << n << " of " << image.size() << " bytes accepted";
			return;
		}
	}
}

} /* namespace */

TEST(ImageHeader, RealImagesGiveTheirSize)
{
	for (const cv::Size size : { cv::Size(1, 1), cv::Size(17, 9), cv::Size(64, 48), cv::Size(333, 1000),
				     cv::Size(640, 480) }) {
		SCOPED_TRACE(testing::Message() << size.width << "x" << size.height);
		const ImageHeader jpeg{ ImageCodec::Jpeg, static_cast<uint32_t>(size.width), static_cast<uint32_t>(size.height) };
		ImageHeader png = jpeg, webp = jpeg;
		png.codec = ImageCodec::Png;
		webp.codec = ImageCodec::WebP;
		EXPECT_EQ(ok(encode(".jpg", picture(size))), jpeg);
		EXPECT_EQ(ok(encode(".jpg", picture(size, 1))), jpeg) << "grey";
		EXPECT_EQ(ok(encode(".jpg", picture(size), { cv::IMWRITE_JPEG_PROGRESSIVE, 1 })), jpeg) << "progressive";
		EXPECT_EQ(ok(encode(".jpg", picture(size), { cv::IMWRITE_JPEG_RST_INTERVAL, 2 })), jpeg) << "restarts";
		EXPECT_EQ(ok(encode(".png", picture(size))), png);
		EXPECT_EQ(ok(encode(".png", picture(size, 1))), png) << "grey";
		EXPECT_EQ(ok(encode(".png", picture(size, 4))), png) << "alpha";
		cv::Mat deep;
		picture(size).convertTo(deep, CV_16UC3, 256);
		EXPECT_EQ(ok(encode(".png", deep)), png) << "16 bit";
		EXPECT_EQ(ok(encode(".webp", picture(size), { cv::IMWRITE_WEBP_QUALITY, 80 })), webp) << "lossy (VP8)";
		EXPECT_EQ(ok(encode(".webp", picture(size), { cv::IMWRITE_WEBP_QUALITY, 101 })), webp) << "lossless (VP8L)";
		EXPECT_EQ(ok(encode(".webp", picture(size, 4), { cv::IMWRITE_WEBP_QUALITY, 80 })), webp) << "alpha (VP8X)";
	}
}

TEST(ImageHeader, WebpLayoutsAreTheOnesWeMeantToCover)
{
	/* Guards the test above: if libwebp stopped writing these chunk types, the VP8/VP8L/VP8X paths would go untested. */
	const auto chunk = [](const Bytes &b) { return std::string(b.begin() + 12, b.begin() + 16); };
	EXPECT_EQ(chunk(encode(".webp", picture({ 32, 32 }), { cv::IMWRITE_WEBP_QUALITY, 80 })), "VP8 ");
	EXPECT_EQ(chunk(encode(".webp", picture({ 32, 32 }), { cv::IMWRITE_WEBP_QUALITY, 101 })), "VP8L");
	EXPECT_EQ(chunk(encode(".webp", picture({ 32, 32 }, 4), { cv::IMWRITE_WEBP_QUALITY, 80 })), "VP8X");
}

TEST(ImageHeader, JpegBombReportsItsDeclaredSize)
{
	Bytes jpeg = encode(".jpg", picture({ 32, 24 }));
	const std::size_t sof = sof0Offset(jpeg);
	/* Marker(2) Lf(2) P(1) Y(2) X(2). */
	putBe16(jpeg, sof + 5, 60000);
	putBe16(jpeg, sof + 7, 60000);
	EXPECT_EQ(ok(jpeg), (ImageHeader{ ImageCodec::Jpeg, 60000, 60000 }));
	EXPECT_EQ(ok(jpeg).pixels(), 3600000000ull);
	EXPECT_LT(jpeg.size(), 4096u) << "a bomb is small";
}

TEST(ImageHeader, PngBombReportsItsDeclaredSize)
{
	Bytes png = encode(".png", picture({ 32, 24 }));
	/* Signature(8) length(4) "IHDR"(4) width(4) height(4) ... CRC over type and data. */
	putBe32(png, 16, 60000);
	putBe32(png, 20, 60000);
	putBe32(png, 29, crc32(png.data() + 12, 17));
	EXPECT_EQ(ok(png), (ImageHeader{ ImageCodec::Png, 60000, 60000 }));
	/* Past PNG's own limit of 2^31 - 1: not a size at all. */
	putBe32(png, 16, 0x80000000u);
	EXPECT_EQ(err(png), ImageHeaderError::Malformed);
}

TEST(ImageHeader, WebpBombs)
{
	/* Lossy: the keyframe header's 14-bit sizes. */
	Bytes vp8 = encode(".webp", picture({ 32, 24 }), { cv::IMWRITE_WEBP_QUALITY, 80 });
	/* RIFF header(12), chunk header(8), frame tag(3), start code(3), then width and height LE. */
	vp8[26] = 0xFF, vp8[27] = 0x3F, vp8[28] = 0xFF, vp8[29] = 0x3F;
	EXPECT_EQ(ok(vp8), (ImageHeader{ ImageCodec::WebP, 16383, 16383 }));

	/* A small still frame under a huge VP8X canvas: refused, since a decoder might size by either. */
	Bytes vp8x = encode(".webp", picture({ 32, 24 }, 4), { cv::IMWRITE_WEBP_QUALITY, 80 });
	/* Chunk header(8) at 12, flags(1) reserved(3), canvas width-1 and height-1 as 24-bit LE. */
	for (std::size_t i : { 24u, 25u, 26u, 27u, 28u, 29u })
		vp8x[i] = 0xFF;
	EXPECT_EQ(err(vp8x), ImageHeaderError::Malformed);
}

TEST(ImageHeader, EveryTruncatedPrefixIsAnError)
{
	const cv::Mat m = picture({ 48, 36 });
	expectEveryPrefixRefused(encode(".jpg", m), "jpeg");
	expectEveryPrefixRefused(encode(".jpg", m, { cv::IMWRITE_JPEG_PROGRESSIVE, 1 }), "progressive jpeg");
	expectEveryPrefixRefused(encode(".jpg", m, { cv::IMWRITE_JPEG_RST_INTERVAL, 1 }), "jpeg with restarts");
	expectEveryPrefixRefused(encode(".png", m), "png");
	expectEveryPrefixRefused(encode(".webp", m, { cv::IMWRITE_WEBP_QUALITY, 80 }), "webp VP8");
	expectEveryPrefixRefused(encode(".webp", m, { cv::IMWRITE_WEBP_QUALITY, 101 }), "webp VP8L");
	expectEveryPrefixRefused(encode(".webp", picture({ 48, 36 }, 4), { cv::IMWRITE_WEBP_QUALITY, 80 }), "webp VP8X");
	/* Short prefixes say Truncated, not UnknownFormat: they may still become an image. */
	const Bytes png = encode(".png", m), jpeg = encode(".jpg", m), webp = encode(".webp", m);
	for (std::size_t n = 0; n < 40; ++n) {
		EXPECT_EQ(err(Bytes(png.begin(), png.begin() + static_cast<std::ptrdiff_t>(n))), ImageHeaderError::Truncated) << n;
		EXPECT_EQ(err(Bytes(jpeg.begin(), jpeg.begin() + static_cast<std::ptrdiff_t>(n))), ImageHeaderError::Truncated) << n;
		EXPECT_EQ(err(Bytes(webp.begin(), webp.begin() + static_cast<std::ptrdiff_t>(n))), ImageHeaderError::Truncated) << n;
	}
}

TEST(ImageHeader, EachErrorClass)
{
	EXPECT_EQ(err({}), ImageHeaderError::Truncated);
	const std::string gif = "GIF89a\x10\x00\x10\x00";
	EXPECT_EQ(err(Bytes(gif.begin(), gif.end())), ImageHeaderError::UnknownFormat);
	EXPECT_EQ(err({ 0xFF, 0xD9 }), ImageHeaderError::UnknownFormat) << "EOI is no SOI";
	EXPECT_EQ(err({ 'R', 'I', 'F', 'X' }), ImageHeaderError::UnknownFormat);

	Bytes jpeg = encode(".jpg", picture({ 16, 16 }));
	const std::size_t sof = sof0Offset(jpeg);
	Bytes zero = jpeg;
	putBe16(zero, sof + 5, 0); /* height 0: the DNL form, size known only after the scan */
	EXPECT_EQ(err(zero), ImageHeaderError::ZeroSize);
	Bytes shortSegment = jpeg;
	putBe16(shortSegment, 4, 1); /* the first segment's length below its own 2 bytes */
	EXPECT_EQ(err(shortSegment), ImageHeaderError::Malformed);
	Bytes sofLength = jpeg;
	putBe16(sofLength, sof + 2, 7); /* Lf below the 8 bytes before the components */
	EXPECT_EQ(err(sofLength), ImageHeaderError::Malformed);
	Bytes noSoi = jpeg;
	noSoi[2] = 0x00; /* the byte after SOI must start a marker */
	EXPECT_EQ(err(noSoi), ImageHeaderError::Malformed);

	Bytes png = encode(".png", picture({ 16, 16 }));
	Bytes pngZero = png;
	putBe32(pngZero, 16, 0);
	EXPECT_EQ(err(pngZero), ImageHeaderError::ZeroSize);
	Bytes notIhdr = png;
	notIhdr[12] = 'J';
	EXPECT_EQ(err(notIhdr), ImageHeaderError::Malformed);
	Bytes badDepth = png;
	badDepth[24] = 3;
	EXPECT_EQ(err(badDepth), ImageHeaderError::Malformed);

	Bytes webp = encode(".webp", picture({ 16, 16 }), { cv::IMWRITE_WEBP_QUALITY, 80 });
	Bytes webpChunk = webp;
	webpChunk[12] = 'X';
	EXPECT_EQ(err(webpChunk), ImageHeaderError::Malformed);
	Bytes webpZero = webp;
	webpZero[26] = 0, webpZero[27] = 0;
	EXPECT_EQ(err(webpZero), ImageHeaderError::ZeroSize);
	Bytes webpRiff = webp;
	webpRiff[4] = 3, webpRiff[5] = webpRiff[6] = webpRiff[7] = 0;
	EXPECT_EQ(err(webpRiff), ImageHeaderError::Malformed);

	EXPECT_STREQ(toString(ImageHeaderError::Truncated), "truncated");
	EXPECT_STREQ(toString(ImageCodec::WebP), "WebP");
}

TEST(ImageHeader, RandomAndMutatedBytesNeverCrash)
{
	std::mt19937 rng(8);
	const std::vector<Bytes> seeds = {
		encode(".jpg", picture({ 24, 16 })),
		encode(".png", picture({ 24, 16 })),
		encode(".webp", picture({ 24, 16 }), { cv::IMWRITE_WEBP_QUALITY, 80 }),
		encode(".webp", picture({ 24, 16 }, 4), { cv::IMWRITE_WEBP_QUALITY, 80 }),
		avif({ 24, 16 }),
	};
	int accepted = 0;
	for (int i = 0; i < 20000; ++i) {
		Bytes b;
		if (i % 2 == 0) {
			b.resize(rng() % 300);
			for (auto &c : b)
				c = static_cast<uint8_t>(rng());
			/* Half of those start with a real signature, to get past the format check. */
			if (i % 4 == 0 && b.size() >= 12) {
				const Bytes &s = seeds[rng() % seeds.size()];
				std::copy(s.begin(), s.begin() + 12, b.begin());
			}
		} else {
			b = seeds[rng() % seeds.size()];
			for (int k = 0, n = 1 + static_cast<int>(rng() % 4); k < n; ++k)
				b[rng() % b.size()] = static_cast<uint8_t>(rng());
		}
		const auto r = peekImageHeader(b);
		if (r.ok()) {
			++accepted;
			EXPECT_GT(r->width, 0u);
			EXPECT_GT(r->height, 0u);
		}
	}
	/* Mutations away from the header leave most images whole: the walk must not refuse everything either. */
	EXPECT_GT(accepted, 100);
}

/* ---- AVIF: files from libavif itself (encodeImage), then patched ---- */

namespace {

Bytes avif(cv::Size size, int quality)
{
	ImageEncodeOptions o;
	o.codec = ImageCodec::Avif;
	o.quality = quality;
	o.avifSpeed = 10;
	auto r = encodeImage(picture(size), o);
	EXPECT_TRUE(r.ok()) << (r.ok() ? "" : toString(r.error()));
	return r.ok() ? *r : Bytes{};
}

/* Offset of a box's type (4 bytes after its start) found by a byte search: fine for files we just made. */
std::size_t boxAt(const Bytes &b, const char *type)
{
	const std::string t(type);
	for (std::size_t i = 4; i + 4 <= b.size(); ++i)
		if (std::equal(t.begin(), t.end(), b.begin() + static_cast<std::ptrdiff_t>(i)))
			return i - 4;
	ADD_FAILURE() << "no " << type << " box";
	return 0;
}

uint32_t getBe32(const Bytes &b, std::size_t at)
{
	return static_cast<uint32_t>(b[at]) << 24 | static_cast<uint32_t>(b[at + 1]) << 16 |
	       static_cast<uint32_t>(b[at + 2]) << 8 | b[at + 3];
}

} /* namespace */

TEST(ImageHeader, AvifGivesItsSize)
{
	for (const cv::Size size : { cv::Size(1, 1), cv::Size(17, 9), cv::Size(64, 48), cv::Size(333, 200) }) {
		SCOPED_TRACE(testing::Message() << size.width << "x" << size.height);
		EXPECT_EQ(ok(avif(size)), (ImageHeader{ ImageCodec::Avif, static_cast<uint32_t>(size.width),
							static_cast<uint32_t>(size.height) }));
	}
	EXPECT_STREQ(toString(ImageCodec::Avif), "AVIF");
}

TEST(ImageHeader, AvifLayoutIsTheOneWeMeantToCover)
{
	/* Guards the tests below: ftyp, meta (pitm, iprp: ipco with ispe, ipma), then mdat, in that order. */
	const Bytes b = avif({ 32, 24 });
	EXPECT_EQ(boxAt(b, "ftyp"), 0u);
	EXPECT_LT(boxAt(b, "meta"), boxAt(b, "pitm"));
	EXPECT_LT(boxAt(b, "ipco"), boxAt(b, "ispe"));
	EXPECT_LT(boxAt(b, "ispe"), boxAt(b, "ipma"));
	EXPECT_LT(boxAt(b, "ipma"), boxAt(b, "mdat"));
	const std::size_t mdat = boxAt(b, "mdat");
	EXPECT_EQ(mdat + getBe32(b, mdat), b.size()) << "mdat is the last box";
}

TEST(ImageHeader, AvifEveryPrefixRefused)
{
	const Bytes b = avif({ 48, 36 });
	expectEveryPrefixRefused(b, "avif");
	for (std::size_t n = 0; n < 40; ++n)
		EXPECT_EQ(err(Bytes(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(n))), ImageHeaderError::Truncated) << n;
	/* After mdat, bytes are ignored. */
	Bytes longer = b;
	longer.insert(longer.end(), { 0xFF, 0x00, 0x12 });
	EXPECT_EQ(ok(longer), ok(b));
}

TEST(ImageHeader, AvifBombReportsItsDeclaredSize)
{
	Bytes b = avif({ 32, 24 });
	const std::size_t ispe = boxAt(b, "ispe");
	/* Box header(8), version and flags(4), width(4), height(4). */
	putBe32(b, ispe + 12, 60000);
	putBe32(b, ispe + 16, 60000);
	EXPECT_EQ(ok(b), (ImageHeader{ ImageCodec::Avif, 60000, 60000 }));
	EXPECT_EQ(ok(b).pixels(), 3600000000ull);
	putBe32(b, ispe + 16, 0);
	EXPECT_EQ(err(b), ImageHeaderError::ZeroSize);
}

TEST(ImageHeader, AvifLyingLengthsAndFields)
{
	const Bytes good = avif({ 32, 24 });
	const std::size_t meta = boxAt(good, "meta"), ispe = boxAt(good, "ispe"), ipma = boxAt(good, "ipma"),
			  pitm = boxAt(good, "pitm"), mdat = boxAt(good, "mdat");

	Bytes notAvif = good; /* an MP4 or HEIC: another brand everywhere */
	for (std::size_t i = 8; i < getBe32(good, 0); i += 4)
		std::copy_n("heic", 4, notAvif.begin() + static_cast<std::ptrdiff_t>(i));
	EXPECT_EQ(err(notAvif), ImageHeaderError::UnknownFormat);

	Bytes metaPastEnd = good; /* the top-level meta claims more than the file: a cut */
	putBe32(metaPastEnd, meta, static_cast<uint32_t>(good.size()));
	EXPECT_EQ(err(metaPastEnd), ImageHeaderError::Truncated);

	Bytes mdatPastEnd = good;
	putBe32(mdatPastEnd, mdat, getBe32(good, mdat) + 1);
	EXPECT_EQ(err(mdatPastEnd), ImageHeaderError::Truncated);

	Bytes ispePastParent = good; /* inside a meta that fits, a child running out of it is a lie */
	putBe32(ispePastParent, ispe, 0x7FFFFFFF);
	EXPECT_EQ(err(ispePastParent), ImageHeaderError::Malformed);

	Bytes boxTooSmall = good;
	putBe32(boxTooSmall, ispe, 7);
	EXPECT_EQ(err(boxTooSmall), ImageHeaderError::Malformed);

	Bytes hugeLargeSize = good; /* size 1: a 64-bit size follows, here far beyond the bytes */
	putBe32(hugeLargeSize, mdat, 1);
	EXPECT_EQ(err(hugeLargeSize), ImageHeaderError::Truncated);

	Bytes zeroInside = good; /* "to the end" is for the top level only */
	putBe32(zeroInside, ispe, 0);
	EXPECT_EQ(err(zeroInside), ImageHeaderError::Malformed);

	Bytes noPrimary = good; /* pitm names item 7, which ipma does not list */
	putBe16(noPrimary, pitm + 12, 7);
	EXPECT_EQ(err(noPrimary), ImageHeaderError::Malformed);

	Bytes manyEntries = good; /* ipma's entry count beyond its bytes */
	putBe32(manyEntries, ipma + 12, 1000000);
	EXPECT_EQ(err(manyEntries), ImageHeaderError::Malformed);

	Bytes noIspe = good; /* the primary item's ispe renamed: no size at all */
	std::copy_n("free", 4, noIspe.begin() + static_cast<std::ptrdiff_t>(ispe + 4));
	EXPECT_EQ(err(noIspe), ImageHeaderError::Malformed);

	Bytes ispeVersion = good;
	ispeVersion[ispe + 8] = 1;
	EXPECT_EQ(err(ispeVersion), ImageHeaderError::Malformed);

	Bytes noMdat = good; /* meta, then nothing that holds the picture */
	std::copy_n("free", 4, noMdat.begin() + static_cast<std::ptrdiff_t>(mdat + 4));
	EXPECT_EQ(err(noMdat), ImageHeaderError::Truncated);
}

TEST(ImageHeader, AvifHiddenLargerPictureRefused)
{
	/*
	 * A second ispe (as a tile, alpha or thumbnail would have) larger than
	 * the primary item's: a decoder might size by it. Made by appending a
	 * new ispe to ipco, moving the primary item's association to it, and
	 * then growing the old one, which no item of ours points to any more.
	 */
	Bytes b = avif({ 32, 24 });
	const std::size_t ipco = boxAt(b, "ipco");
	uint8_t children = 0;
	for (std::size_t p = ipco + 8; p < ipco + getBe32(b, ipco); p += getBe32(b, p))
		++children;
	const Bytes ours = { 0, 0, 0, 20, 'i', 's', 'p', 'e', 0, 0, 0, 0, 0, 0, 0, 32, 0, 0, 0, 24 };
	b.insert(b.begin() + static_cast<std::ptrdiff_t>(ipco + getBe32(b, ipco)), ours.begin(), ours.end());
	for (const char *box : { "ipco", "iprp", "meta" }) {
		const std::size_t at = boxAt(b, box);
		putBe32(b, at, getBe32(b, at) + static_cast<uint32_t>(ours.size()));
	}
	const std::size_t ipma = boxAt(b, "ipma");
	/* ipma: header(8), version/flags(4), entry count(4), item id(2), count(1), then 1-byte associations. */
	ASSERT_EQ(b[ipma + 19] & 0x7F, 1) << "the first association is the ispe";
	b[ipma + 19] = static_cast<uint8_t>(children + 1); /* 1-based: ours is the last child */
	/* (iloc's data offsets now point 20 bytes early: the peek does not read them, a decoder would refuse.) */
	EXPECT_EQ(ok(b), (ImageHeader{ ImageCodec::Avif, 32, 24 }));
	const std::size_t old = boxAt(b, "ispe");
	putBe32(b, old + 12, 64);
	EXPECT_EQ(err(b), ImageHeaderError::Malformed) << "wider";
	putBe32(b, old + 12, 32);
	putBe32(b, old + 16, 48);
	EXPECT_EQ(err(b), ImageHeaderError::Malformed) << "taller";
	putBe32(b, old + 16, 12);
	EXPECT_EQ(ok(b), (ImageHeader{ ImageCodec::Avif, 32, 24 })) << "smaller, as a tile";
}
