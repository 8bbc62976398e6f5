/* SPDX-License-Identifier: MIT */
/* Per-frame cost of sender analysis: detect path, track path, iris locator. */
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/sender/dlib_face_analyzer.h"
#include "facewire/sender/file_frame_source.h"
#include "facewire/sender/iris_locator.h"

namespace {

using namespace facewire;

/* Enough frames for the cache behaviour of a real stream, few enough to load fast. */
constexpr int kBenchFrames = 120;

/* Frames of a shared clip, or the astronaut photo if the clips are absent. */
const std::vector<cv::Mat> &benchFrames()
{
	static const std::vector<cv::Mat> frames = [] {
		std::vector<cv::Mat> out;
		const std::string clip = std::string(FACEWIRE_SHARED_DIR) + "/clips/talk_d3.mp4";
		if (std::filesystem::exists(clip)) {
			auto src = sender::openFileSource(clip);
			sender::Frame f;
			while (src.ok() && static_cast<int>(out.size()) < kBenchFrames &&
			       (*src)->read(f) == sender::ReadStatus::Ok)
				out.push_back(f.bgr.clone());
		}
		if (out.empty()) {
			cv::Mat img = cv::imread("/usr/lib/python3/dist-packages/skimage/data/astronaut.png",
						 cv::IMREAD_COLOR);
			if (!img.empty())
				out.push_back(img);
		}
		return out;
	}();
	return frames;
}

sender::FaceAnalyzer *analyzer()
{
	static std::unique_ptr<sender::FaceAnalyzer> a = [] {
		cv::setNumThreads(1);
		auto r = sender::createDlibAnalyzer();
		return r.ok() ? std::move(r.value()) : nullptr;
	}();
	return a.get();
}

/* Median and 90th percentile of per-frame times, as counters. */
void reportPercentiles(benchmark::State &state, std::vector<double> &ms)
{
	if (ms.empty())
		return;
	std::sort(ms.begin(), ms.end());
	state.counters["median_ms"] = ms[ms.size() / 2];
	state.counters["p90_ms"] = ms[ms.size() * 9 / 10];
}

/* Forward then backward through the frames, so that the track path never jumps. */
std::size_t pingPong(std::size_t i, std::size_t n)
{
	if (n < 2)
		return 0;
	const std::size_t period = 2 * (n - 1);
	const std::size_t k = i % period;
	return k < n ? k : period - k;
}

void BM_AnalyzeDetect(benchmark::State &state)
{
	sender::FaceAnalyzer *a = analyzer();
	const auto &frames = benchFrames();
	if (!a || frames.empty()) {
		state.SkipWithError("no model or no frames");
		return;
	}
	std::vector<double> ms;
	std::size_t i = 0, found = 0;
	for (auto _ : state) {
		const cv::Mat &f = frames[i++ % frames.size()];
		a->reset();
		const auto t0 = std::chrono::steady_clock::now();
		const sender::AnalysisResult r = a->analyze(f);
		ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
		found += r.faceFound;
		benchmark::DoNotOptimize(r);
	}
	state.counters["found"] = static_cast<double>(found) / std::max<std::size_t>(1, i);
	reportPercentiles(state, ms);
}
BENCHMARK(BM_AnalyzeDetect)->Unit(benchmark::kMillisecond)->Iterations(240);

void BM_AnalyzeTrack(benchmark::State &state)
{
	sender::FaceAnalyzer *a = analyzer();
	const auto &frames = benchFrames();
	if (!a || frames.empty()) {
		state.SkipWithError("no model or no frames");
		return;
	}
	a->reset();
	(void)a->analyze(frames[0]);
	std::vector<double> ms;
	std::size_t i = 1, found = 0, detections = 0;
	for (auto _ : state) {
		const cv::Mat &f = frames[pingPong(i++, frames.size())];
		const auto t0 = std::chrono::steady_clock::now();
		const sender::AnalysisResult r = a->analyze(f);
		ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
		found += r.faceFound;
		detections += r.detectorRan;
		benchmark::DoNotOptimize(r);
	}
	state.counters["found"] = static_cast<double>(found) / std::max<std::size_t>(1, i - 1);
	state.counters["detections"] = static_cast<double>(detections);
	reportPercentiles(state, ms);
}
BENCHMARK(BM_AnalyzeTrack)->Unit(benchmark::kMillisecond)->Iterations(600);

void BM_LocateIrisBothEyes(benchmark::State &state)
{
	sender::FaceAnalyzer *a = analyzer();
	const auto &frames = benchFrames();
	if (!a || frames.empty()) {
		state.SkipWithError("no model or no frames");
		return;
	}
	a->reset();
	const sender::AnalysisResult r = a->analyze(frames[0]);
	if (!r.faceFound) {
		state.SkipWithError("no face in the first frame");
		return;
	}
	cv::Mat grey;
	cv::cvtColor(frames[0], grey, cv::COLOR_BGR2GRAY);
	for (auto _ : state) {
		bool found[2];
		benchmark::DoNotOptimize(sender::locateIris(grey, r.points, true, &found[0]));
		benchmark::DoNotOptimize(sender::locateIris(grey, r.points, false, &found[1]));
	}
}
BENCHMARK(BM_LocateIrisBothEyes)->Unit(benchmark::kMicrosecond);

} /* namespace */
