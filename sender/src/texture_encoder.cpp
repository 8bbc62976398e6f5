/* SPDX-License-Identifier: MIT */
/* encodeTexture: quality and size ladder against a byte budget, JPEG (the old API) or any format, best by PSNR. */
#include "facewire/sender/texture_encoder.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/image_metrics.h"
#include "facewire/protocol/crc32c.h"

namespace facewire::sender {

namespace {

/*
 * Sizes tried, largest first. At a fixed byte count a larger picture at a
 * modest quality maps better than a smaller sharp one, down to about
 * quality 30 where JPEG's blocks start to cost more than the scaling
 * (talk_d3's first frame at 3000 bytes: 192 px at q30, 33.2 dB after
 * scaling back up; 160 px at q40, 33.1; 128 px at q60, 33.0).
 */
constexpr double kScales[] = { 1.0, 0.75, 0.625, 0.5, 0.4375, 0.375, 0.3125, 0.25 };
constexpr int kLowestGoodQuality = 30;
/* When nothing fits at kLowestGoodQuality: the smallest size at this quality, whatever it weighs. */
constexpr int kLastResortQuality = 10;

EncodedTexture encodeAt(const cv::Mat &bgr, double scale, int quality)
{
	EncodedTexture t;
	cv::Mat img = bgr;
	if (scale < 1.0) {
		const cv::Size s(std::max(16, static_cast<int>(std::lround(bgr.cols * scale))),
				 std::max(16, static_cast<int>(std::lround(bgr.rows * scale))));
		cv::resize(bgr, img, s, 0, 0, cv::INTER_AREA);
	}
	cv::imencode(".jpg", img, t.jpeg, { cv::IMWRITE_JPEG_QUALITY, quality });
	t.quality = quality;
	t.size = img.size();
	return t;
}

} /* namespace */

std::size_t textureBudget(double maxKbps, double seconds)
{
	if (maxKbps <= 0)
		return 0;
	return static_cast<std::size_t>(maxKbps * 1000.0 / 8.0 * seconds * 0.5);
}

std::size_t coarseLayerMost(double maxKbps)
{
	if (maxKbps <= 0)
		return 0;
	return std::max(textureBudget(maxKbps, 2.0), kCoarseLayerLeastBytes);
}

std::size_t progressiveTextureBudget(double maxKbps)
{
	return std::max(textureBudget(maxKbps), std::min(textureBudget(maxKbps, 16.0), kProgressiveTextureBytes));
}

EncodedTexture encodeTexture(const cv::Mat &bgr, int quality, std::size_t budgetBytes)
{
	EncodedTexture t = encodeAt(bgr, 1.0, quality);
	if (budgetBytes == 0 || t.jpeg.size() <= budgetBytes)
		return t;
	const int floor = std::min(quality, kLowestGoodQuality);
	for (double scale : kScales) {
		EncodedTexture low = encodeAt(bgr, scale, floor);
		if (low.jpeg.size() > budgetBytes)
			continue;
		/* The largest size that fits at a good quality: now the best quality at that size. */
		int lo = floor, hi = scale == 1.0 ? quality - 1 : quality;
		EncodedTexture best = std::move(low);
		while (lo < hi) {
			const int mid = (lo + hi + 1) / 2;
			EncodedTexture e = encodeAt(bgr, scale, mid);
			if (e.jpeg.size() <= budgetBytes) {
				best = std::move(e);
				lo = mid;
			} else {
				hi = mid - 1;
			}
		}
		return best;
	}
	return encodeAt(bgr, kScales[std::size(kScales) - 1], std::min(quality, kLastResortQuality));
}

} /* namespace facewire::sender */

/* ---- Any format ---- */

namespace facewire::sender {

namespace {

/*
 * The lowest quality a search goes to, per codec, before it tries a
 * smaller size instead. JPEG as above; AVIF and WebP degrade more gently
 * (blur, not blocks), so they may go lower before a smaller picture wins.
 */
int qualityFloor(common::ImageCodec codec)
{
	switch (codec) {
	case common::ImageCodec::Avif:
		return 10; /* quantizer 57 */
	case common::ImageCodec::WebP:
		return 10;
	default:
		return kLowestGoodQuality;
	}
}

/* How far above the fast search's quality the final encode may go (3 encodes at most). */
constexpr int kFinalQualityReach = 7;

/* Sizes compared by PSNR once one fits at the floor: that one and the next smaller ones. */
constexpr std::size_t kScalesCompared = 3;

cv::Size scaled(cv::Size s, double scale)
{
	if (scale >= 1.0)
		return s;
	return { std::max(16, static_cast<int>(std::lround(s.width * scale))),
		 std::max(16, static_cast<int>(std::lround(s.height * scale))) };
}

struct Search {
	const cv::Mat &bgr;
	const TextureEncoderConfig &config;
	common::ImageCodec codec;
	cv::Rect region;
	int speed = 6;
	int encodes = 0;

