/* SPDX-License-Identifier: MIT */
/* encodeTexture: within budget when any rung fits, full quality when there is no budget. */
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/image_codec.h"
#include "facewire/common/image_metrics.h"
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

/* ---- Any format ---- */

namespace {

using facewire::common::ImageCodec;

/* The PSNR a receiver would see over `region`: decode, scale up bicubic, compare. */
double receivedPsnr(const cv::Mat &frame, const TextureImage &t, cv::Rect region)
{
	auto d = facewire::common::decodeImage(t.bytes, {});
	EXPECT_TRUE(d.ok());
	if (!d)
		return 0;
	cv::Mat up = d->bgr;
	if (up.size() != frame.size())
		cv::resize(d->bgr, up, frame.size(), 0, 0, cv::INTER_CUBIC);
	return facewire::common::psnr(frame(region), up(region));
}

} /* namespace */

TEST(TextureEncoder, FormatNames)
{
	for (TextureFormat f : { TextureFormat::Auto, TextureFormat::Avif, TextureFormat::Webp, TextureFormat::Jpeg })
		EXPECT_EQ(parseTextureFormat(toString(f)), f);
	EXPECT_FALSE(parseTextureFormat("png").has_value());
	EXPECT_FALSE(parseTextureFormat("AVIF").has_value());
	/* Debian's libavif encodes with aom: auto is AVIF here. */
	EXPECT_EQ(resolveTextureFormat(TextureFormat::Auto), ImageCodec::Avif);
	EXPECT_EQ(resolveTextureFormat(TextureFormat::Webp), ImageCodec::WebP);
	EXPECT_EQ(wireCodec(ImageCodec::Avif), facewire::protocol::TextureCodec::Avif);
	EXPECT_EQ(wireCodec(ImageCodec::Jpeg), facewire::protocol::TextureCodec::Jpeg);
}

TEST(TextureEncoder, NoBudgetIsTheFrameAtTheQualityAsked)
{
	const cv::Mat img = busyFrame();
	for (TextureFormat f : { TextureFormat::Avif, TextureFormat::Webp, TextureFormat::Jpeg }) {
		SCOPED_TRACE(toString(f));
		TextureEncoderConfig c;
		c.format = f;
		c.quality = 70;
		c.avifSpeed = 10;
		const TextureImage t = encodeTexture(img, c);
		EXPECT_EQ(t.codec, resolveTextureFormat(f));
		EXPECT_EQ(t.size, img.size());
		EXPECT_EQ(t.quality, 70);
		EXPECT_EQ(t.encodes, 1);
		const auto header = facewire::common::peekImageHeader(t.bytes);
		ASSERT_TRUE(header.ok());
		EXPECT_EQ(header->codec, t.codec);
	}
	/* The JPEG is byte for byte what OpenCV makes (the old API's picture). */
	TextureEncoderConfig c;
	c.format = TextureFormat::Jpeg;
	EXPECT_EQ(encodeTexture(img, c).bytes, encodeTexture(img, 85, 0).jpeg);
}

TEST(TextureEncoder, EveryFormatFitsThinLinkBudgets)
{
	const cv::Mat img = busyFrame();
	const cv::Rect face(160, 120, 200, 240);
	for (TextureFormat f : { TextureFormat::Avif, TextureFormat::Webp, TextureFormat::Jpeg }) {
		double last = 0;
		for (std::size_t budget : { 2000u, 4000u, 8000u }) {
			SCOPED_TRACE(testing::Message() << toString(f) << " " << budget);
			TextureEncoderConfig c;
			c.format = f;
			c.budgetBytes = budget;
			c.scoreRegion = face;
			c.avifSpeed = 10;
			const TextureImage t = encodeTexture(img, c);
			EXPECT_EQ(t.codec, resolveTextureFormat(f));
			EXPECT_LE(t.bytes.size(), budget);
			EXPECT_EQ(t.size.width * img.rows, t.size.height * img.cols) << "the frame's shape";
			EXPECT_LE(t.size.width, img.cols);
			/* The PSNR it reports is the one a receiver gets over the region. */
			EXPECT_NEAR(t.psnr, receivedPsnr(img, t, face), 1e-9);
			/* More bytes never give a worse picture. */
			EXPECT_GE(t.psnr, last);
			last = t.psnr;
		}
	}
}

