/* SPDX-License-Identifier: MIT */
/* facewire-selector-sweep: the paper's, evenly spaced and error-bounded keyframes on one clip, at equal V and equal error. */
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>

#include "facewire/common/even_selector.h"
#include "facewire/common/landmark_filter.h"
#include "facewire/common/log.h"
#include "facewire/sender/dlib_face_analyzer.h"
#include "facewire/sender/file_frame_source.h"
#include "facewire/sender/stream_settings.h"

#include "selector_sweep.h"

using namespace facewire;
using nlohmann::json;

namespace {

/* Exit codes as facewire-eval's. */
constexpr int kExitFailed = 1, kExitUsage = 2, kExitInput = 3, kExitNoFace = 4;

struct Options {
	std::string input;
	std::string jsonPath;
	int maxFrames = 0;
	int frameStep = 1;
	bool quick = false;
	sender::StreamSettings stream;
};

double rounded(double v, double scale = 1e4)
{
	return std::isfinite(v) ? std::round(v * scale) / scale : 0.0;
}

json toJson(const tools::SelectorScore &s, double fps)
{
	return { { "keyframes", s.keyframes },
		 { "V", rounded(s.volumeRatio) },
		 { "mean_px", rounded(s.meanPx) },
		 { "p99_px", rounded(s.p99Px) },
		 { "max_px", rounded(s.maxPx) },
		 { "frame_worst_p99_px", rounded(s.frameWorstP99Px) },
		 { "mean_iod_pct", rounded(s.meanIod) },
		 { "p99_iod_pct", rounded(s.p99Iod) },
		 { "max_iod_pct", rounded(s.maxIod) },
		 { "keyframe_kbps", rounded(s.keyframeKbps, 100) },
		 { "wait_max_frames", s.waitMaxFrames },
		 { "wait_mean_frames", rounded(s.waitMeanFrames, 100) },
		 { "wait_max_ms", rounded(static_cast<double>(s.waitMaxFrames) * 1000.0 / fps, 10) },
		 { "frames_over_bound", s.framesOverBound } };
}

common::SelectorConfig paper(int n, float thr)
{
	common::SelectorConfig c;
	c.kind = common::SelectorKind::Paper;
	c.lookahead = n;
	c.threshold = thr;
	return c;
}

common::SelectorConfig bounded(int n, float eps, common::ThresholdMode unit, float step)
{
	common::SelectorConfig c;
	c.kind = common::SelectorKind::ErrorBounded;
	c.lookahead = n;
	c.maxError = eps;
	c.errorUnit = unit;
	c.quantStep = step;
	return c;
}

tools::SelectorScore even(const tools::LandmarkTrack &t, double period, float step)
{
	return tools::scoreEven(t, period, step);
}

/* Smallest x in [lo, hi] (geometric bisection) with count(x) <= target; hi if none. */
double bisect(double lo, double hi, int64_t target, const std::function<int64_t(double)> &count, int iterations = 22)
{
	if (count(lo) <= target)
		return lo;
	for (int i = 0; i < iterations; ++i) {
		const double mid = std::sqrt(lo * hi);
		(count(mid) <= target ? hi : lo) = mid;
	}
	return hi;
}

} /* namespace */

