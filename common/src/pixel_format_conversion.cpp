/* SPDX-License-Identifier: MIT */
/* Camera pixel formats (YUYV, NV12, MJPEG) to 8-bit BGR, bounds-checked against the buffer size. */
#include "facewire/common/pixel_format_conversion.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace facewire::common {

namespace {

/* Larger than any camera; keeps the size arithmetic far from overflow. */
constexpr int kMaxDimension = 16384;

bool validDimensions(const RawImage &in)
{
	return in.width > 0 && in.height > 0 && in.width <= kMaxDimension && in.height <= kMaxDimension;
}

/*
 * Bytes a plane of `rows` rows of `rowBytes` bytes at stride `stride` needs:
 * the last row need not carry its padding.
 */
std::size_t planeBytes(std::size_t stride, std::size_t rowBytes, int rows)
{
	return stride * static_cast<std::size_t>(rows - 1) + rowBytes;
}

/* A read-only Mat header over camera memory; OpenCV takes a non-const pointer. */
cv::Mat wrap(const uint8_t *data, int rows, int cols, int type, std::size_t stride)
{
	return cv::Mat(rows, cols, type, const_cast<uint8_t *>(data), stride);
}

} /* namespace */

std::string fourccName(uint32_t fourcc)
{
	std::string s(4, ' ');
	for (int i = 0; i < 4; ++i) {
		const char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
		s[static_cast<std::size_t>(i)] = (c >= 32 && c < 127) ? c : '?';
	}
	return s;
}

const char *conversionErrorName(ConversionError e)
{
	switch (e) {
	case ConversionError::BadGeometry:
		return "bad geometry";
	case ConversionError::BadStride:
		return "stride shorter than a row";
	case ConversionError::ShortBuffer:
		return "buffer shorter than the frame";
	case ConversionError::DecodeFailed:
		return "compressed frame does not decode";
	case ConversionError::SizeMismatch:
		return "decoded frame has another size";
	case ConversionError::UnsupportedFormat:
		return "unsupported pixel format";
	}
	return "unknown conversion error";
}

Result<cv::Mat, ConversionError> yuyvToBgr(const RawImage &in)
{
	if (!validDimensions(in) || in.width % 2 != 0)
		return unexpected(ConversionError::BadGeometry);
	const std::size_t rowBytes = 2 * static_cast<std::size_t>(in.width);
	const std::size_t stride = in.bytesPerLine ? in.bytesPerLine : rowBytes;
	if (stride < rowBytes)
		return unexpected(ConversionError::BadStride);
	if (!in.data || in.size < planeBytes(stride, rowBytes, in.height))
		return unexpected(ConversionError::ShortBuffer);

	cv::Mat bgr;
	cv::cvtColor(wrap(in.data, in.height, in.width, CV_8UC2, stride), bgr, cv::COLOR_YUV2BGR_YUYV);
	return bgr;
}

Result<cv::Mat, ConversionError> nv12ToBgr(const RawImage &yPlane, const uint8_t *uvData, std::size_t uvSize)
{
	const RawImage &in = yPlane;
	if (!validDimensions(in) || in.width % 2 != 0 || in.height % 2 != 0)
		return unexpected(ConversionError::BadGeometry);
	const std::size_t rowBytes = static_cast<std::size_t>(in.width);
	const std::size_t stride = in.bytesPerLine ? in.bytesPerLine : rowBytes;
	if (stride < rowBytes)
		return unexpected(ConversionError::BadStride);
	if (!in.data || in.size < planeBytes(stride, rowBytes, in.height))
		return unexpected(ConversionError::ShortBuffer);
	if (!uvData || uvSize < planeBytes(stride, rowBytes, in.height / 2))
		return unexpected(ConversionError::ShortBuffer);

	const cv::Mat y = wrap(in.data, in.height, in.width, CV_8UC1, stride);
	const cv::Mat uv = wrap(uvData, in.height / 2, in.width / 2, CV_8UC2, stride);
	cv::Mat bgr;
	cv::cvtColorTwoPlane(y, uv, bgr, cv::COLOR_YUV2BGR_NV12);
	return bgr;
}

Result<cv::Mat, ConversionError> nv12ToBgr(const RawImage &in)
{
	if (!validDimensions(in) || in.width % 2 != 0 || in.height % 2 != 0)
		return unexpected(ConversionError::BadGeometry);
	const std::size_t rowBytes = static_cast<std::size_t>(in.width);
	const std::size_t stride = in.bytesPerLine ? in.bytesPerLine : rowBytes;
	if (stride < rowBytes)
		return unexpected(ConversionError::BadStride);
	const std::size_t yBytes = stride * static_cast<std::size_t>(in.height);
	if (!in.data || in.size < yBytes)
		return unexpected(ConversionError::ShortBuffer);
	return nv12ToBgr(in, in.data + yBytes, in.size - yBytes);
}

Result<cv::Mat, ConversionError> mjpegToBgr(const RawImage &in)
{
	if (!validDimensions(in))
		return unexpected(ConversionError::BadGeometry);
	/* The smallest JPEG is well over this: SOI, a frame header, EOI. */
	if (!in.data || in.size < 4)
		return unexpected(ConversionError::ShortBuffer);
	if (in.size > static_cast<std::size_t>(INT32_MAX))
		return unexpected(ConversionError::BadGeometry);

	const cv::Mat encoded(1, static_cast<int>(in.size), CV_8UC1, const_cast<uint8_t *>(in.data));
	cv::Mat bgr;
	try {
		bgr = cv::imdecode(encoded, cv::IMREAD_COLOR);
	} catch (const cv::Exception &) {
		/* A decoder that asserts on corrupt data must not end the stream. */
		return unexpected(ConversionError::DecodeFailed);
	}
	if (bgr.empty())
		return unexpected(ConversionError::DecodeFailed);
	if (bgr.cols != in.width || bgr.rows != in.height)
		return unexpected(ConversionError::SizeMismatch);
	return bgr;
}

Result<cv::Mat, ConversionError> convertToBgr(uint32_t fourcc, const RawImage &in)
{
	switch (fourcc) {
	case kFourccYuyv:
		return yuyvToBgr(in);
	case kFourccNv12:
		return nv12ToBgr(in);
	case kFourccMjpeg:
		return mjpegToBgr(in);
	default:
		return unexpected(ConversionError::UnsupportedFormat);
	}
}

} /* namespace facewire::common */
