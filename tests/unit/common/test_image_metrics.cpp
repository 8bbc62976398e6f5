/* SPDX-License-Identifier: MIT */
/* MSE1/4/9, PSNR, SSIM, grey and luma conversion against hand-computed values. */
#include <cmath>
#include <cstdint>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "facewire/common/image_metrics.h"

using namespace facewire::common;

namespace {

cv::Mat bgrPixel(int r, int g, int b)
{
	return cv::Mat(1, 1, CV_8UC3, cv::Scalar(b, g, r));
}

int greyOf(int r, int g, int b) { return toGrey(bgrPixel(r, g, b)).at<std::uint8_t>(0, 0); }
int lumaOf(int r, int g, int b) { return toLuma(bgrPixel(r, g, b)).at<std::uint8_t>(0, 0); }

/*
 * a, and b = a + d with
 *   d =  1 -1  2  0
 *        0  2 -2  4
 *        3  0  0 -3
 *       -1  1  3  1
 */
cv::Mat matA()
{
	return (cv::Mat_<std::uint8_t>(4, 4) << 10, 20, 30, 40,
		50, 60, 70, 80,
		90, 100, 110, 120,
		130, 140, 150, 160);
}

cv::Mat matB()
{
	return (cv::Mat_<std::uint8_t>(4, 4) << 11, 19, 32, 40,
		50, 62, 68, 84,
		93, 100, 110, 117,
		129, 141, 153, 161);
}

/* A deterministic pattern that Python can rebuild (scikit-image cross-check). */
cv::Mat pattern(int which)
{
	cv::Mat m(32, 32, CV_8UC1);
	for (int y = 0; y < 32; ++y)
		for (int x = 0; x < 32; ++x) {
			int v = 0;
			if (which == 0)
				v = (x * 7 + y * 13) % 256;
			else if (which == 1)
				v = (x * x + 3 * y) % 256;
			else
				v = std::clamp((x * 7 + y * 13) % 256 + (x * 5 + y * 3) % 11 - 5, 0, 255);
			m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(v);
		}
	return m;
}

cv::Mat noisy(const cv::Mat &src, double sigma, int seed)
{
	cv::Mat noise(src.size(), CV_16SC1);
	cv::RNG rng(seed);
	rng.fill(noise, cv::RNG::NORMAL, 0, sigma);
	cv::Mat wide, out;
	src.convertTo(wide, CV_16SC1);
	wide += noise;
	wide.convertTo(out, CV_8UC1);
	return out;
}

cv::Mat gradient(int size)
{
	cv::Mat m(size, size, CV_8UC1);
	for (int y = 0; y < size; ++y)
		for (int x = 0; x < size; ++x)
			m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>((x * 3 + y * 2) % 256);
	return m;
}

} /* namespace */

TEST(ImageMetrics, GreyRoundsLikeRgb2gray)
{
	/* 0.298936021293775 * 255 = 76.2287 -> 76 */
	EXPECT_EQ(greyOf(255, 0, 0), 76);
	/* 0.587043074451121 * 255 = 149.696 -> 150 */
	EXPECT_EQ(greyOf(0, 255, 0), 150);
	/* 0.114020904255103 * 255 = 29.075 -> 29 */
	EXPECT_EQ(greyOf(0, 0, 255), 29);
	/* The coefficients sum to 1 - 1e-15: 254.9999999999997 -> 255, 0.99999 -> 1. */
	EXPECT_EQ(greyOf(255, 255, 255), 255);
	EXPECT_EQ(greyOf(1, 1, 1), 1);
	/* 29.8936 + 88.0565 + 22.8042 = 140.754 -> 141 */
	EXPECT_EQ(greyOf(100, 150, 200), 141);
	/* 3.5872 + 19.9595 + 6.3852 = 29.932 -> 30 */
	EXPECT_EQ(greyOf(12, 34, 56), 30);

	const cv::Mat grey(2, 2, CV_8UC1, cv::Scalar(7));
	EXPECT_EQ(toGrey(grey).data, grey.data);
	EXPECT_TRUE(toGrey(cv::Mat(2, 2, CV_16UC1)).empty());
}

TEST(ImageMetrics, LumaIsLimitedRangeBt601)
{
	EXPECT_EQ(lumaOf(0, 0, 0), 16);
	EXPECT_EQ(lumaOf(255, 255, 255), 235);
	/* 16 + 65.481 = 81.481 -> 81 */
	EXPECT_EQ(lumaOf(255, 0, 0), 81);
	/* 16 + 128.553 = 144.553 -> 145 */
	EXPECT_EQ(lumaOf(0, 255, 0), 145);
	/* 16 + 24.966 = 40.966 -> 41 */
	EXPECT_EQ(lumaOf(0, 0, 255), 41);
	/*
	 * (22, 206, 0): 16 + (1440582 + 26481918) / 255000 = 125.5 exactly; a
	 * double computation lands on 125.49999999999999, the integer one rounds
	 * up, as ffmpeg's swscale does for this pixel (checked with ffmpeg 5.1).
	 */
	EXPECT_EQ(lumaOf(22, 206, 0), 126);
}

