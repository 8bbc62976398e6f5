/* SPDX-License-Identifier: MIT */
/* decodeImage / encodeImage: libavif and libwebp behind the image header check, JPEG and PNG through OpenCV. */
#include "facewire/common/image_codec.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <avif/avif.h>
#include <opencv2/imgcodecs.hpp>
#include <webp/decode.h>
#include <webp/encode.h>

#include <fmt/format.h>

namespace facewire::common {

namespace {

using Decoded = Result<DecodedImage, TextureDecodeError>;
using Encoded = Result<std::vector<uint8_t>, ImageEncodeError>;

/* AV1's quantizer range, as libavif exposes it (AVIF_QUANTIZER_BEST_QUALITY..WORST_QUALITY). */
constexpr int kMaxQuantizer = 63;

bool withinLimits(uint32_t width, uint32_t height, const ImageLimits &limits)
{
	return width <= limits.maxWidth && height <= limits.maxHeight &&
	       static_cast<uint64_t>(width) * height <= limits.maxPixels;
}

struct AvifDecoderDeleter {
	void operator()(avifDecoder *d) const { avifDecoderDestroy(d); }
};
struct AvifEncoderDeleter {
	void operator()(avifEncoder *e) const { avifEncoderDestroy(e); }
};
struct AvifImageDeleter {
	void operator()(avifImage *i) const { avifImageDestroy(i); }
};

avifCodecChoice avifChoice(AvifEncoder e)
{
	switch (e) {
	case AvifEncoder::Aom:
		return AVIF_CODEC_CHOICE_AOM;
	case AvifEncoder::Svt:
		return AVIF_CODEC_CHOICE_SVT;
	case AvifEncoder::Rav1e:
		return AVIF_CODEC_CHOICE_RAV1E;
	}
	return AVIF_CODEC_CHOICE_AUTO;
}

Decoded decodeAvif(std::span<const uint8_t> bytes, const ImageHeader &header, const ImageLimits &limits)
{
	std::unique_ptr<avifDecoder, AvifDecoderDeleter> dec(avifDecoderCreate());
	if (!dec)
		return unexpected(TextureDecodeError::DecodeFailed);
	/*
	 * dav1d only: libavif hands it imageSizeLimit as its frame_size_limit,
	 * so AV1 data larger than its (checked) ispe is refused before dav1d
	 * allocates for it. libavif's aom and libgav1 glue set no such limit.
	 */
	if (!avifDecoderAvailable())
		return unexpected(TextureDecodeError::Unavailable);
	dec->codecChoice = AVIF_CODEC_CHOICE_DAV1D;
	dec->maxThreads = 1;
	/* libavif's own limits, a second line behind the header check; libavif 0.11 scales the AV1 picture to the ispe. */
	dec->imageSizeLimit = static_cast<uint32_t>(std::min<uint64_t>(limits.maxPixels, AVIF_DEFAULT_IMAGE_SIZE_LIMIT));
	dec->imageDimensionLimit = std::max(limits.maxWidth, limits.maxHeight);
	dec->imageCountLimit = 1;
	dec->ignoreExif = AVIF_TRUE;
	dec->ignoreXMP = AVIF_TRUE;
	if (avifDecoderSetIOMemory(dec.get(), bytes.data(), bytes.size()) != AVIF_RESULT_OK ||
	    avifDecoderParse(dec.get()) != AVIF_RESULT_OK)
		return unexpected(TextureDecodeError::DecodeFailed);
	if (dec->image->width != header.width || dec->image->height != header.height)
		return unexpected(TextureDecodeError::SizeMismatch);
	if (avifDecoderNextImage(dec.get()) != AVIF_RESULT_OK)
		return unexpected(TextureDecodeError::DecodeFailed);
	const avifImage *img = dec->image;
	if (img->width != header.width || img->height != header.height)
		return unexpected(TextureDecodeError::SizeMismatch);

	DecodedImage out{ cv::Mat(static_cast<int>(header.height), static_cast<int>(header.width), CV_8UC3), header };
	avifRGBImage rgb;
	avifRGBImageSetDefaults(&rgb, img);
	rgb.format = AVIF_RGB_FORMAT_BGR;
	rgb.depth = 8;
	rgb.pixels = out.bgr.data;
	rgb.rowBytes = static_cast<uint32_t>(out.bgr.step);
	if (avifImageYUVToRGB(img, &rgb) != AVIF_RESULT_OK)
		return unexpected(TextureDecodeError::DecodeFailed);
	return out;
}

Decoded decodeWebp(std::span<const uint8_t> bytes, const ImageHeader &header)
{
	WebPBitstreamFeatures features;
	if (WebPGetFeatures(bytes.data(), bytes.size(), &features) != VP8_STATUS_OK || features.has_animation)
		return unexpected(TextureDecodeError::DecodeFailed);
	if (static_cast<uint32_t>(features.width) != header.width || static_cast<uint32_t>(features.height) != header.height)
		return unexpected(TextureDecodeError::SizeMismatch);
	DecodedImage out{ cv::Mat(static_cast<int>(header.height), static_cast<int>(header.width), CV_8UC3), header };
	if (!WebPDecodeBGRInto(bytes.data(), bytes.size(), out.bgr.data, out.bgr.total() * 3, static_cast<int>(out.bgr.step)))
		return unexpected(TextureDecodeError::DecodeFailed);
	return out;
}

Decoded decodeOpenCv(std::span<const uint8_t> bytes, const ImageHeader &header)
{
	/* imdecode takes a Mat; this one wraps the bytes without copying them. */
	const cv::Mat in(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<uint8_t *>(bytes.data()));
	cv::Mat bgr;
	try {
		bgr = cv::imdecode(in, cv::IMREAD_COLOR);
	} catch (const cv::Exception &) {
		return unexpected(TextureDecodeError::DecodeFailed);
	}
	if (bgr.empty() || bgr.type() != CV_8UC3)
		return unexpected(TextureDecodeError::DecodeFailed);
	if (static_cast<uint32_t>(bgr.cols) != header.width || static_cast<uint32_t>(bgr.rows) != header.height)
		return unexpected(TextureDecodeError::SizeMismatch);
	return DecodedImage{ bgr, header };
}

Encoded encodeAvif(const cv::Mat &bgr, const ImageEncodeOptions &o)
{
	if (!avifEncoderAvailable(o.avifEncoder))
		return unexpected(ImageEncodeError::Unavailable);
	std::unique_ptr<avifImage, AvifImageDeleter> img(
		avifImageCreate(static_cast<uint32_t>(bgr.cols), static_cast<uint32_t>(bgr.rows), 8, AVIF_PIXEL_FORMAT_YUV420));
	if (!img)
		return unexpected(ImageEncodeError::EncoderFailed);
	avifRGBImage rgb;
	avifRGBImageSetDefaults(&rgb, img.get());
	rgb.format = AVIF_RGB_FORMAT_BGR;
	rgb.depth = 8;
	rgb.pixels = const_cast<uint8_t *>(bgr.data); /* read only: RGBToYUV does not write its source */
	rgb.rowBytes = static_cast<uint32_t>(bgr.step);
	if (avifImageRGBToYUV(img.get(), &rgb) != AVIF_RESULT_OK)
		return unexpected(ImageEncodeError::EncoderFailed);

	std::unique_ptr<avifEncoder, AvifEncoderDeleter> enc(avifEncoderCreate());
	if (!enc)
		return unexpected(ImageEncodeError::EncoderFailed);
	enc->codecChoice = avifChoice(o.avifEncoder);
	enc->maxThreads = 1;
	enc->speed = o.avifSpeed;
	const int q = static_cast<int>(std::lround((100 - o.quality) * kMaxQuantizer / 100.0));
	enc->minQuantizer = enc->maxQuantizer = q;
	/* No alpha is written (the image has no alpha plane); its quantizers stay at libavif's defaults. */
	avifRWData out = AVIF_DATA_EMPTY;
	const avifResult r = avifEncoderWrite(enc.get(), img.get(), &out);
	if (r != AVIF_RESULT_OK) {
		avifRWDataFree(&out);
		return unexpected(ImageEncodeError::EncoderFailed);
	}
	std::vector<uint8_t> bytes(out.data, out.data + out.size);
	avifRWDataFree(&out);
	return bytes;
}

Encoded encodeWebp(const cv::Mat &bgr, const ImageEncodeOptions &o)
{
	WebPConfig config;
	if (!WebPConfigPreset(&config, WEBP_PRESET_PHOTO, static_cast<float>(o.quality)))
		return unexpected(ImageEncodeError::EncoderFailed);
	config.method = o.webpMethod;
	if (!WebPValidateConfig(&config))
		return unexpected(ImageEncodeError::BadInput);
	WebPPicture pic;
	if (!WebPPictureInit(&pic))
		return unexpected(ImageEncodeError::EncoderFailed);
	pic.width = bgr.cols;
	pic.height = bgr.rows;
	WebPMemoryWriter writer;
	WebPMemoryWriterInit(&writer);
	pic.writer = WebPMemoryWrite;
	pic.custom_ptr = &writer;
	const bool ok = WebPPictureImportBGR(&pic, bgr.data, static_cast<int>(bgr.step)) && WebPEncode(&config, &pic);
	WebPPictureFree(&pic);
	if (!ok) {
		WebPMemoryWriterClear(&writer);
		return unexpected(ImageEncodeError::EncoderFailed);
	}
	std::vector<uint8_t> bytes(writer.mem, writer.mem + writer.size);
	WebPMemoryWriterClear(&writer);
	return bytes;
}

Encoded encodeOpenCv(const cv::Mat &bgr, const ImageEncodeOptions &o)
{
	std::vector<uint8_t> bytes;
	try {
		const bool ok = o.codec == ImageCodec::Jpeg
			? cv::imencode(".jpg", bgr, bytes, { cv::IMWRITE_JPEG_QUALITY, std::max(1, o.quality) })
			: cv::imencode(".png", bgr, bytes);
		if (!ok)
			return unexpected(ImageEncodeError::EncoderFailed);
	} catch (const cv::Exception &) {
		return unexpected(ImageEncodeError::EncoderFailed);
	}
	return bytes;
}

} /* namespace */

Decoded decodeImage(std::span<const uint8_t> bytes, const ImageLimits &limits)
{
	const auto header = peekImageHeader(bytes);
	if (!header)
		return unexpected(TextureDecodeError::BadHeader);
	if (!withinLimits(header->width, header->height, limits))
		return unexpected(TextureDecodeError::OverLimits);
	switch (header->codec) {
	case ImageCodec::Avif:
		return decodeAvif(bytes, *header, limits);
	case ImageCodec::WebP:
		return decodeWebp(bytes, *header);
	case ImageCodec::Jpeg:
	case ImageCodec::Png:
		return decodeOpenCv(bytes, *header);
	}
	return unexpected(TextureDecodeError::BadHeader);
}

Encoded encodeImage(const cv::Mat &bgr, const ImageEncodeOptions &options)
{
	if (bgr.empty() || bgr.type() != CV_8UC3 || options.quality < 0 || options.quality > 100)
		return unexpected(ImageEncodeError::BadInput);
	/* The libraries read rows by stride, but a view's data pointer is fine; a non-continuous Mat is too. */
	switch (options.codec) {
	case ImageCodec::Avif:
		return encodeAvif(bgr, options);
	case ImageCodec::WebP:
		return encodeWebp(bgr, options);
	case ImageCodec::Jpeg:
	case ImageCodec::Png:
		return encodeOpenCv(bgr, options);
	}
	return unexpected(ImageEncodeError::Unavailable);
}

bool avifEncoderAvailable(AvifEncoder encoder)
{
	return avifCodecName(avifChoice(encoder), AVIF_CODEC_FLAG_CAN_ENCODE) != nullptr;
}

bool avifDecoderAvailable()
{
	return avifCodecName(AVIF_CODEC_CHOICE_DAV1D, AVIF_CODEC_FLAG_CAN_DECODE) != nullptr;
}

std::string imageCodecVersions()
{
	char codecs[256] = {};
	avifCodecVersions(codecs);
	const int webp = WebPGetDecoderVersion();
	return fmt::format("libavif {} ({}), libwebp {}.{}.{}", avifVersion(), codecs, webp >> 16, (webp >> 8) & 0xFF,
			   webp & 0xFF);
}

const char *toString(TextureDecodeError error)
{
	switch (error) {
	case TextureDecodeError::BadHeader:
		return "no valid JPEG, PNG, WebP or AVIF header";
	case TextureDecodeError::OverLimits:
		return "the header declares a picture over the limits";
	case TextureDecodeError::DecodeFailed:
		return "the decoder refused the data";
	case TextureDecodeError::SizeMismatch:
		return "decoded to another size than the header declares";
	case TextureDecodeError::Unavailable:
		return "no decoder for this codec in this build (AVIF needs libavif with dav1d)";
	}
	return "unknown error";
}

const char *toString(ImageEncodeError error)
{
	switch (error) {
	case ImageEncodeError::Unavailable:
		return "encoder not available in this build";
	case ImageEncodeError::BadInput:
		return "not a CV_8UC3 picture or options out of range";
	case ImageEncodeError::EncoderFailed:
		return "the encoder failed";
	}
	return "unknown error";
}

const char *toString(AvifEncoder encoder)
{
	switch (encoder) {
	case AvifEncoder::Aom:
		return "aom";
	case AvifEncoder::Svt:
		return "svt";
	case AvifEncoder::Rav1e:
		return "rav1e";
	}
	return "unknown";
}

} /* namespace facewire::common */
