/* SPDX-License-Identifier: MIT */
/* encodeImage / decodeImage: round trips per codec, limits refused before decoding, lying headers, truncation. */
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/image_codec.h"
#include "facewire/common/image_metrics.h"

using namespace facewire::common;

namespace {

using Bytes = std::vector<uint8_t>;

/* Smooth gradients and a disc: what a photo's low frequencies look like, so a lossy codec keeps it close. */
cv::Mat picture(cv::Size size)
{
	cv::Mat m(size, CV_8UC3);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			m.at<cv::Vec3b>(y, x) = { static_cast<uchar>(x * 255 / size.width), static_cast<uchar>(y * 255 / size.height),
						  static_cast<uchar>(128 + (x - y) / 4) };
	cv::circle(m, { size.width / 2, size.height / 2 }, size.width / 4, { 20, 200, 90 }, cv::FILLED);
	return m;
}

Bytes encode(const cv::Mat &m, ImageCodec codec, int quality = 80)
{
	ImageEncodeOptions o;
	o.codec = codec;
	o.quality = quality;
	o.avifSpeed = 10;
	auto r = encodeImage(m, o);
	EXPECT_TRUE(r.ok()) << toString(codec) << ": " << (r.ok() ? "" : toString(r.error()));
	return r.ok() ? *r : Bytes{};
}

void putBe32(Bytes &b, std::size_t at, uint32_t v)
{
	for (int i = 0; i < 4; ++i)
		b[at + i] = static_cast<uint8_t>(v >> (24 - 8 * i));
}

std::size_t find(const Bytes &b, const char *tag)
{
	const std::string t(tag);
	for (std::size_t i = 0; i + t.size() <= b.size(); ++i)
		if (std::equal(t.begin(), t.end(), b.begin() + static_cast<std::ptrdiff_t>(i)))
			return i;
	ADD_FAILURE() << "no " << tag;
	return 0;
}

constexpr ImageCodec kCodecs[] = { ImageCodec::Avif, ImageCodec::WebP, ImageCodec::Jpeg, ImageCodec::Png };

} /* namespace */

TEST(ImageCodec, DebianLibavifHasTheCodecsWeUse)
{
	/* scripts/install-deps installs libavif-dev: aom, SVT-AV1 and rav1e encode, dav1d decodes (docs/texture-coding.md). */
	EXPECT_TRUE(avifEncoderAvailable(AvifEncoder::Aom));
	EXPECT_TRUE(avifEncoderAvailable(AvifEncoder::Svt));
	EXPECT_TRUE(avifEncoderAvailable(AvifEncoder::Rav1e));
	EXPECT_TRUE(avifDecoderAvailable());
	EXPECT_NE(imageCodecVersions().find("dav1d"), std::string::npos) << imageCodecVersions();
}

TEST(ImageCodec, EachCodecRoundTrips)
{
	const cv::Mat m = picture({ 64, 48 });
	for (ImageCodec c : kCodecs) {
		SCOPED_TRACE(toString(c));
		const Bytes b = encode(m, c);
		const auto d = decodeImage(b, {});
		ASSERT_TRUE(d.ok()) << toString(d.error());
		EXPECT_EQ(d->header, (ImageHeader{ c, 64, 48 }));
		ASSERT_EQ(d->bgr.size(), m.size());
		ASSERT_EQ(d->bgr.type(), CV_8UC3);
		/* Lossy at quality 80 on a smooth picture: close. Colours in the right channels (BGR, not RGB). */
		EXPECT_GT(psnr(m, d->bgr), c == ImageCodec::Png ? 99.0 : 25.0);
		const cv::Vec3b centre = d->bgr.at<cv::Vec3b>(24, 32);
		EXPECT_NEAR(centre[0], 20, 12);
		EXPECT_NEAR(centre[1], 200, 12);
		EXPECT_NEAR(centre[2], 90, 12);
	}
}

TEST(ImageCodec, EveryAvifEncoderMakesADecodableFile)
{
	const cv::Mat m = picture({ 48, 32 });
	for (AvifEncoder e : { AvifEncoder::Aom, AvifEncoder::Svt, AvifEncoder::Rav1e }) {
		SCOPED_TRACE(toString(e));
		ImageEncodeOptions o;
		o.codec = ImageCodec::Avif;
		o.avifEncoder = e;
		o.avifSpeed = 10;
		/* SVT-AV1 1.4 wants sizes of at least 64x64 and even: libavif reports that as an error, not a crash. */
		const cv::Mat in = e == AvifEncoder::Svt ? picture({ 64, 64 }) : m;
		auto r = encodeImage(in, o);
		ASSERT_TRUE(r.ok()) << toString(r.error());
		const auto d = decodeImage(*r, {});
		ASSERT_TRUE(d.ok()) << toString(d.error());
		EXPECT_GT(psnr(in, d->bgr), 25.0);
	}
}

TEST(ImageCodec, LowerQualityIsSmaller)
{
	const cv::Mat m = picture({ 128, 96 });
	for (ImageCodec c : { ImageCodec::Avif, ImageCodec::WebP, ImageCodec::Jpeg }) {
		SCOPED_TRACE(toString(c));
		EXPECT_LT(encode(m, c, 20).size(), encode(m, c, 90).size());
	}
}