TEST(TextureEncoder, AnyFormatBudgetNothingFits)
{
	TextureEncoderConfig c;
	c.format = TextureFormat::Avif;
	c.budgetBytes = 10;
	c.avifSpeed = 10;
	const TextureImage t = encodeTexture(busyFrame(), c);
	EXPECT_EQ(t.size, cv::Size(128, 128));
	EXPECT_EQ(t.quality, 0);
	EXPECT_FALSE(t.bytes.empty());
}

TEST(TextureEncoder, AvifBeatsJpegAtFourKilobytes)
{
	/* The reason for the format: at the same bytes AVIF keeps more of the picture (docs/texture-coding.md). */
	const cv::Mat img = busyFrame();
	TextureEncoderConfig c;
	c.budgetBytes = 4000;
	c.avifSpeed = 10;
	c.format = TextureFormat::Avif;
	const double avif = encodeTexture(img, c).psnr;
	c.format = TextureFormat::Jpeg;
	const double jpeg = encodeTexture(img, c).psnr;
	EXPECT_GT(avif, jpeg);
}

TEST(TextureEncoder, AvifSearchedFastThenEncodedAtTheFinalSpeedStillFits)
{
	const cv::Mat img = busyFrame();
	for (std::size_t budget : { 2000u, 4000u }) {
		SCOPED_TRACE(budget);
		TextureEncoderConfig c;
		c.format = TextureFormat::Avif;
		c.budgetBytes = budget;
		c.avifSpeed = 8;
		c.avifSearchSpeed = 10;
		const TextureImage fast = encodeTexture(img, c);
		EXPECT_LE(fast.bytes.size(), budget);
		EXPECT_NEAR(fast.psnr, receivedPsnr(img, fast, cv::Rect(0, 0, img.cols, img.rows)), 1e-9);
		/* At least one encode at the final speed after the search. */
		c.avifSearchSpeed = -1;
		const TextureImage slow = encodeTexture(img, c);
		EXPECT_LE(slow.bytes.size(), budget);
		EXPECT_GT(fast.encodes, 1);
		/* Searching at another speed may pick another size or quality, never a picture far worse. */
		EXPECT_GT(fast.psnr, slow.psnr - 1.0);
	}
}

TEST(TextureEncoder, ProgressiveBudgetsFollowTheLink)
{
	EXPECT_EQ(progressiveTextureBudget(0), 0u);
	/* 4 kbit/s: 16 s of half the link is exactly the cap; 8: capped; 32: the 3 s budget is more. */
	EXPECT_EQ(progressiveTextureBudget(4), 4000u);
	EXPECT_EQ(progressiveTextureBudget(2), 2000u);
	EXPECT_EQ(progressiveTextureBudget(8), 4000u);
	EXPECT_EQ(progressiveTextureBudget(32), textureBudget(32));
}

TEST(TextureEncoder, LayeredTextureIsACoarseFileThenTheFinestOverTheCrop)
{
	const cv::Mat img = busyFrame();
	LayeredTextureConfig c;
	c.texture.format = TextureFormat::Avif;
	c.texture.avifSpeed = 10;
	c.texture.budgetBytes = 4000;
	c.texture.scoreRegion = cv::Rect(160, 160, 200, 220);
	c.coarseBytes = 500;
	c.crop = cv::Rect(100, 60, 320, 420);
	const LayeredTexture t = encodeLayeredTexture(img, c);
	ASSERT_EQ(t.layers.size(), 2u);
	EXPECT_TRUE(t.cropped);
	EXPECT_EQ(t.crop, *c.crop);
	EXPECT_EQ(t.codec, facewire::common::ImageCodec::Avif);
	EXPECT_LE(t.layers[0].bytes.size(), 500u);
	EXPECT_LE(t.bytes().size(), 4000u);
	EXPECT_GT(t.layers[1].bytes.size(), t.layers[0].bytes.size());
	/* Each layer is a whole file of its codec, of the crop's shape. */
	for (std::size_t i = 0; i < 2; ++i) {
		auto d = facewire::common::decodeImage(t.layers[i].bytes, {});
		ASSERT_TRUE(d.ok()) << i;
		EXPECT_EQ(d->header.codec, i == 0 ? t.coarseCodec : t.codec);
		EXPECT_NEAR(double(d->bgr.cols) / d->bgr.rows, 320.0 / 420.0, 0.02) << i;
		EXPECT_LE(d->bgr.cols, 320) << i;
	}

	/* What a SESSION says of it: a valid v2 layout whose marks are the first layer's. */
	facewire::protocol::SessionParams p;
	p.width = 512;
	p.height = 512;
	p.frameRateNum = 30;
	p.textureCodec = wireCodec(t.codec);
	t.describe(p);
	EXPECT_EQ(p.cropX, 100);
	EXPECT_EQ(p.cropY, 60);
	EXPECT_EQ(p.cropWidth, 320);
	EXPECT_EQ(p.cropHeight, 420);
	EXPECT_EQ(p.textureLayers, 2);
	EXPECT_EQ(p.layerEnd[0], t.layers[0].bytes.size());
	EXPECT_EQ(p.layerCodec(0), wireCodec(t.coarseCodec));
	EXPECT_EQ(p.layerCodec(1), wireCodec(t.codec));
}

