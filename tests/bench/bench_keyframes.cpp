/* SPDX-License-Identifier: MIT */
/* Criteria and keyframe decisions: the paper's 428 us step, here per frame. */
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "facewire/common/criteria.h"
#include "facewire/common/keyframe_selector.h"
#include "facewire/common/landmark_filter.h"

using namespace facewire::common;

namespace {

/* A jittering face of 200 px, frame after frame. */
std::vector<FeatureVector> jitteringFaces(std::size_t n)
{
	std::mt19937 rng(3);
	std::normal_distribution<float> jitter(0.0f, 1.5f);
	std::vector<FeatureVector> out(n);
	for (auto &fv : out)
		for (std::size_t i = 0; i < kFeaturePointCount; ++i)
			fv[i] = Point(150.0f + 3.0f * static_cast<float>(i % 17) + jitter(rng),
				      150.0f + 12.0f * static_cast<float>(i / 17) + jitter(rng));
	return out;
}

void BM_Criteria(benchmark::State &state)
{
	const auto faces = jitteringFaces(256);
	std::size_t i = 0;
	for (auto _ : state) {
		Criteria c = computeCriteria(faces[i++ & 255]);
		benchmark::DoNotOptimize(c);
	}
}
BENCHMARK(BM_Criteria);

/* One push: criteria of the new frame plus the Fig. 3 test it completes. */
void BM_KeyframeDecision(benchmark::State &state)
{
	const auto faces = jitteringFaces(256);
	KeyframeSelector sel({ 5, 4.0f, ThresholdMode::Pixels });
	int64_t frame = 0;
	for (auto _ : state) {
		const FeatureVector &fv = faces[static_cast<std::size_t>(frame) & 255];
		auto d = sel.push(frame++, computeCriteria(fv), interOcularDistance(fv));
		benchmark::DoNotOptimize(d);
	}
}
BENCHMARK(BM_KeyframeDecision);

void BM_LandmarkFilter(benchmark::State &state)
{
	const auto faces = jitteringFaces(256);
	LandmarkFilter f;
	std::size_t i = 0;
	for (auto _ : state) {
		FeatureVector out = f.filter(faces[i++ & 255], 1.0f / 30);
		benchmark::DoNotOptimize(out);
	}
}
BENCHMARK(BM_LandmarkFilter);

} /* namespace */