TEST(ImageCodec, OverLimitsRefusedBeforeDecoding)
{
	const cv::Mat m = picture({ 64, 48 });
	for (ImageCodec c : kCodecs) {
		SCOPED_TRACE(toString(c));
		const Bytes b = encode(m, c);
		EXPECT_EQ(decodeImage(b, { 63, 4096, 1u << 20 }).error(), TextureDecodeError::OverLimits) << "width";
		EXPECT_EQ(decodeImage(b, { 4096, 47, 1u << 20 }).error(), TextureDecodeError::OverLimits) << "height";
		EXPECT_EQ(decodeImage(b, { 4096, 4096, 64 * 48 - 1 }).error(), TextureDecodeError::OverLimits) << "pixels";
		EXPECT_TRUE(decodeImage(b, { 64, 48, 64 * 48 }).ok()) << "exactly at the limits";
	}
}

TEST(ImageCodec, AvifBombRefusedBeforeDecoding)
{
	Bytes b = encode(picture({ 32, 24 }), ImageCodec::Avif);
	const std::size_t ispe = find(b, "ispe") - 4;
	putBe32(b, ispe + 12, 40000);
	putBe32(b, ispe + 16, 40000);
	EXPECT_EQ(decodeImage(b, {}).error(), TextureDecodeError::OverLimits);
}

TEST(ImageCodec, LyingAvifHeaderNeverDecodesToAnotherSize)
{
	/*
	 * The header says 16x12 or 64x48, the AV1 data is 32x24. libavif 0.11
	 * scales a picture whose AV1 size differs from its ispe to the ispe
	 * (read.c, avifImageScale): the header's size, never another one.
	 */
	Bytes a = encode(picture({ 32, 24 }), ImageCodec::Avif);
	const std::size_t ispe = find(a, "ispe") - 4;
	for (const cv::Size declared : { cv::Size(16, 12), cv::Size(64, 48) }) {
		putBe32(a, ispe + 12, static_cast<uint32_t>(declared.width));
		putBe32(a, ispe + 16, static_cast<uint32_t>(declared.height));
		const auto d = decodeImage(a, {});
		ASSERT_TRUE(d.ok()) << toString(d.error());
		EXPECT_EQ(d->bgr.size(), declared);
	}
	/*
	 * A small header over larger AV1 data (the bomb inside mdat): the AV1
	 * decoder gets the pixel limit too (libavif passes imageSizeLimit on as
	 * dav1d's frame_size_limit), so 32x24 data under a limit of 16x12 fails.
	 */
	putBe32(a, ispe + 12, 16);
	putBe32(a, ispe + 16, 12);
	EXPECT_EQ(decodeImage(a, { 16, 12, 16 * 12 }).error(), TextureDecodeError::DecodeFailed);
	EXPECT_TRUE(decodeImage(a, { 32, 24, 32 * 24 }).ok());
}

TEST(ImageCodec, LyingWebpHeaderNeverDecodesToAnotherSize)
{
	/* VP8's frame header is the size libwebp decodes at, so the peek reads the size the decoder will use. */
	Bytes w = encode(picture({ 32, 24 }), ImageCodec::WebP);
	/* RIFF(12), "VP8 " chunk header(8), frame tag(3), start code(3), width(2) LE. */
	ASSERT_EQ(std::string(w.begin() + 12, w.begin() + 16), "VP8 ");
	w[26] = 16, w[27] = 0;
	const auto d = decodeImage(w, {});
	if (d.ok())
		EXPECT_EQ(d->bgr.size(), cv::Size(16, 24));
	else
		EXPECT_EQ(d.error(), TextureDecodeError::DecodeFailed);
}

TEST(ImageCodec, TruncatedAndGarbageRefused)
{
	const cv::Mat m = picture({ 40, 30 });
	for (ImageCodec c : kCodecs) {
		SCOPED_TRACE(toString(c));
		const Bytes b = encode(m, c);
		for (std::size_t n : { std::size_t{ 0 }, std::size_t{ 5 }, b.size() / 2, b.size() - 1 })
			EXPECT_EQ(decodeImage(std::span<const uint8_t>(b.data(), n), {}).error(), TextureDecodeError::BadHeader)
				<< n;
	}
	/* A valid AVIF header over AV1 data that is noise: the decoder refuses, nothing else. */
	Bytes a = encode(picture({ 40, 30 }), ImageCodec::Avif);
	const std::size_t mdat = find(a, "mdat") + 4;
	for (std::size_t i = mdat; i < a.size(); ++i)
		a[i] = static_cast<uint8_t>(i * 37);
	EXPECT_EQ(decodeImage(a, {}).error(), TextureDecodeError::DecodeFailed);
}

TEST(ImageCodec, BadInputRefused)
{
	ImageEncodeOptions o;
	EXPECT_EQ(encodeImage(cv::Mat(), o).error(), ImageEncodeError::BadInput);
	EXPECT_EQ(encodeImage(cv::Mat(8, 8, CV_8UC1, cv::Scalar(1)), o).error(), ImageEncodeError::BadInput);
	o.quality = 101;
	EXPECT_EQ(encodeImage(picture({ 8, 8 }), o).error(), ImageEncodeError::BadInput);
	EXPECT_STREQ(toString(TextureDecodeError::OverLimits), "the header declares a picture over the limits");
}