/* 2 kbit/s: nothing fits 2 s of half the link; a second try within coarseBytesMost still makes a first picture. */
TEST(TextureEncoder, ACoarseLayerThatFitsNothingIsTriedOnceMoreWithinTheMost)
{
	EXPECT_EQ(coarseLayerMost(0), 0u);
	EXPECT_EQ(coarseLayerMost(2), kCoarseLayerLeastBytes);
	EXPECT_EQ(coarseLayerMost(4), textureBudget(4, 2.0));
	const cv::Mat img = busyFrame();
	LayeredTextureConfig c;
	c.texture.format = TextureFormat::Avif;
	c.texture.avifSpeed = 10;
	c.texture.budgetBytes = 2000;
	c.texture.scoreRegion = cv::Rect(160, 160, 200, 220);
	c.crop = cv::Rect(100, 60, 320, 420);
	c.coarseBytes = 60;	/* below any file of either format */
	const LayeredTexture one = encodeLayeredTexture(img, c);
	EXPECT_EQ(one.layers.size(), 1u);
	c.coarseBytesMost = 400;
	const LayeredTexture two = encodeLayeredTexture(img, c);
	ASSERT_EQ(two.layers.size(), 2u);
	EXPECT_GT(two.layers[0].bytes.size(), 60u);
	EXPECT_LE(two.layers[0].bytes.size(), 400u);
	/* The finest is the same as without the second try; the whole passes the budget by at most the difference. */
	EXPECT_EQ(two.layers[1].bytes, one.layers[0].bytes);
	EXPECT_LE(two.bytes().size(), 2000u + 400u - 60u);
	auto d = facewire::common::decodeImage(two.layers[0].bytes, {});
	ASSERT_TRUE(d.ok());
	EXPECT_EQ(d->header.codec, two.coarseCodec);
}

TEST(TextureEncoder, OneLayerWhereTheWholeArrivesSoonEnough)
{
	const cv::Mat img = busyFrame();
	LayeredTextureConfig c;
	c.texture.format = TextureFormat::Webp;
	c.texture.budgetBytes = 4000;
	/* Under three times the coarse budget: the whole texture alone. */
	c.coarseBytes = 1500;
	LayeredTexture t = encodeLayeredTexture(img, c);
	EXPECT_EQ(t.layers.size(), 1u);
	EXPECT_FALSE(t.cropped);
	EXPECT_EQ(t.crop, cv::Rect(0, 0, 512, 512));
	/* No budget: no layers. */
	c.texture.budgetBytes = 0;
	c.coarseBytes = 500;
	t = encodeLayeredTexture(img, c);
	EXPECT_EQ(t.layers.size(), 1u);
	facewire::protocol::SessionParams p;
	t.describe(p);
	EXPECT_EQ(p.textureLayers, 1);
	EXPECT_EQ(p.coarseCodec, 0);
	EXPECT_FALSE(p.cropped());
}

TEST(TextureEncoder, CropIsTheFaceBoxGrownWithinTheFrame)
{
	const cv::Size frame(512, 512);
	EXPECT_EQ(textureCrop(cv::Rect2f(200, 200, 100, 120), frame, 0.5), cv::Rect(150, 140, 200, 240));
	/* Clipped at the frame's edges. */
	EXPECT_EQ(textureCrop(cv::Rect2f(10, 400, 100, 100), frame, 0.5), cv::Rect(0, 350, 160, 162));
	/* Off: a negative margin, an empty box, or what is left too small. */
	EXPECT_TRUE(textureCrop(cv::Rect2f(200, 200, 100, 120), frame, -1).empty());
	EXPECT_TRUE(textureCrop(cv::Rect2f(200, 200, 0, 120), frame, 0.5).empty());
	EXPECT_TRUE(textureCrop(cv::Rect2f(-500, -500, 10, 10), frame, 0.5).empty());
}
