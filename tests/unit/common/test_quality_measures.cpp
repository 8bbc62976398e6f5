/* SPDX-License-Identifier: MIT */
/* GMSD, BRISQUE and the landmark errors on cases with a known answer. */
#include <cmath>
#include <filesystem>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/quality/qualitygmsd.hpp>

#include "facewire/common/image_metrics.h"
#include "facewire/common/quality_measures.h"

using namespace facewire::common;

namespace {

/* Debian's python3-skimage photo, a natural image with a face. */
const char *kPhoto = "/usr/lib/python3/dist-packages/skimage/data/astronaut.png";

/* a(y, x) = (37 x + 91 y + 13 x y) mod 256: a deterministic, busy test pattern. */
cv::Mat pattern(int rows, int cols)
{
	cv::Mat m(rows, cols, CV_8UC1);
	for (int y = 0; y < rows; ++y)
		for (int x = 0; x < cols; ++x)
			m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>((37 * x + 91 * y + 13 * x * y) % 256);
	return m;
}

/* Content moved one pixel left, the last column repeated. */
cv::Mat shiftLeft(const cv::Mat &m)
{
	cv::Mat out = m.clone();
	m.colRange(1, m.cols).copyTo(out.colRange(0, m.cols - 1));
	m.col(m.cols - 1).copyTo(out.col(m.cols - 1));
	return out;
}

cv::Mat photoLuma()
{
	const cv::Mat bgr = cv::imread(kPhoto, cv::IMREAD_COLOR);
	return bgr.empty() ? cv::Mat() : toLuma(bgr);
}

} /* namespace */

TEST(Gmsd, IdenticalImagesGiveZero)
{
	const cv::Mat a = pattern(32, 40);
	EXPECT_EQ(gmsd(a, a), 0.0);
}

/*
 * Known answers from a numpy transcription of Xue et al.'s GMSD.m (MATLAB
 * conv2 'same' written out, std with N - 1), run on the same patterns.
 */
TEST(Gmsd, MatchesTheReferenceTranscription)
{
	const cv::Mat a = pattern(8, 10);
	EXPECT_NEAR(gmsd(a, shiftLeft(a)), 0.030278224603426, 1e-12);
	EXPECT_NEAR(gmsd(a, cv::Mat::zeros(a.size(), a.type())), 0.126517824208535, 1e-12);
	/* Odd sizes: the 2x2 mean pads the last row and column with zeros. */
	const cv::Mat c = pattern(7, 9);
	cv::Mat inverted = 255 - c;
	EXPECT_NEAR(gmsd(c, inverted), 0.056362869652211, 1e-12);
}

TEST(Gmsd, AgreesWithOpenCvUpToItsPopulationStd)
{
	const cv::Mat a = pattern(64, 80);
	cv::Mat b;
	cv::GaussianBlur(a, b, cv::Size(5, 5), 1.2);
	const double ours = gmsd(a, b);
	const double opencv = cv::quality::QualityGMSD::compute(a, b, cv::noArray())[0];
	const double n = (64 / 2) * (80 / 2);
	EXPECT_GT(ours, 0.01);
	EXPECT_NEAR(ours * std::sqrt((n - 1) / n), opencv, 1e-4 * opencv);
}

TEST(Gmsd, ShiftIsSmallBlurIsLarger)
{
	const cv::Mat photo = photoLuma();
	if (photo.empty())
		GTEST_SKIP() << kPhoto << " missing (python3-skimage)";
	cv::Mat blurred;
	cv::GaussianBlur(photo, blurred, cv::Size(0, 0), 3.0);
	const double shifted = gmsd(photo, shiftLeft(photo));
	const double blur = gmsd(photo, blurred);
	EXPECT_GT(shifted, 0.0);
	EXPECT_LT(shifted, 0.15);
	EXPECT_GT(blur, shifted);
	/* BGR input is scored on its luma, the same numbers. */
	const cv::Mat bgr = cv::imread(kPhoto, cv::IMREAD_COLOR);
	cv::Mat bgrBlurred;
	cv::GaussianBlur(bgr, bgrBlurred, cv::Size(0, 0), 3.0);
	EXPECT_NEAR(gmsd(bgr, bgrBlurred), gmsd(toLuma(bgr), toLuma(bgrBlurred)), 1e-12);
}

TEST(Gmsd, ReferenceReuseGivesTheSameValue)
{
	const cv::Mat a = pattern(30, 44), b = shiftLeft(a);
	EXPECT_DOUBLE_EQ(gmsd(makeGmsdReference(a), b), gmsd(a, b));
}

TEST(Gmsd, MismatchedOrTinyImagesGiveNaN)
{
	EXPECT_TRUE(std::isnan(gmsd(pattern(8, 10), pattern(8, 12))));
	EXPECT_TRUE(std::isnan(gmsd(pattern(3, 3), pattern(3, 3))));
	EXPECT_TRUE(std::isnan(gmsd(cv::Mat(), cv::Mat())));
}

