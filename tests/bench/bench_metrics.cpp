/* SPDX-License-Identifier: MIT */
/* Cost of the per-frame image metrics on a 512x512 frame. */
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/image_metrics.h"

using namespace facewire::common;

namespace {

/* A smooth frame and a blurred, shifted copy: realistic statistics, no file needed. */
struct Frames {
	cv::Mat input, output;
	Frames()
	{
		cv::Mat noise(512, 512, CV_8UC3);
		cv::RNG rng(3);
		rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
		cv::GaussianBlur(noise, input, cv::Size(0, 0), 4.0);
		cv::normalize(input, input, 0, 255, cv::NORM_MINMAX);
		const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 1.5, 0, 1, -0.5);
		cv::warpAffine(input, output, shift, input.size());
		cv::GaussianBlur(output, output, cv::Size(0, 0), 1.0);
	}
};

const Frames &frames()
{
	static const Frames f;
	return f;
}

const cv::Rect kFace(128, 96, 256, 300);

} /* namespace */

static void BM_CompareFrames(benchmark::State &state)
{
	const Frames &f = frames();
	for (auto _ : state)
		benchmark::DoNotOptimize(compareFrames(f.input, f.output, kFace));
}
BENCHMARK(BM_CompareFrames)->Unit(benchmark::kMillisecond);

static void BM_CompareFramesWithReference(benchmark::State &state)
{
	const Frames &f = frames();
	const ReferenceFrame ref = makeReferenceFrame(f.input);
	for (auto _ : state)
		benchmark::DoNotOptimize(compareFrames(ref, f.output, kFace));
}
BENCHMARK(BM_CompareFramesWithReference)->Unit(benchmark::kMillisecond);

static void BM_ToGrey(benchmark::State &state)
{
	for (auto _ : state)
		benchmark::DoNotOptimize(toGrey(frames().input));
}
BENCHMARK(BM_ToGrey)->Unit(benchmark::kMicrosecond);

static void BM_ToLuma(benchmark::State &state)
{
	for (auto _ : state)
		benchmark::DoNotOptimize(toLuma(frames().input));
}
BENCHMARK(BM_ToLuma)->Unit(benchmark::kMicrosecond);

static void BM_MseBlocks(benchmark::State &state)
{
	const cv::Mat a = toGrey(frames().input), b = toGrey(frames().output);
	for (auto _ : state) {
		benchmark::DoNotOptimize(mse(a, b));
		benchmark::DoNotOptimize(mseBlockMeans(a, b, 2));
		benchmark::DoNotOptimize(mseBlockMeans(a, b, 3));
	}
}
BENCHMARK(BM_MseBlocks)->Unit(benchmark::kMicrosecond);

static void BM_Glcm(benchmark::State &state)
{
	const cv::Mat a = toGrey(frames().input);
	for (auto _ : state)
		benchmark::DoNotOptimize(glcmProperties(a));
}
BENCHMARK(BM_Glcm)->Unit(benchmark::kMicrosecond);

static void BM_Ssim(benchmark::State &state)
{
	const cv::Mat a = toLuma(frames().input), b = toLuma(frames().output);
	for (auto _ : state)
		benchmark::DoNotOptimize(ssim(a, b));
}
BENCHMARK(BM_Ssim)->Unit(benchmark::kMicrosecond);