int main(int argc, char **argv)
{
	Options opt;
	std::string logLevel = "warn";
	CLI::App app{ "facewire-selector-sweep: runs dlib once on a clip, then the paper's keyframe selector, evenly "
		      "spaced keyframes and the error-bounded selector over a sweep, and writes each one's keyframe "
		      "ratio V, landmark error of the receiver's interpolation (px and % IOD), keyframe bits and latency, "
		      "plus comparisons at equal V and at equal maximum error, as JSON." };
	app.add_option("--input,-i", opt.input, "Clip")->required();
	app.add_option("--json", opt.jsonPath, "Write the results here (default: stdout)");
	app.add_option("--frames,-n", opt.maxFrames, "Analyse at most this many frames (0: all)")->check(CLI::NonNegativeNumber);
	app.add_option("--frame-step", opt.frameStep,
		       "Keep every S-th frame (S times faster motion per frame: a stand-in for quick head turns)")
		->check(CLI::Range(1, 8))->capture_default_str();
	app.add_flag("--quick", opt.quick, "A small sweep (tests)");
	app.add_flag("!--no-smooth", opt.stream.smooth, "Use the detector's raw landmarks");
	app.add_option("--quant-step", opt.stream.quantStep, "Coordinate step in pixels")->check(CLI::Range(1.0 / 64, 8.0))->capture_default_str();
	app.add_option("--model", opt.stream.modelPath, "dlib 68-point shape predictor")->capture_default_str();
	app.add_option("--log-level", logLevel, "trace, debug, info, warn, error, off")->capture_default_str();
	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		return app.exit(e) == 0 ? 0 : kExitUsage;
	}
	if (!common::setLogLevel(logLevel.c_str())) {
		std::fprintf(stderr, "facewire-selector-sweep: unknown log level '%s'\n", logLevel.c_str());
		return kExitUsage;
	}
	cv::setNumThreads(1);

	/* Analysis, once: the sender's analyser and smoothing. */
	auto source = sender::openFileSource(opt.input);
	if (!source) {
		std::fprintf(stderr, "facewire-selector-sweep: %s\n", source.error().c_str());
		return kExitInput;
	}
	sender::DlibAnalyzerConfig acfg;
	acfg.modelPath = opt.stream.modelPath;
	acfg.detectScale = opt.stream.detectScale;
	auto analyzer = sender::createDlibAnalyzer(acfg);
	if (!analyzer) {
		std::fprintf(stderr, "facewire-selector-sweep: %s\n", analyzer.error().c_str());
		return kExitFailed;
	}
	tools::LandmarkTrack track;
	track.fps = (*source)->fps() / opt.frameStep;
	common::LandmarkFilter filter(opt.stream.filter);
	sender::Frame frame;
	int64_t read = 0;
	while (opt.maxFrames <= 0 || static_cast<int64_t>(track.points.size()) < opt.maxFrames) {
		if ((*source)->read(frame) != sender::ReadStatus::Ok)
			break;
		if (read++ % opt.frameStep)
			continue;
		const sender::AnalysisResult r = (*analyzer)->analyze(frame.bgr);
		if (r.faceFound)
			track.points.push_back(opt.stream.smooth ? filter.filter(r.points, static_cast<float>(1.0 / track.fps))
								 : r.points);
		else {
			filter.reset();
			track.points.push_back(r.points);
		}
		track.faceFound.push_back(r.faceFound);
	}
	if (track.points.empty()) {
		std::fprintf(stderr, "facewire-selector-sweep: %s: no frames could be read\n", opt.input.c_str());
		return kExitInput;
	}
	if (std::find(track.faceFound.begin(), track.faceFound.end(), true) == track.faceFound.end()) {
		std::fprintf(stderr, "facewire-selector-sweep: %s: no face in %zu frames\n", opt.input.c_str(),
			     track.points.size());
		return kExitNoFace;
	}

	const float step = opt.stream.quantStep;
	const std::vector<int> paperN = opt.quick ? std::vector<int>{ 5 } : std::vector<int>{ 3, 5, 7 };
	const std::vector<float> paperThr = opt.quick ? std::vector<float>{ 4 } : std::vector<float>{ 1, 2, 3, 4, 6, 8 };
	const std::vector<double> periods = opt.quick ? std::vector<double>{ 2, 4 } : std::vector<double>{ 2, 3, 4, 5, 6, 7, 8, 10 };
	const std::vector<int> boundN = opt.quick ? std::vector<int>{ 5 } : std::vector<int>{ 5, 7, 10, 15, 30 };
	const std::vector<float> boundPx = opt.quick ? std::vector<float>{ 1.5f, 3 } : std::vector<float>{ 0.75f, 1, 1.5f, 2, 3, 4, 6 };
	const std::vector<float> boundIod = opt.quick ? std::vector<float>{} : std::vector<float>{ 0.01f, 0.02f, 0.03f, 0.05f };

	json runs = json::array();
	for (int n : paperN)
		for (float thr : paperThr) {
			json j = toJson(tools::scoreSelector(track, paper(n, thr), step), track.fps);
			j["selector"] = "paper";
			j["lookahead"] = n;
			j["threshold_px"] = thr;
			runs.push_back(j);
		}
	for (double p : periods) {
		json j = toJson(even(track, p, step), track.fps);
		j["selector"] = "even";
		j["period"] = p;
		j["lookahead"] = static_cast<int>(std::ceil(p));
		runs.push_back(j);
	}
	for (int n : boundN) {
		for (float eps : boundPx) {
			json j = toJson(tools::scoreSelector(track, bounded(n, eps, common::ThresholdMode::Pixels, step), step),
					track.fps);
			j["selector"] = "error-bounded";
			j["lookahead"] = n;
			j["max_error"] = eps;
			j["unit"] = "px";
			runs.push_back(j);
		}
		for (float eps : boundIod) {
			json j = toJson(tools::scoreSelector(track, bounded(n, eps, common::ThresholdMode::InterOcular, step), step),
					track.fps);
			j["selector"] = "error-bounded";
			j["lookahead"] = n;
			j["max_error"] = rounded(eps * 100.0);
			j["unit"] = "%iod";
			runs.push_back(j);
		}
	}

	/*
	 * Matched comparisons at the paper's latency (the same N): evenly spaced
	 * at the period giving the paper's keyframe count, error-bounded at the
	 * smallest bound that needs no more keyframes; and at the paper's maximum
	 * error, the fewest keyframes each of the others needs.
	 */
	json equalV = json::array(), equalError = json::array();
	for (int n : paperN)
		for (float thr : paperThr) {
			const tools::SelectorScore p = tools::scoreSelector(track, paper(n, thr), step);
			/* The shortest period (most keyframes) that needs no more than the paper's. */
			const double period = bisect(1.0, static_cast<double>(n), p.keyframes, [&](double q) {
				common::EvenSelector sel(q);
				int64_t count = 0;
				bool inRun = false;
				for (std::size_t f = 0; f < track.points.size(); ++f) {
					if (!track.faceFound[f]) {
						count += inRun && sel.flush().has_value();
						inRun = false;
						continue;
					}
					count += sel.push(static_cast<int64_t>(f)).has_value();
					inRun = true;
				}
				return count + (sel.flush().has_value() ? 1 : 0);
			});
			const double eps = bisect(0.05, 200.0, p.keyframes, [&](double e) {
				return tools::countKeyframes(track, bounded(n, static_cast<float>(e), common::ThresholdMode::Pixels, step));
			});
			json row = { { "lookahead", n }, { "threshold_px", thr } };
			row["paper"] = toJson(p, track.fps);
			row["even"] = toJson(even(track, period, step), track.fps);
			row["even"]["period"] = rounded(period);
			row["error_bounded"] = toJson(
				tools::scoreSelector(track, bounded(n, static_cast<float>(eps), common::ThresholdMode::Pixels, step), step),
				track.fps);
			row["error_bounded"]["max_error_px"] = rounded(eps);
			/* A longer lookahead is allowed: the same count with longer gaps where nothing moves, at its latency. */
			row["error_bounded_longer"] = json::array();
			for (int l : boundN) {
				if (l <= n)
					continue;
				const double e = bisect(0.05, 200.0, p.keyframes, [&](double x) {
					return tools::countKeyframes(track, bounded(l, static_cast<float>(x), common::ThresholdMode::Pixels, step));
				});
				json j = toJson(tools::scoreSelector(track, bounded(l, static_cast<float>(e), common::ThresholdMode::Pixels, step), step),
						track.fps);
				j["lookahead"] = l;
				j["max_error_px"] = rounded(e);
				row["error_bounded_longer"].push_back(j);
			}
			equalV.push_back(row);

			/* Equal maximum error: the bound set to what the paper's selector reached. */
			json e = { { "lookahead", n }, { "threshold_px", thr }, { "target_max_px", rounded(p.maxPx) } };
			e["paper"] = toJson(p, track.fps);
			e["error_bounded"] = toJson(
				tools::scoreSelector(track, bounded(n, static_cast<float>(p.maxPx), common::ThresholdMode::Pixels, step), step),
				track.fps);
			/* Evenly spaced: the longest period up to N (same latency) whose maximum error is no larger. */
			double bestPeriod = 1.0;
			tools::SelectorScore bestEven = even(track, 1.0, step);
			for (double q = 1.05; q <= n + 1e-9; q += 0.05) {
				tools::SelectorScore s = even(track, q, step);
				if (s.maxPx <= p.maxPx && s.keyframes < bestEven.keyframes) {
					bestEven = std::move(s);
					bestPeriod = q;
				}
			}
			e["even"] = toJson(bestEven, track.fps);
			e["even"]["period"] = rounded(bestPeriod);
			e["error_bounded_longer"] = json::array();
			for (int l : boundN) {
				if (l <= n)
					continue;
				json j = toJson(tools::scoreSelector(track, bounded(l, static_cast<float>(p.maxPx), common::ThresholdMode::Pixels, step), step),
						track.fps);
				j["lookahead"] = l;
				e["error_bounded_longer"].push_back(j);
			}
			equalError.push_back(e);
		}

	int64_t faces = std::count(track.faceFound.begin(), track.faceFound.end(), true);
	json out = { { "input", opt.input },
		     { "frames", track.points.size() },
		     { "faces_found", faces },
		     { "fps", rounded(track.fps, 1000) },
		     { "frame_step", opt.frameStep },
		     { "smooth", opt.stream.smooth },
		     { "quant_step", step },
		     { "runs", runs },
		     { "equal_v", equalV },
		     { "equal_max_error", equalError } };
	if (opt.jsonPath.empty()) {
		std::cout << out.dump(1) << "\n";
		return 0;
	}
	std::ofstream f(opt.jsonPath);
	f << out.dump(1) << "\n";
	if (!f) {
		std::fprintf(stderr, "facewire-selector-sweep: cannot write %s\n", opt.jsonPath.c_str());
		return kExitFailed;
	}
	return 0;
}