TEST(ImageMetrics, Mse1OfHandExample)
{
	/* sum d^2 = (1+1+4+0) + (0+4+4+16) + (9+0+0+9) + (1+1+9+1) = 60; 60/16 */
	EXPECT_DOUBLE_EQ(mse(matA(), matB()), 3.75);
	EXPECT_DOUBLE_EQ(mse(matB(), matA()), 3.75);
	EXPECT_DOUBLE_EQ(mse(matA(), matA()), 0.0);
	EXPECT_DOUBLE_EQ(mseBlockMeans(matA(), matB(), 1), 3.75);
}

TEST(ImageMetrics, Mse4OfHandExample)
{
	/*
	 * 2x2 tile sums of d: TL 1-1+0+2 = 2, TR 2+0-2+4 = 4, BL 3+0-1+1 = 3,
	 * BR 0-3+3+1 = 1; means 0.5 1 0.75 0.25; squares 0.25 1 0.5625 0.0625;
	 * MSE4 = 1.875 / 4.
	 */
	EXPECT_DOUBLE_EQ(mseBlockMeans(matA(), matB(), 2), 0.46875);
}

TEST(ImageMetrics, Mse9DropsPartialTiles)
{
	/*
	 * Only the top-left 3x3 tile fits in 4x4: d sums to 1-1+2+0+2-2+3+0+0 = 5,
	 * mean 5/9, MSE9 = 25/81.
	 */
	EXPECT_DOUBLE_EQ(mseBlockMeans(matA(), matB(), 3), 25.0 / 81.0);
	EXPECT_TRUE(std::isnan(mseBlockMeans(matA(), matB(), 5)));
	EXPECT_TRUE(std::isnan(mseBlockMeans(matA(), matB(), 0)));
}

TEST(ImageMetrics, MseOverChannels)
{
	/* One pixel, channel differences 3, 0, -6: (9 + 0 + 36) / 3 = 15. */
	const cv::Mat a(1, 1, CV_8UC3, cv::Scalar(10, 20, 30));
	const cv::Mat b(1, 1, CV_8UC3, cv::Scalar(13, 20, 24));
	EXPECT_DOUBLE_EQ(mse(a, b), 15.0);

	/*
	 * 2x2 colour tiles keep channels apart: blue differs by +4 in one pixel
	 * only (tile mean 1), green by +2 everywhere (mean 2), red not at all:
	 * (1 + 4 + 0) / 3.
	 */
	cv::Mat c(2, 2, CV_8UC3, cv::Scalar(50, 50, 50));
	cv::Mat d(2, 2, CV_8UC3, cv::Scalar(50, 52, 50));
	d.at<cv::Vec3b>(1, 1)[0] = 54;
	EXPECT_DOUBLE_EQ(mseBlockMeans(c, d, 2), 5.0 / 3.0);
}

TEST(ImageMetrics, MismatchGivesNan)
{
	EXPECT_TRUE(std::isnan(mse(matA(), cv::Mat(3, 4, CV_8UC1))));
	EXPECT_TRUE(std::isnan(mse(matA(), cv::Mat(4, 4, CV_8UC3))));
	EXPECT_TRUE(std::isnan(psnr(cv::Mat(), cv::Mat())));
	EXPECT_TRUE(std::isnan(ssim(matA(), matB())));
}

TEST(ImageMetrics, Psnr)
{
	/* 10 log10(65025 / 3.75) = 10 log10(17340) = 42.3905 */
	EXPECT_NEAR(psnr(matA(), matB()), 42.390490931401914, 1e-9);
	EXPECT_NEAR(psnrFromMse(65025.0), 0.0, 1e-12);
	EXPECT_NEAR(psnrFromMse(1.0), 48.130803608679102, 1e-9);
	EXPECT_NEAR(psnrFromMse(1.0, 1.0), 0.0, 1e-12);
	EXPECT_DOUBLE_EQ(psnr(matA(), matA()), 100.0);
	EXPECT_DOUBLE_EQ(psnrFromMse(1e-20), 100.0);
}

TEST(ImageMetrics, SsimOfIdenticalImagesIsOne)
{
	const cv::Mat a = gradient(40);
	EXPECT_NEAR(ssim(a, a), 1.0, 1e-12);
}

TEST(ImageMetrics, SsimOfFlatImagesIsTheLuminanceTerm)
{
	/*
	 * Flat 100 against flat 110: both variances and the covariance are 0, so
	 * SSIM = (2 100 110 + C1) / (100^2 + 110^2 + C1) with C1 = 2.55^2 = 6.5025:
	 * 22006.5025 / 22106.5025 = 0.995476444.
	 */
	const cv::Mat a(16, 16, CV_8UC1, cv::Scalar(100));
	const cv::Mat b(16, 16, CV_8UC1, cv::Scalar(110));
	EXPECT_NEAR(ssim(a, b), 22006.5025 / 22106.5025, 1e-5);
}

