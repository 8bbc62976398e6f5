/* SPDX-License-Identifier: MIT */
/* YUYV, NV12 and MJPEG to BGR from hand-made byte fixtures: known colours, strides, every short buffer refused. */
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "facewire/common/pixel_format_conversion.h"

using namespace facewire::common;

namespace {

/* BT.601 limited-range YCbCr of pure colours, and the BGR they stand for. */
struct Yuv {
	uint8_t y, u, v;
};
constexpr Yuv kRed = { 81, 90, 240 };
constexpr Yuv kGreen = { 145, 54, 34 };
constexpr Yuv kBlue = { 41, 240, 110 };
/* Y = 235 is white only in limited range; full range would give 235 grey. */
constexpr Yuv kWhite = { 235, 128, 128 };
constexpr Yuv kBlack = { 16, 128, 128 };

const cv::Vec3b kBgrRed(0, 0, 255);
const cv::Vec3b kBgrGreen(0, 255, 0);
const cv::Vec3b kBgrBlue(255, 0, 0);
const cv::Vec3b kBgrWhite(255, 255, 255);
const cv::Vec3b kBgrBlack(0, 0, 0);

/* Bytes written in the padding at the end of each row; must never show. */
constexpr uint8_t kPadding = 0xaa;

::testing::AssertionResult near(const cv::Vec3b &got, const cv::Vec3b &want, int tolerance)
{
	for (int c = 0; c < 3; ++c) {
		if (std::abs(int(got[c]) - int(want[c])) > tolerance)
			return ::testing::AssertionFailure()
			       << "got (" << int(got[0]) << "," << int(got[1]) << "," << int(got[2]) << ") want ("
			       << int(want[0]) << "," << int(want[1]) << "," << int(want[2]) << ")";
	}
	return ::testing::AssertionSuccess();
}

/*
 * 4x2 YUYV, stride 12 (4 bytes of padding): row 0 red | blue, row 1
 * white | black. The buffer ends right after the last pixel of the last row.
 */
std::vector<uint8_t> yuyvFixture()
{
	const Yuv rows[2][2] = { { kRed, kBlue }, { kWhite, kBlack } };
	std::vector<uint8_t> b;
	for (int r = 0; r < 2; ++r) {
		for (const Yuv &c : rows[r]) {
			/* One macropixel: Y0 U Y1 V, both pixels the same colour. */
			b.insert(b.end(), { c.y, c.u, c.y, c.v });
		}
		if (r == 0)
			b.insert(b.end(), 4, kPadding);
	}
	return b;
}

/*
 * 4x4 NV12, stride 6: left half red, right half blue in rows 0-1, left
 * green, right white in rows 2-3. The UV plane follows the Y plane at
 * 6 * 4 bytes; the last UV row has no padding.
 */
std::vector<uint8_t> nv12Fixture()
{
	const Yuv blocks[2][2] = { { kRed, kBlue }, { kGreen, kWhite } };
	std::vector<uint8_t> b;
	for (int r = 0; r < 4; ++r) {
		const Yuv *row = blocks[r / 2];
		b.insert(b.end(), { row[0].y, row[0].y, row[1].y, row[1].y, kPadding, kPadding });
	}
	for (int r = 0; r < 2; ++r) {
		b.insert(b.end(), { blocks[r][0].u, blocks[r][0].v, blocks[r][1].u, blocks[r][1].v });
		if (r == 0)
			b.insert(b.end(), { kPadding, kPadding });
	}
	return b;
}

std::vector<uint8_t> jpegFixture(cv::Size size)
{
	cv::Mat bgr(size, CV_8UC3, cv::Scalar(kBgrRed));
	bgr(cv::Rect(size.width / 2, 0, size.width / 2, size.height)).setTo(cv::Scalar(kBgrBlue));
	std::vector<uint8_t> jpeg;
	EXPECT_TRUE(cv::imencode(".jpg", bgr, jpeg, { cv::IMWRITE_JPEG_QUALITY, 95 }));
	return jpeg;
}

} /* namespace */

TEST(PixelFormatConversion, FourccsMatchV4l2)
{
	EXPECT_EQ(kFourccYuyv, 0x56595559u);
	EXPECT_EQ(kFourccNv12, 0x3231564eu);
	EXPECT_EQ(kFourccMjpeg, 0x47504a4du);
	EXPECT_EQ(fourccName(kFourccMjpeg), "MJPG");
	EXPECT_EQ(fourccName(0x01020304u), "????");
}

