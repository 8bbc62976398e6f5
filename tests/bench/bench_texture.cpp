/* SPDX-License-Identifier: MIT */
/* The base texture on thin links: AVIF, WebP and JPEG at 2-8 KB, bytes against face PSNR, search and decode time. */
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/image_codec.h"
#include "facewire/common/image_metrics.h"
#include "facewire/common/landmarks.h"
#include "facewire/receiver/reconstructor.h"
#include "facewire/sender/dlib_face_analyzer.h"
#include "facewire/sender/file_frame_source.h"
#include "facewire/sender/texture_encoder.h"

/*
 * Run (docs/texture-coding.md has the table this gives):
 *   build/bin/facewire_bench --benchmark_filter='Texture' --benchmark_format=json \
 *       --benchmark_out=texture.json
 * Per image (the six clips' first frames and the astronaut): the texture's
 * bytes, its face PSNR (decoded, scaled up bicubic as the receiver does,
 * RGB over the landmark box + 10%, the eval tool's face box), and for the
 * clips the reconstruction's face PSNR: the first kReconFrames frames
 * warped from that texture with their own (every-frame) landmarks, mean of
 * per-frame face PSNR. Times are per image, median over the images.
 */

namespace {

using namespace facewire;

constexpr int kReconFrames = 30;

struct BenchImage {
	std::string name;
	cv::Mat frame0;
	cv::Rect face0;
	common::FeatureVector fv0;
	std::vector<cv::Mat> frames; /* 1 .. kReconFrames - 1, with their landmarks and face boxes */
	std::vector<common::FeatureVector> fvs;
	std::vector<cv::Rect> faces;
};

cv::Rect faceBox(const common::FeatureVector &fv, cv::Size size)
{
	const cv::Rect2f r = common::landmarkBox(fv, 0.1f);
	const cv::Rect box(cv::Point(static_cast<int>(std::floor(r.x)), static_cast<int>(std::floor(r.y))),
			   cv::Point(static_cast<int>(std::ceil(r.x + r.width)), static_cast<int>(std::ceil(r.y + r.height))));
	return box & cv::Rect(cv::Point(0, 0), size);
}

const std::vector<BenchImage> &images()
{
	static const std::vector<BenchImage> all = [] {
		std::vector<BenchImage> out;
		cv::setNumThreads(1);
		auto analyzer = sender::createDlibAnalyzer();
		if (!analyzer.ok())
			return out;
		std::vector<std::string> paths;
		const std::filesystem::path dir = std::string(FACEWIRE_SHARED_DIR) + "/clips";
		if (std::filesystem::is_directory(dir))
			for (const auto &e : std::filesystem::directory_iterator(dir))
				if (e.path().extension() == ".mp4")
					paths.push_back(e.path().string());
		std::sort(paths.begin(), paths.end());
		for (const std::string &p : paths) {
			auto src = sender::openFileSource(p);
			if (!src.ok())
				continue;
			(*analyzer)->reset();
			BenchImage img;
			img.name = std::filesystem::path(p).stem().string();
			sender::Frame f;
			for (int i = 0; i < kReconFrames && (*src)->read(f) == sender::ReadStatus::Ok; ++i) {
				const sender::AnalysisResult r = (*analyzer)->analyze(f.bgr);
				if (!r.faceFound)
					break;
				if (i == 0) {
					img.frame0 = f.bgr.clone();
					img.fv0 = r.points;
					img.face0 = faceBox(r.points, f.bgr.size());
				} else {
					img.frames.push_back(f.bgr.clone());
					img.fvs.push_back(r.points);
					img.faces.push_back(faceBox(r.points, f.bgr.size()));
				}
			}
			if (!img.frame0.empty())
				out.push_back(std::move(img));
		}
		const cv::Mat astro = cv::imread("/usr/lib/python3/dist-packages/skimage/data/astronaut.png", cv::IMREAD_COLOR);
		if (!astro.empty()) {
			const sender::AnalysisResult r = (*analyzer)->analyze(astro);
			if (r.faceFound)
				out.push_back({ "astronaut", astro, faceBox(r.points, astro.size()), r.points, {}, {}, {} });
		}
		return out;
	}();
	return all;
}

/* The decoded texture at the frame's size, as ReceiverCore makes it. */
cv::Mat received(const sender::TextureImage &t, cv::Size frame)
{
	auto d = common::decodeImage(t.bytes, {});
	if (!d)
		return {};
	cv::Mat up = d->bgr;
	if (up.size() != frame)
		cv::resize(d->bgr, up, frame, 0, 0, cv::INTER_CUBIC);
	return up;
}

/* Mean face PSNR of the clip's frames warped from `base`; NaN without frames. */
double reconstructionFacePsnr(const BenchImage &img, const cv::Mat &base)
{
	if (img.frames.empty())
		return std::nan("");
	auto r = receiver::Reconstructor::create({}, base, img.fv0);
	if (!r.ok())
		return std::nan("");
	double sum = 0;
	cv::Mat out;
	for (std::size_t i = 0; i < img.frames.size(); ++i) {
		(*r)->render(img.fvs[i], out);
		sum += common::psnr(img.frames[i](img.faces[i]), out(img.faces[i]));
	}
	return sum / static_cast<double>(img.frames.size());
}

double median(std::vector<double> v)
{
	if (v.empty())
		return 0;
	std::sort(v.begin(), v.end());
	return v[v.size() / 2];
}

/* args: format (sender::TextureFormat, or 5), budget in bytes (0: none, quality 85). */
void BM_TextureSearch(benchmark::State &state)
{
	/* 5: AVIF searched at its final speed (avifSearchSpeed -1). */
	const bool slowSearch = state.range(0) == 5;
	const auto format = slowSearch ? sender::TextureFormat::Avif : static_cast<sender::TextureFormat>(state.range(0));
	const auto budget = static_cast<std::size_t>(state.range(1));
	const auto &all = images();
	if (all.empty()) {
		state.SkipWithError("no clips and no astronaut photo");
		return;
	}
	std::vector<double> ms;
	for (auto _ : state) {
		double bytes = 0, psnrSum = 0, reconSum = 0;
		int reconCount = 0;
		for (const BenchImage &img : all) {
			sender::TextureEncoderConfig c;
			c.format = format;
			c.quality = 85;
			c.budgetBytes = budget;
			c.scoreRegion = img.face0;
			if (slowSearch)
				c.avifSearchSpeed = -1;
			const auto t0 = std::chrono::steady_clock::now();
			const sender::TextureImage t = sender::encodeTexture(img.frame0, c);
			ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
			state.PauseTiming();
			const cv::Mat base = received(t, img.frame0.size());
			const double facePsnr = common::psnr(img.frame0(img.face0), base(img.face0));
			const double recon = reconstructionFacePsnr(img, base);
			state.counters["bytes_" + img.name] = static_cast<double>(t.bytes.size());
			state.counters["face_" + img.name] = facePsnr;
			state.counters["width_" + img.name] = t.size.width;
			state.counters["quality_" + img.name] = t.quality;
			state.counters["encodes_" + img.name] = t.encodes;
			if (!std::isnan(recon)) {
				state.counters["recon_" + img.name] = recon;
				reconSum += recon;
				++reconCount;
			}
			bytes += static_cast<double>(t.bytes.size());
			psnrSum += facePsnr;
			state.ResumeTiming();
		}
		state.counters["bytes_mean"] = bytes / static_cast<double>(all.size());
		state.counters["face_mean"] = psnrSum / static_cast<double>(all.size());
		if (reconCount > 0)
			state.counters["recon_mean"] = reconSum / reconCount;
	}
	state.counters["search_median_ms"] = median(ms);
}

/*
 * Not on the wire yet (docs/texture-coding.md, "Crop"): the texture cut to
 * the landmark box enlarged by state.range(2) percent on each side, the
 * rest of the frame filled by repeating the crop's border (what a receiver
 * without those pixels could do). args: format, budget, margin %.
 */
void BM_TextureSearchCropped(benchmark::State &state)
{
	const auto format = static_cast<sender::TextureFormat>(state.range(0));
	const auto budget = static_cast<std::size_t>(state.range(1));
	const float margin = static_cast<float>(state.range(2)) / 100.0f;
	const auto &all = images();
	if (all.empty()) {
		state.SkipWithError("no clips and no astronaut photo");
		return;
	}
	for (auto _ : state) {
		double psnrSum = 0, reconSum = 0, areaSum = 0;
		int reconCount = 0;
		for (const BenchImage &img : all) {
			const cv::Size size = img.frame0.size();
			const cv::Rect2f wide = common::landmarkBox(img.fv0, margin);
			cv::Rect c(cv::Point(static_cast<int>(std::floor(wide.x)), static_cast<int>(std::floor(wide.y))),
				   cv::Point(static_cast<int>(std::ceil(wide.x + wide.width)), static_cast<int>(std::ceil(wide.y + wide.height))));
			c &= cv::Rect(cv::Point(0, 0), size);
			sender::TextureEncoderConfig cfg;
			cfg.format = format;
			cfg.budgetBytes = budget;
			cfg.scoreRegion = (img.face0 & c) - c.tl();
			const sender::TextureImage t = sender::encodeTexture(img.frame0(c).clone(), cfg);
			state.PauseTiming();
			const cv::Mat part = received(t, c.size());
			cv::Mat base;
			cv::copyMakeBorder(part, base, c.y, size.height - c.y - c.height, c.x, size.width - c.x - c.width,
					   cv::BORDER_REPLICATE);
			const double facePsnr = common::psnr(img.frame0(img.face0), base(img.face0));
			const double recon = reconstructionFacePsnr(img, base);
			state.counters["bytes_" + img.name] = static_cast<double>(t.bytes.size());
			state.counters["face_" + img.name] = facePsnr;
			state.counters["crop_area_" + img.name] = static_cast<double>(c.area()) / size.area();
			if (!std::isnan(recon)) {
				state.counters["recon_" + img.name] = recon;
				reconSum += recon;
				++reconCount;
			}
			psnrSum += facePsnr;
			areaSum += static_cast<double>(c.area()) / size.area();
			state.ResumeTiming();
		}
		state.counters["face_mean"] = psnrSum / static_cast<double>(all.size());
		state.counters["crop_area_mean"] = areaSum / static_cast<double>(all.size());
		if (reconCount > 0)
			state.counters["recon_mean"] = reconSum / reconCount;
	}
}

/* Decode only (what the receiver pays once per session): the 4 KB texture of each image. */
void BM_TextureDecode(benchmark::State &state)
{
	const auto format = static_cast<sender::TextureFormat>(state.range(0));
	const auto &all = images();
	if (all.empty()) {
		state.SkipWithError("no clips and no astronaut photo");
		return;
	}
	std::vector<std::vector<uint8_t>> textures;
	for (const BenchImage &img : all) {
		sender::TextureEncoderConfig c;
		c.format = format;
		c.budgetBytes = state.range(1) > 0 ? static_cast<std::size_t>(state.range(1)) : 0;
		textures.push_back(sender::encodeTexture(img.frame0, c).bytes);
	}
	std::size_t i = 0;
	std::vector<double> ms;
	for (auto _ : state) {
		const auto t0 = std::chrono::steady_clock::now();
		auto d = common::decodeImage(textures[i++ % textures.size()], {});
		benchmark::DoNotOptimize(d);
		ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
	}
	state.counters["decode_median_ms"] = median(ms);
}

constexpr int kAvif = static_cast<int>(sender::TextureFormat::Avif);
constexpr int kWebp = static_cast<int>(sender::TextureFormat::Webp);
constexpr int kJpeg = static_cast<int>(sender::TextureFormat::Jpeg);
constexpr int kAvifSlowSearch = 5;

void searchArgs(benchmark::internal::Benchmark *b)
{
	b->Args({ kJpeg, 0 }); /* the q85 JPEG of today */
	for (int format : { kAvif, kWebp, kJpeg })
		for (int bytes : { 600, 2000, 3000, 4000, 6000, 8000 })
			b->Args({ format, bytes });
	/* The search at the final speed (aom 6) throughout, for comparison: format 5 = AVIF without the fast search. */
	for (int bytes : { 600, 2000, 4000 })
		b->Args({ kAvifSlowSearch, bytes });
}

BENCHMARK(BM_TextureSearch)->Apply(searchArgs)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TextureSearchCropped)
	->Args({ kAvif, 600, 50 })
	->Args({ kAvif, 2000, 50 })
	->Args({ kAvif, 4000, 50 })
	->Args({ kAvif, 600, 25 })
	->Iterations(1)
	->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TextureDecode)
	->Args({ kAvif, 4000 })
	->Args({ kWebp, 4000 })
	->Args({ kJpeg, 4000 })
	->Args({ kJpeg, 0 })
	->Unit(benchmark::kMillisecond);

} /* namespace */