TEST(ImageMetrics, SsimMatchesScikitImage)
{
	/*
	 * skimage.metrics.structural_similarity(a, b, gaussian_weights=True,
	 * sigma=1.5, use_sample_covariance=False, data_range=255) on the same
	 * patterns built with numpy.
	 */
	EXPECT_NEAR(ssim(pattern(0), pattern(1)), 0.11374602876400007, 1e-4);
	EXPECT_NEAR(ssim(pattern(0), pattern(2)), 0.9938422171537902, 1e-4);
}

TEST(ImageMetrics, SsimIsSymmetricAndFallsWithNoise)
{
	const cv::Mat a = gradient(64);
	const cv::Mat light = noisy(a, 3.0, 1), heavy = noisy(a, 20.0, 2);
	EXPECT_NEAR(ssim(a, light), ssim(light, a), 1e-6);
	const double sLight = ssim(a, light), sHeavy = ssim(a, heavy);
	EXPECT_LT(sLight, 1.0);
	EXPECT_GT(sLight, sHeavy);
	EXPECT_GT(sHeavy, 0.0);
}

TEST(ImageMetrics, CompareFramesOfKnownDifference)
{
	/* Grey 100 everywhere, output brighter by 8 in every channel. */
	const cv::Mat in(32, 32, CV_8UC3, cv::Scalar(100, 100, 100));
	cv::Mat out = in.clone();
	out(cv::Rect(8, 8, 8, 8)) += cv::Scalar(8, 8, 8);

	const FrameMetrics m = compareFrames(in, out, cv::Rect(8, 8, 16, 16));
	/* 64 of 1024 pixels differ by 8 in grey (rgb2gray is linear and sums to ~1). */
	EXPECT_DOUBLE_EQ(m.mse1, 64.0 * 64.0 / 1024.0);
	/* The 8x8 square is tile-aligned for 2x2 tiles: every changed tile has mean 8. */
	EXPECT_DOUBLE_EQ(m.mse4, 16.0 * 64.0 / 256.0);
	/* RGB: same squares in all three channels. */
	EXPECT_NEAR(m.psnrDb, psnrFromMse(4.0), 1e-9);
	/* Face box 16x16 = 256 pixels holds all 64 changed ones. */
	EXPECT_NEAR(m.psnrFaceDb, psnrFromMse(64.0 * 64.0 / 256.0), 1e-9);
	/*
	 * Luma of grey g is 16 + 219 g / 255: 100 -> 101.88 -> 102, 108 ->
	 * 108.75 -> 109, a step of 7.
	 */
	EXPECT_NEAR(m.psnrYDb, psnrFromMse(49.0 * 64.0 / 1024.0), 1e-9);
	EXPECT_NEAR(m.psnrFaceYDb, psnrFromMse(49.0 * 64.0 / 256.0), 1e-9);
	EXPECT_LT(m.ssim, 1.0);
	/* Levels 3 (100) and 3 (108): the GLCM does not see this change. */
	EXPECT_DOUBLE_EQ(m.dEnergy, 0.0);
	EXPECT_DOUBLE_EQ(m.dContrast, 0.0);
}

TEST(ImageMetrics, CompareFramesFaceBoxClipping)
{
	const cv::Mat in(20, 20, CV_8UC3, cv::Scalar(10, 20, 30));
	cv::Mat out = in.clone();
	out.at<cv::Vec3b>(0, 0) = cv::Vec3b(13, 20, 30);

	/* Box hanging off the top-left corner keeps the 5x5 pixels inside. */
	const FrameMetrics m = compareFrames(in, out, cv::Rect(-5, -5, 10, 10));
	EXPECT_NEAR(m.psnrFaceDb, psnrFromMse(9.0 / (25.0 * 3.0)), 1e-9);

	const FrameMetrics outside = compareFrames(in, out, cv::Rect(100, 100, 10, 10));
	EXPECT_TRUE(std::isnan(outside.psnrFaceDb));
	EXPECT_TRUE(std::isnan(outside.psnrFaceYDb));
	EXPECT_FALSE(std::isnan(outside.psnrDb));
}

TEST(ImageMetrics, ReferenceFrameOverloadAgrees)
{
	cv::Mat in(48, 48, CV_8UC3), out(48, 48, CV_8UC3);
	cv::RNG rng(7);
	rng.fill(in, cv::RNG::UNIFORM, 0, 256);
	rng.fill(out, cv::RNG::UNIFORM, 0, 256);
	const cv::Rect box(4, 6, 30, 20);
	const FrameMetrics a = compareFrames(in, out, box);
	const FrameMetrics b = compareFrames(makeReferenceFrame(in), out, box);
	EXPECT_EQ(a.mse1, b.mse1);
	EXPECT_EQ(a.mse9, b.mse9);
	EXPECT_EQ(a.dCorrelation, b.dCorrelation);
	EXPECT_EQ(a.psnrFaceYDb, b.psnrFaceYDb);
	EXPECT_EQ(a.ssim, b.ssim);
	EXPECT_GT(a.dContrast, 0.0);

	const FrameMetrics bad = compareFrames(in, cv::Mat(10, 10, CV_8UC3), box);
	EXPECT_TRUE(std::isnan(bad.mse1));
	EXPECT_TRUE(std::isnan(bad.ssim));
}