	std::optional<TextureImage> encode(const cv::Mat &img, int quality)
	{
		common::ImageEncodeOptions o;
		o.codec = codec;
		o.quality = quality;
		o.avifEncoder = config.avifEncoder;
		o.avifSpeed = speed;
		++encodes;
		auto r = common::encodeImage(img, o);
		if (!r)
			return std::nullopt;
		TextureImage t;
		t.codec = codec;
		t.bytes = std::move(*r);
		t.quality = quality;
		t.size = img.size();
		return t;
	}

	/* PSNR over the region after decoding and scaling up as the receiver does. */
	double score(const TextureImage &t) const
	{
		auto d = common::decodeImage(t.bytes, { static_cast<uint32_t>(t.size.width), static_cast<uint32_t>(t.size.height),
							static_cast<uint64_t>(t.size.area()) });
		if (!d)
			return 0.0;
		cv::Mat up = d->bgr;
		if (up.size() != bgr.size())
			cv::resize(d->bgr, up, bgr.size(), 0, 0, cv::INTER_CUBIC);
		return common::psnr(bgr(region), up(region));
	}

	/* The best quality in [floor, top] that fits, or nothing if the floor does not. */
	std::optional<TextureImage> bestFitting(const cv::Mat &img, int floor, int top, std::size_t budget)
	{
		auto low = encode(img, floor);
		if (!low || low->bytes.size() > budget)
			return std::nullopt;
		TextureImage best = std::move(*low);
		int lo = floor, hi = top;
		while (lo < hi) {
			const int mid = (lo + hi + 1) / 2;
			auto e = encode(img, mid);
			if (e && e->bytes.size() <= budget) {
				best = std::move(*e);
				lo = mid;
			} else {
				hi = mid - 1;
			}
		}
		return best;
	}
};

std::optional<TextureImage> searchIn(const cv::Mat &bgr, const TextureEncoderConfig &config, common::ImageCodec codec)
{
	const cv::Rect frame(0, 0, bgr.cols, bgr.rows);
	Search s{ bgr, config, codec, config.scoreRegion ? (*config.scoreRegion & frame) : frame, config.avifSpeed };
	if (s.region.empty())
		s.region = frame;
	auto full = s.encode(bgr, config.quality);
	if (!full)
		return std::nullopt; /* this codec cannot encode here: the caller tries the next */
	if (config.budgetBytes == 0 || full->bytes.size() <= config.budgetBytes) {
		full->encodes = s.encodes;
		return full;
	}
	const int floor = std::min(config.quality, qualityFloor(codec));
	const bool fastSearch = codec == common::ImageCodec::Avif && config.avifSearchSpeed > config.avifSpeed;
	if (fastSearch)
		s.speed = config.avifSearchSpeed;
	std::optional<TextureImage> best;
	std::size_t compared = 0;
	for (double scale : kScales) {
		if (compared == kScalesCompared)
			break;
		cv::Mat img = bgr;
		if (scale < 1.0)
			cv::resize(bgr, img, scaled(bgr.size(), scale), 0, 0, cv::INTER_AREA);
		/* At full size the quality asked for is already known not to fit. */
		auto fit = s.bestFitting(img, floor, scale == 1.0 ? config.quality - 1 : config.quality, config.budgetBytes);
		if (!fit) {
			if (compared > 0)
				++compared; /* a smaller size never fits where a larger one did not; keep counting */
			continue;
		}
		++compared;
		fit->psnr = s.score(*fit);
		if (!best || fit->psnr > best->psnr)
			best = std::move(fit);
	}
	/*
	 * Nothing fits down to a quarter: two more rungs before the last resort
	 * (a coarse texture layer of a few hundred bytes; speech_c's first frame
	 * needed them at 500 bytes).
	 */
	for (double scale : { 0.1875, 0.125 }) {
		if (best)
			break;
		cv::Mat img;
		cv::resize(bgr, img, scaled(bgr.size(), scale), 0, 0, cv::INTER_AREA);
		if ((best = s.bestFitting(img, floor, config.quality, config.budgetBytes)))
			best->psnr = s.score(*best);
	}
	if (!best) {
		cv::Mat img;
		cv::resize(bgr, img, scaled(bgr.size(), kScales[std::size(kScales) - 1]), 0, 0, cv::INTER_AREA);
		best = s.encode(img, 0);
		if (!best)
			return std::nullopt;
		best->psnr = s.score(*best);
	}
	if (fastSearch && best->quality > 0) {
		/* The winner at the final speed: the same size and quality, or the best lower quality that fits. */
		s.speed = config.avifSpeed;
		cv::Mat img = bgr;
		if (best->size != bgr.size())
			cv::resize(bgr, img, best->size, 0, 0, cv::INTER_AREA);
		auto exact = s.encode(img, best->quality);
		if (exact && exact->bytes.size() <= config.budgetBytes) {
			/*
			 * The final speed codes smaller (aom 6 vs 10: up to ~7%), so
			 * a few qualities above may fit too: a short
			 * binary search up, kFinalQualityReach at most.
			 */
			const int top = best->size == bgr.size() ? config.quality - 1 : config.quality;
			int lo = exact->quality, hi = std::min(top, exact->quality + kFinalQualityReach);
			while (lo < hi) {
				const int mid = (lo + hi + 1) / 2;
				auto e = s.encode(img, mid);
				if (e && e->bytes.size() <= config.budgetBytes) {
					exact = std::move(e);
					lo = mid;
				} else {
					hi = mid - 1;
				}
			}
			exact->psnr = s.score(*exact);
			best = std::move(exact);
		} else if (auto fit = s.bestFitting(img, std::min(floor, best->quality - 1), best->quality - 1,
						    config.budgetBytes)) {
			fit->psnr = s.score(*fit);
			best = std::move(fit);
		} /* else the search's own picture, which fits */
	}
	best->encodes = s.encodes;
	return best;
}

} /* namespace */

std::optional<TextureFormat> parseTextureFormat(std::string_view name)
{
	if (name == "auto")
		return TextureFormat::Auto;
	if (name == "avif")
		return TextureFormat::Avif;
	if (name == "webp")
		return TextureFormat::Webp;
	if (name == "jpeg")
		return TextureFormat::Jpeg;
	return std::nullopt;
}

const char *toString(TextureFormat format)
{
	switch (format) {
	case TextureFormat::Auto:
		return "auto";
	case TextureFormat::Avif:
		return "avif";
	case TextureFormat::Webp:
		return "webp";
	case TextureFormat::Jpeg:
		return "jpeg";
	}
	return "unknown";
}

common::ImageCodec resolveTextureFormat(TextureFormat format)
{
	switch (format) {
	case TextureFormat::Avif:
		return common::ImageCodec::Avif;
	case TextureFormat::Webp:
		return common::ImageCodec::WebP;
	case TextureFormat::Jpeg:
		return common::ImageCodec::Jpeg;
	case TextureFormat::Auto:
		break;
	}
	return common::avifEncoderAvailable(common::AvifEncoder::Aom) ? common::ImageCodec::Avif : common::ImageCodec::WebP;
}

protocol::TextureCodec wireCodec(common::ImageCodec codec)
{
	static_assert(static_cast<int>(common::ImageCodec::Jpeg) == static_cast<int>(protocol::TextureCodec::Jpeg));
	static_assert(static_cast<int>(common::ImageCodec::Png) == static_cast<int>(protocol::TextureCodec::Png));
	static_assert(static_cast<int>(common::ImageCodec::WebP) == static_cast<int>(protocol::TextureCodec::Webp));
	static_assert(static_cast<int>(common::ImageCodec::Avif) == static_cast<int>(protocol::TextureCodec::Avif));
	return static_cast<protocol::TextureCodec>(codec);
}

TextureImage encodeTexture(const cv::Mat &bgr, const TextureEncoderConfig &config)
{
	TextureEncoderConfig c = config;
	c.quality = std::clamp(c.quality, 1, 100);
	/* The format asked for, then the ones after it; JPEG always encodes. */
	constexpr common::ImageCodec order[] = { common::ImageCodec::Avif, common::ImageCodec::WebP, common::ImageCodec::Jpeg };
	const common::ImageCodec first = resolveTextureFormat(c.format);
	bool started = false;
	for (common::ImageCodec codec : order) {
		started = started || codec == first;
		if (!started)
			continue;
		if (auto t = searchIn(bgr, c, codec))
			return std::move(*t);
	}
	return {};
}

std::vector<uint8_t> LayeredTexture::bytes() const
{
	std::vector<uint8_t> out;
	for (const auto &l : layers)
		out.insert(out.end(), l.bytes.begin(), l.bytes.end());
	return out;
}

void LayeredTexture::describe(protocol::SessionParams &params) const
{
	params.cropX = params.cropY = params.cropWidth = params.cropHeight = 0;
	if (cropped) {
		params.cropX = static_cast<uint16_t>(crop.x);
		params.cropY = static_cast<uint16_t>(crop.y);
		params.cropWidth = static_cast<uint16_t>(crop.width);
		params.cropHeight = static_cast<uint16_t>(crop.height);
	}
	params.textureLayers = static_cast<uint8_t>(std::max<std::size_t>(1, layers.size()));
	params.coarseCodec = layers.size() > 1 && coarseCodec != codec ? static_cast<uint8_t>(wireCodec(coarseCodec)) : 0;
	params.layerEnd = {};
	params.layerCrc = {};
	uint32_t end = 0;
	for (std::size_t i = 0; i + 1 < layers.size() && i + 1 < protocol::kMaxTextureLayers; ++i) {
		end += static_cast<uint32_t>(layers[i].bytes.size());
		params.layerEnd[i] = end;
		params.layerCrc[i] = protocol::crc32c(layers[i].bytes);
	}
}

cv::Rect textureCrop(const cv::Rect2f &box, cv::Size frame, double margin)
{
	if (margin < 0 || box.width <= 0 || box.height <= 0)
		return {};
	const double mx = box.width * margin, my = box.height * margin;
	const int x0 = std::max(0, static_cast<int>(std::floor(box.x - mx)));
	const int y0 = std::max(0, static_cast<int>(std::floor(box.y - my)));
	const int x1 = std::min(frame.width, static_cast<int>(std::ceil(box.x + box.width + mx)));
	const int y1 = std::min(frame.height, static_cast<int>(std::ceil(box.y + box.height + my)));
	if (x1 - x0 < 16 || y1 - y0 < 16)
		return {};
	return { x0, y0, x1 - x0, y1 - y0 };
}

LayeredTexture encodeLayeredTexture(const cv::Mat &bgr, const LayeredTextureConfig &config)
{
	LayeredTexture out;
	const cv::Rect whole({}, bgr.size());
	out.crop = config.crop ? (*config.crop & whole) : whole;
	out.cropped = !out.crop.empty() && out.crop != whole;
	if (out.crop.empty())
		out.crop = whole;
	const cv::Mat region = out.cropped ? bgr(out.crop).clone() : bgr;

	TextureEncoderConfig fine = config.texture;
	if (fine.scoreRegion) {
		const cv::Rect r = (*fine.scoreRegion & out.crop) - out.crop.tl();
		fine.scoreRegion = r.empty() ? std::nullopt : std::optional<cv::Rect>(r);
	}
	TextureEncoderConfig coarse = fine;
	/* Two layers only where the finest keeps at least as much again as the coarse one took. */
	const bool layered = config.coarseBytes > 0 && fine.budgetBytes >= 3 * config.coarseBytes;
	if (layered)
		fine.budgetBytes -= config.coarseBytes;
	TextureImage last = encodeTexture(region, fine);
	out.codec = last.codec;
	/* A finest layer that came out small arrives soon enough on its own. */
	/* The coarse layer within `bytes`, in the finest's format or WebP, whichever scores better; nothing if none is usable. */
	auto coarseWithin = [&](std::size_t bytes) -> std::optional<TextureImage> {
		coarse.budgetBytes = bytes;
		coarse.format = last.codec == common::ImageCodec::Avif ? TextureFormat::Avif
			      : last.codec == common::ImageCodec::WebP ? TextureFormat::Webp
								       : TextureFormat::Jpeg;
		TextureImage first = encodeTexture(region, coarse);
		if (config.coarseWebpToo && last.codec == common::ImageCodec::Avif) {
			coarse.format = TextureFormat::Webp;
			TextureImage webp = encodeTexture(region, coarse);
			if (webp.codec == common::ImageCodec::WebP && !webp.bytes.empty() && webp.bytes.size() <= bytes &&
			    (first.bytes.size() > bytes || webp.psnr > first.psnr))
				first = std::move(webp);
		}
		/* An encoder that failed over to another format, or no smaller: the finest alone is the texture. */
		/* Over its budget (nothing fitted, the last resort came out larger), it would not come first in time. */
		const bool usable = (first.codec == last.codec || first.codec == common::ImageCodec::WebP) &&
				    first.bytes.size() <= bytes;
		if (usable && !first.bytes.empty() && first.bytes.size() < last.bytes.size())
			return first;
		return std::nullopt;
	};
	if (layered && last.bytes.size() > config.coarseBytes) {
		std::optional<TextureImage> first = coarseWithin(config.coarseBytes);
		if (!first && config.coarseBytesMost > config.coarseBytes && last.bytes.size() > config.coarseBytesMost)
			first = coarseWithin(config.coarseBytesMost);
		if (first) {
			out.coarseCodec = first->codec;
			out.layers.push_back(std::move(*first));
		}
	}
	out.layers.push_back(std::move(last));
	return out;
}

} /* namespace facewire::sender */