TEST(Brisque, BlurredPhotoScoresWorseThanTheSharpOne)
{
	const cv::Mat bgr = cv::imread(kPhoto, cv::IMREAD_COLOR);
	if (bgr.empty())
		GTEST_SKIP() << kPhoto << " missing (python3-skimage)";
	auto scorer = BrisqueScorer::create();
	if (!scorer)
		GTEST_SKIP() << scorer.error();
	cv::Mat blurred;
	cv::GaussianBlur(bgr, blurred, cv::Size(0, 0), 3.0);
	const double sharp = (*scorer)->score(bgr);
	const double blur = (*scorer)->score(blurred);
	EXPECT_TRUE(std::isfinite(sharp));
	EXPECT_GT(blur, sharp + 10.0) << "sharp " << sharp << ", blurred " << blur;
	/* Deterministic: the same image scores the same. */
	EXPECT_EQ((*scorer)->score(bgr), sharp);
}

TEST(Brisque, MissingModelIsAnError)
{
	auto scorer = BrisqueScorer::create("/nonexistent/model.yml", kBrisqueRangePath);
	ASSERT_FALSE(scorer);
	EXPECT_NE(scorer.error().find("/nonexistent/model.yml"), std::string::npos);
}

TEST(Brisque, EmptyImageIsNaN)
{
	auto scorer = BrisqueScorer::create();
	if (!scorer)
		GTEST_SKIP() << scorer.error();
	EXPECT_TRUE(std::isnan((*scorer)->score(cv::Mat())));
}

namespace {

/* Eyes 100 px apart: eye contours centred on (100, 100) and (200, 100). */
FeatureVector face()
{
	FeatureVector fv{};
	for (std::size_t i = 0; i < kFeaturePointCount; ++i)
		fv[i] = Point(150.0f + static_cast<float>(i), 150.0f);
	for (std::size_t i = 36; i < 42; ++i)
		fv[i] = Point(100.0f + (i % 2 ? 5.0f : -5.0f), 100.0f);
	for (std::size_t i = 42; i < 48; ++i)
		fv[i] = Point(200.0f + (i % 2 ? 5.0f : -5.0f), 100.0f);
	fv[kIrisLeft] = Point(100.0f, 100.0f);
	fv[kIrisRight] = Point(200.0f, 100.0f);
	return fv;
}

} /* namespace */

TEST(LandmarkError, InPercentOfTheInterOcularDistance)
{
	const FeatureVector ref = face();
	ASSERT_FLOAT_EQ(interOcularDistance(ref), 100.0f);
	EXPECT_EQ(landmarkErrorIod(ref, ref), 0.0);
	EXPECT_EQ(irisErrorIod(ref, ref), 0.0);

	/* Every point 3 px right and 4 px down: 5 px = 5% of the IOD. */
	FeatureVector moved = ref;
	for (auto &p : moved)
		p += Point(3.0f, 4.0f);
	EXPECT_NEAR(landmarkErrorIod(ref, moved), 5.0, 1e-9);
	EXPECT_NEAR(irisErrorIod(ref, moved), 5.0, 1e-9);

	/* Gaze alone: the irises 10 px to the side, the 68 landmarks in place. */
	FeatureVector gaze = ref;
	gaze[kIrisLeft].x += 10.0f;
	gaze[kIrisRight].x += 10.0f;
	EXPECT_EQ(landmarkErrorIod(ref, gaze), 0.0);
	EXPECT_NEAR(irisErrorIod(ref, gaze), 10.0, 1e-9);

	/* One iris only: the mean of the two eyes. */
	gaze[kIrisRight] = ref[kIrisRight];
	EXPECT_NEAR(irisErrorIod(ref, gaze), 5.0, 1e-9);
}

TEST(LandmarkError, DegenerateFaceIsNaN)
{
	const FeatureVector zero{};
	EXPECT_TRUE(std::isnan(landmarkErrorIod(zero, face())));
}

TEST(Percentile, LinearBetweenClosestRanks)
{
	const std::vector<double> v = { 4, 1, 3, 2, 5 };
	EXPECT_DOUBLE_EQ(percentile(v, 0), 1.0);
	EXPECT_DOUBLE_EQ(percentile(v, 50), 3.0);
	EXPECT_DOUBLE_EQ(percentile(v, 100), 5.0);
	EXPECT_DOUBLE_EQ(percentile(v, 95), 4.8); /* numpy.percentile([1..5], 95) */
	EXPECT_DOUBLE_EQ(percentile({ 1.0, std::nan(""), 3.0 }, 50), 2.0);
	EXPECT_TRUE(std::isnan(percentile({}, 50)));
}