TEST(PixelFormatConversion, YuyvKnownColoursWithStride)
{
	const std::vector<uint8_t> b = yuyvFixture();
	ASSERT_EQ(b.size(), 12u + 8u);
	auto r = yuyvToBgr({ b.data(), b.size(), 4, 2, 12 });
	ASSERT_TRUE(r.ok()) << conversionErrorName(r.error());
	const cv::Mat &m = *r;
	ASSERT_EQ(m.type(), CV_8UC3);
	ASSERT_EQ(m.size(), cv::Size(4, 2));
	for (int x = 0; x < 2; ++x) {
		EXPECT_TRUE(near(m.at<cv::Vec3b>(0, x), kBgrRed, 3)) << x;
		EXPECT_TRUE(near(m.at<cv::Vec3b>(0, x + 2), kBgrBlue, 3)) << x;
		EXPECT_TRUE(near(m.at<cv::Vec3b>(1, x), kBgrWhite, 2)) << x;
		EXPECT_TRUE(near(m.at<cv::Vec3b>(1, x + 2), kBgrBlack, 2)) << x;
	}
}

TEST(PixelFormatConversion, YuyvPackedRowsWhenStrideIsZero)
{
	std::vector<uint8_t> b;
	for (int i = 0; i < 4; ++i)
		b.insert(b.end(), { kGreen.y, kGreen.u, kGreen.y, kGreen.v });
	auto r = yuyvToBgr({ b.data(), b.size(), 4, 2, 0 });
	ASSERT_TRUE(r.ok());
	for (int y = 0; y < 2; ++y)
		for (int x = 0; x < 4; ++x)
			EXPECT_TRUE(near(r->at<cv::Vec3b>(y, x), kBgrGreen, 3));
}

TEST(PixelFormatConversion, YuyvEveryShortBufferRefused)
{
	const std::vector<uint8_t> b = yuyvFixture();
	for (std::size_t n = 0; n < b.size(); ++n) {
		/* A copy of exactly n bytes: a read past it would be a read past the buffer. */
		const std::vector<uint8_t> cut(b.begin(), b.begin() + static_cast<long>(n));
		auto r = yuyvToBgr({ cut.data(), cut.size(), 4, 2, 12 });
		ASSERT_FALSE(r.ok()) << n;
		EXPECT_EQ(r.error(), ConversionError::ShortBuffer) << n;
	}
}

TEST(PixelFormatConversion, YuyvBadGeometryAndStride)
{
	const std::vector<uint8_t> b(64, 128);
	EXPECT_EQ(yuyvToBgr({ b.data(), b.size(), 3, 2, 0 }).error(), ConversionError::BadGeometry);
	EXPECT_EQ(yuyvToBgr({ b.data(), b.size(), 0, 2, 0 }).error(), ConversionError::BadGeometry);
	EXPECT_EQ(yuyvToBgr({ b.data(), b.size(), 4, -1, 0 }).error(), ConversionError::BadGeometry);
	EXPECT_EQ(yuyvToBgr({ b.data(), b.size(), 4, 2, 6 }).error(), ConversionError::BadStride);
	EXPECT_EQ(yuyvToBgr({ nullptr, 0, 4, 2, 0 }).error(), ConversionError::ShortBuffer);
}

TEST(PixelFormatConversion, Nv12KnownColoursWithStride)
{
	const std::vector<uint8_t> b = nv12Fixture();
	ASSERT_EQ(b.size(), 6u * 4 + 6 + 4);
	auto r = nv12ToBgr(RawImage{ b.data(), b.size(), 4, 4, 6 });
	ASSERT_TRUE(r.ok()) << conversionErrorName(r.error());
	const cv::Mat &m = *r;
	ASSERT_EQ(m.size(), cv::Size(4, 4));
	for (int y = 0; y < 2; ++y) {
		for (int x = 0; x < 2; ++x) {
			EXPECT_TRUE(near(m.at<cv::Vec3b>(y, x), kBgrRed, 3)) << y << "," << x;
			EXPECT_TRUE(near(m.at<cv::Vec3b>(y, x + 2), kBgrBlue, 3)) << y << "," << x;
			EXPECT_TRUE(near(m.at<cv::Vec3b>(y + 2, x), kBgrGreen, 3)) << y << "," << x;
			EXPECT_TRUE(near(m.at<cv::Vec3b>(y + 2, x + 2), kBgrWhite, 2)) << y << "," << x;
		}
	}
}

