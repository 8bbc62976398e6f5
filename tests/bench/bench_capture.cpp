/* SPDX-License-Identifier: MIT */
/* Per-frame cost of turning a camera's buffer into the analysis format, at webcam sizes. */
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/pixel_format_conversion.h"

namespace {

using namespace facewire::common;

/* A picture with detail everywhere, so MJPEG is not trivially small. */
cv::Mat picture(int w, int h)
{
	cv::Mat img(h, w, CV_8UC3);
	cv::RNG rng(7);
	rng.fill(img, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(255));
	cv::GaussianBlur(img, img, cv::Size(0, 0), 1.5);
	return img;
}

/* YUYV bytes of a BGR picture (Y0 U Y1 V), as a camera fills its buffer. */
std::vector<uint8_t> yuyv(const cv::Mat &bgr)
{
	cv::Mat yuv;
	cv::cvtColor(bgr, yuv, cv::COLOR_BGR2YUV);
	std::vector<uint8_t> out(static_cast<std::size_t>(bgr.cols) * bgr.rows * 2);
	for (int y = 0; y < bgr.rows; y++)
		for (int x = 0; x < bgr.cols; x += 2) {
			const cv::Vec3b a = yuv.at<cv::Vec3b>(y, x), b = yuv.at<cv::Vec3b>(y, x + 1);
			uint8_t *p = &out[(static_cast<std::size_t>(y) * bgr.cols + x) * 2];
			p[0] = a[0];
			p[1] = static_cast<uint8_t>((a[1] + b[1]) / 2);
			p[2] = b[0];
			p[3] = static_cast<uint8_t>((a[2] + b[2]) / 2);
		}
	return out;
}

std::vector<uint8_t> nv12(const cv::Mat &bgr)
{
	cv::Mat i420;
	cv::cvtColor(bgr, i420, cv::COLOR_BGR2YUV_I420);
	const std::size_t ySize = static_cast<std::size_t>(bgr.cols) * bgr.rows, q = ySize / 4;
	std::vector<uint8_t> out(ySize * 3 / 2);
	std::copy(i420.data, i420.data + ySize, out.begin());
	for (std::size_t i = 0; i < q; i++) {
		out[ySize + 2 * i] = i420.data[ySize + i];
		out[ySize + 2 * i + 1] = i420.data[ySize + q + i];
	}
	return out;
}

void run(benchmark::State &state, uint32_t fourcc)
{
	const int w = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
	const cv::Mat img = picture(w, h);
	std::vector<uint8_t> bytes;
	if (fourcc == kFourccYuyv)
		bytes = yuyv(img);
	else if (fourcc == kFourccNv12)
		bytes = nv12(img);
	else
		cv::imencode(".jpg", img, bytes, { cv::IMWRITE_JPEG_QUALITY, 80 });
	const RawImage raw{ bytes.data(), bytes.size(), w, h, 0 };
	for (auto _ : state) {
		auto bgr = convertToBgr(fourcc, raw);
		if (!bgr)
			state.SkipWithError(conversionErrorName(bgr.error()));
		benchmark::DoNotOptimize(bgr);
	}
}

void BM_YuyvToBgr(benchmark::State &state) { run(state, kFourccYuyv); }
void BM_Nv12ToBgr(benchmark::State &state) { run(state, kFourccNv12); }
void BM_MjpegToBgr(benchmark::State &state) { run(state, kFourccMjpeg); }

} /* namespace */

BENCHMARK(BM_YuyvToBgr)->Args({ 640, 480 })->Args({ 1280, 720 })->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Nv12ToBgr)->Args({ 640, 480 })->Args({ 1280, 720 })->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MjpegToBgr)->Args({ 640, 480 })->Args({ 1280, 720 })->Unit(benchmark::kMicrosecond);
