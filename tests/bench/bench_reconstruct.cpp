/* SPDX-License-Identifier: MIT */
/* Reconstruction speed: dense map rasterisation + one remap per 512x512 frame, single thread. */
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

#include "facewire/common/builtin_face_mesh.h"
#include "facewire/common/mesh_warper.h"
#include "facewire/receiver/reconstructor.h"

using namespace facewire;

namespace {

/* The canonical face at ~100 px inter-ocular distance, as in the project clips. */
common::FeatureVector face(cv::Size size)
{
	common::FeatureVector fv = common::BuiltinFaceMesh::canonicalLayout();
	const common::Point centre(size.width * 0.5f, size.height * 0.45f);
	for (common::Point &p : fv)
		p = centre + p * (size.width / 5.0f);
	return fv;
}

/* A feature vector a little moved and with the mouth opened, so every triangle changes. */
common::FeatureVector moved(const common::FeatureVector &fv, int frame)
{
	const float t = static_cast<float>(frame % 16) / 16.0f;
	common::FeatureVector out = fv;
	const auto s = common::SimilarityTransform::fromParams(1.0f + 0.03f * t, 0.05f * t, { 6.0f * t, -3.0f * t });
	for (common::Point &p : out)
		p = s.apply(p);
	for (std::size_t i = common::lm::kMouthInnerFirst + 5; i <= common::lm::kMouthInnerLast; ++i)
		out[i].y += 8.0f * t;
	return out;
}

void reconstruct(benchmark::State &state, receiver::MeshKind kind)
{
	cv::setNumThreads(1);
	const cv::Size size(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
	cv::Mat base(size, CV_8UC3);
	cv::randu(base, 0, 255);
	const common::FeatureVector fv = face(size);
	receiver::ReconstructorConfig config;
	config.mesh = kind;
	config.candidePath = FACEWIRE_SHARED_DIR "/models/candide3.wfm";
	auto rec = receiver::Reconstructor::create(config, base, fv);
	if (!rec) {
		state.SkipWithError(rec.error().c_str());
		return;
	}
	cv::Mat out;
	int frame = 0;
	for (auto _ : state) {
		(*rec)->render(moved(fv, frame++), out);
		benchmark::DoNotOptimize(out.data);
	}
}

void BM_ReconstructBuiltin(benchmark::State &state)
{
	reconstruct(state, receiver::MeshKind::Builtin);
}

void BM_ReconstructCandide3(benchmark::State &state)
{
	reconstruct(state, receiver::MeshKind::Candide3);
}

/* Map building alone, to tell rasterisation from remap. */
void BM_BuildMapOnly(benchmark::State &state)
{
	cv::setNumThreads(1);
	const cv::Size size(512, 512);
	const common::FeatureVector fv = face(size);
	auto mesh = common::BuiltinFaceMesh::create(fv, size);
	common::MeshWarper warper(size);
	std::vector<common::Point> v;
	(*mesh)->adapt(moved(fv, 7), v);
	for (auto _ : state) {
		warper.buildMap(v, (*mesh)->baseMesh().vertices, (*mesh)->baseMesh().triangles);
		benchmark::ClobberMemory();
	}
}

} /* namespace */

BENCHMARK(BM_ReconstructBuiltin)->Args({ 512, 512 })->Args({ 1280, 720 })->Unit(benchmark::kMillisecond)
	->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_ReconstructCandide3)->Args({ 512, 512 })->Unit(benchmark::kMillisecond)
	->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_BuildMapOnly)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
