/* SPDX-License-Identifier: MIT */
/* Camera pixel formats (YUYV, NV12, MJPEG) to 8-bit BGR, bounds-checked against the buffer size. */
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include <opencv2/core/mat.hpp>

#include "facewire/common/result.h"

namespace facewire::common {

/* A fourcc as V4L2 and DRM/libcamera spell it: the first character in the low byte. */
constexpr uint32_t makeFourcc(char a, char b, char c, char d)
{
	return static_cast<uint32_t>(static_cast<uint8_t>(a)) |
	       (static_cast<uint32_t>(static_cast<uint8_t>(b)) << 8) |
	       (static_cast<uint32_t>(static_cast<uint8_t>(c)) << 16) |
	       (static_cast<uint32_t>(static_cast<uint8_t>(d)) << 24);
}

/* The same values as V4L2_PIX_FMT_* and libcamera::formats::* for these three. */
inline constexpr uint32_t kFourccYuyv = makeFourcc('Y', 'U', 'Y', 'V');
inline constexpr uint32_t kFourccNv12 = makeFourcc('N', 'V', '1', '2');
inline constexpr uint32_t kFourccMjpeg = makeFourcc('M', 'J', 'P', 'G');

/* "YUYV" for a fourcc; unprintable bytes as '?'. */
std::string fourccName(uint32_t fourcc);

/*
 * One frame as a camera left it in memory. `size` is the number of valid
 * bytes at `data` (V4L2's bytesused, or the buffer length for raw formats);
 * nothing past data + size is read. `bytesPerLine` is the stride of the
 * first plane, 0 meaning packed rows (width * bytes per pixel).
 */
struct RawImage {
	const uint8_t *data = nullptr;
	std::size_t size = 0;
	int width = 0;
	int height = 0;
	std::size_t bytesPerLine = 0;
};

enum class ConversionError {
	BadGeometry, /* size not positive, or odd where the format needs even */
	BadStride, /* bytesPerLine shorter than one row of pixels */
	ShortBuffer, /* fewer bytes than the geometry needs */
	DecodeFailed, /* compressed data that does not decode */
	SizeMismatch, /* decoded picture of another size than announced */
	UnsupportedFormat, /* a fourcc convertToBgr does not know */
};

const char *conversionErrorName(ConversionError e);

/*
 * The converters below return a new 8UC3 BGR image of width x height that
 * does not refer to the input buffer (a camera buffer can be requeued right
 * after). YUV input is read as ITU-R BT.601, limited range (Y 16..235,
 * Cb/Cr 16..240), the default of webcams: R = 1.164 (Y - 16) + 1.596 (V - 128)
 * and so on, through OpenCV's converters. MJPEG is decoded by libjpeg through
 * cv::imdecode, which follows JFIF (BT.601 full range).
 */

/* YUYV (YUY2): Y0 U Y1 V per two pixels. Width must be even. */
Result<cv::Mat, ConversionError> yuyvToBgr(const RawImage &in);

/*
 * NV12: a Y plane of height rows, then an interleaved UV plane of height / 2
 * rows, both with stride bytesPerLine, the UV plane starting right after the
 * Y plane (V4L2 single-planar layout). Width and height must be even.
 */
Result<cv::Mat, ConversionError> nv12ToBgr(const RawImage &in);

/* NV12 with the UV plane elsewhere (multi-planar buffers, libcamera). */
Result<cv::Mat, ConversionError> nv12ToBgr(const RawImage &yPlane, const uint8_t *uvData, std::size_t uvSize);

/*
 * MJPEG: one JPEG picture in data[0, size). The decoded picture must be
 * width x height; bytesPerLine is ignored.
 */
Result<cv::Mat, ConversionError> mjpegToBgr(const RawImage &in);

/* Dispatch on kFourccYuyv, kFourccNv12 or kFourccMjpeg. */
Result<cv::Mat, ConversionError> convertToBgr(uint32_t fourcc, const RawImage &in);

} /* namespace facewire::common */
