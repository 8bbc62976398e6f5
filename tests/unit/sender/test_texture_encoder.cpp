/* SPDX-License-Identifier: MIT */
/* encodeTexture: within budget when any rung fits, full quality when there is no budget. */
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/sender/texture_encoder.h"

using namespace facewire::sender;

namespace {

/* Detail at every scale, like a face in a room: gradients, edges and noise. */
cv::Mat busyFrame()
{
	cv::Mat img(512, 512, CV_8UC3);
	cv::RNG rng(4);
	rng.fill(img, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(255));
	cv::GaussianBlur(img, img, cv::Size(0, 0), 1.2);
	for (int i = 0; i < 40; i++)
		cv::circle(img, cv::Point(rng.uniform(0, 512), rng.uniform(0, 512)), rng.uniform(5, 80),
			   cv::Scalar(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255)), 2);
	return img;
}

} /* namespace */

TEST(TextureEncoder, BudgetFromTheLinkRate)
{
	EXPECT_EQ(textureBudget(0), 0u);
	EXPECT_EQ(textureBudget(16), 3000u); /* half of 3 s at 2000 B/s */
	EXPECT_EQ(textureBudget(64, 2.0), 8000u);
}

TEST(TextureEncoder, NoBudgetKeepsSizeAndQuality)
{
	const cv::Mat img = busyFrame();
	const EncodedTexture t = encodeTexture(img, 85, 0);
	EXPECT_EQ(t.size, img.size());
	EXPECT_EQ(t.quality, 85);
	std::vector<uint8_t> plain;
	cv::imencode(".jpg", img, plain, { cv::IMWRITE_JPEG_QUALITY, 85 });
	EXPECT_EQ(t.jpeg, plain);
}

TEST(TextureEncoder, FitsShrinkingBudgetsWithSmallerPictures)
{
	const cv::Mat img = busyFrame();
	const std::size_t full = encodeTexture(img, 85, 0).jpeg.size();
	int lastArea = img.cols * img.rows + 1;
	for (std::size_t budget : { full / 2, full / 4, full / 8, full / 16 }) {
		const EncodedTexture t = encodeTexture(img, 85, budget);
		EXPECT_LE(t.jpeg.size(), budget) << budget;
		/* The largest picture that fits at a good quality, not a small sharp one. */
		EXPECT_GE(t.quality, 30) << budget;
		/* Same shape, never larger than the frame, and it decodes. */
		EXPECT_EQ(t.size.width * img.rows, t.size.height * img.cols);
		EXPECT_LE(t.size.area(), lastArea);
		lastArea = t.size.area();
		const cv::Mat back = cv::imdecode(t.jpeg, cv::IMREAD_COLOR);
		EXPECT_EQ(back.size(), t.size);
	}
	EXPECT_LT(lastArea, img.cols * img.rows);
	/* A budget nothing fits: the smallest rung, still a picture. */
	const EncodedTexture tiny = encodeTexture(img, 85, 10);
	EXPECT_EQ(tiny.size, cv::Size(128, 128));
	EXPECT_FALSE(tiny.jpeg.empty());
}