TEST(PixelFormatConversion, Nv12SeparatePlanes)
{
	const std::vector<uint8_t> y(4 * 2, kBlue.y);
	const std::vector<uint8_t> uv = { kBlue.u, kBlue.v, kBlue.u, kBlue.v };
	auto r = nv12ToBgr(RawImage{ y.data(), y.size(), 4, 2, 4 }, uv.data(), uv.size());
	ASSERT_TRUE(r.ok());
	EXPECT_TRUE(near(r->at<cv::Vec3b>(1, 3), kBgrBlue, 3));
	EXPECT_EQ(nv12ToBgr(RawImage{ y.data(), y.size(), 4, 2, 4 }, uv.data(), 3).error(),
		  ConversionError::ShortBuffer);
}

TEST(PixelFormatConversion, Nv12EveryShortBufferRefused)
{
	const std::vector<uint8_t> b = nv12Fixture();
	for (std::size_t n = 0; n < b.size(); ++n) {
		const std::vector<uint8_t> cut(b.begin(), b.begin() + static_cast<long>(n));
		auto r = nv12ToBgr(RawImage{ cut.data(), cut.size(), 4, 4, 6 });
		ASSERT_FALSE(r.ok()) << n;
		EXPECT_EQ(r.error(), ConversionError::ShortBuffer) << n;
	}
}

TEST(PixelFormatConversion, Nv12NeedsEvenSize)
{
	const std::vector<uint8_t> b(64, 128);
	EXPECT_EQ(nv12ToBgr(RawImage{ b.data(), b.size(), 4, 3, 0 }).error(), ConversionError::BadGeometry);
	EXPECT_EQ(nv12ToBgr(RawImage{ b.data(), b.size(), 5, 4, 0 }).error(), ConversionError::BadGeometry);
	EXPECT_EQ(nv12ToBgr(RawImage{ b.data(), b.size(), 4, 4, 3 }).error(), ConversionError::BadStride);
}

TEST(PixelFormatConversion, MjpegDecodesToKnownColours)
{
	const std::vector<uint8_t> jpeg = jpegFixture({ 32, 16 });
	auto r = mjpegToBgr({ jpeg.data(), jpeg.size(), 32, 16, 0 });
	ASSERT_TRUE(r.ok()) << conversionErrorName(r.error());
	ASSERT_EQ(r->type(), CV_8UC3);
	/* Away from the edge, where chroma subsampling blurs the two halves. */
	EXPECT_TRUE(near(r->at<cv::Vec3b>(8, 4), kBgrRed, 12));
	EXPECT_TRUE(near(r->at<cv::Vec3b>(8, 27), kBgrBlue, 12));
}

TEST(PixelFormatConversion, MjpegErrors)
{
	const std::vector<uint8_t> jpeg = jpegFixture({ 32, 16 });
	EXPECT_EQ(mjpegToBgr({ jpeg.data(), jpeg.size(), 64, 48, 0 }).error(), ConversionError::SizeMismatch);
	const std::vector<uint8_t> garbage(200, 0x5a);
	EXPECT_EQ(mjpegToBgr({ garbage.data(), garbage.size(), 32, 16, 0 }).error(), ConversionError::DecodeFailed);
	EXPECT_EQ(mjpegToBgr({ jpeg.data(), 3, 32, 16, 0 }).error(), ConversionError::ShortBuffer);
	EXPECT_EQ(mjpegToBgr({ nullptr, 0, 32, 16, 0 }).error(), ConversionError::ShortBuffer);
}

TEST(PixelFormatConversion, DispatchByFourcc)
{
	const std::vector<uint8_t> b = yuyvFixture();
	auto r = convertToBgr(kFourccYuyv, { b.data(), b.size(), 4, 2, 12 });
	ASSERT_TRUE(r.ok());
	EXPECT_TRUE(near(r->at<cv::Vec3b>(0, 0), kBgrRed, 3));
	EXPECT_EQ(convertToBgr(makeFourcc('R', 'G', 'B', '3'), { b.data(), b.size(), 4, 2, 0 }).error(),
		  ConversionError::UnsupportedFormat);
}

TEST(PixelFormatConversion, OutputOwnsItsPixels)
{
	std::vector<uint8_t> b = yuyvFixture();
	auto r = yuyvToBgr({ b.data(), b.size(), 4, 2, 12 });
	ASSERT_TRUE(r.ok());
	std::fill(b.begin(), b.end(), 0);
	EXPECT_TRUE(near(r->at<cv::Vec3b>(0, 0), kBgrRed, 3));
}
