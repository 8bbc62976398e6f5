/* SPDX-License-Identifier: MIT */
/* facewire-eval: the paper's measurements on a clip, through the real wire format. */
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spawn.h>
#include <sys/wait.h>

#include "facewire/common/finite_range.h"
#include "facewire/common/log.h"
#include "facewire/receiver/sink_factory.h"

#include "codec_compare.h"
#include "eval_run.h"
#include "rate_sweep.h"
#include "video_writer.h"

extern char **environ;

using namespace facewire;
using namespace facewire::tools;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

/* Exit codes, documented in docs/evaluation.md. */
constexpr int kExitUsage = 2;
constexpr int kExitInput = 3;
constexpr int kExitNoFace = 4;
constexpr int kExitFailed = 1;

json number(double v)
{
	/* JSON has no NaN: a metric that could not be measured is null. */
	return std::isfinite(v) ? json(v) : json(nullptr);
}

/* Float settings as the user typed them (0.01, not 0.0099999998). */
double rounded(float v)
{
	return std::round(static_cast<double>(v) * 1e6) / 1e6;
}

json metricsJson(const common::FrameMetrics &m)
{
	return {
		{ "mse1", number(m.mse1) }, { "mse4", number(m.mse4) }, { "mse9", number(m.mse9) },
		{ "d_energy", number(m.dEnergy) }, { "d_correlation", number(m.dCorrelation) },
		{ "d_contrast", number(m.dContrast) }, { "d_homogeneity", number(m.dHomogeneity) },
		{ "psnr_db", number(m.psnrDb) }, { "psnr_y_db", number(m.psnrYDb) },
		{ "psnr_face_db", number(m.psnrFaceDb) }, { "psnr_face_y_db", number(m.psnrFaceYDb) },
		{ "ssim", number(m.ssim) },
	};
}

json modeJson(const ModeResult &r)
{
	json j = metricsJson(r.summary.mean);
	j["std"] = metricsJson(r.summary.std);
	j["keyframes"] = r.keyframes.size();
	j["volume_ratio"] = r.volumeRatio;
	j["wire_bytes"] = {
		{ "session", r.wire.sessionBytes },
		{ "texture", r.wire.textureBytes },
		{ "keyframes", r.wire.keyframeBytes },
		{ "bye", r.wire.byeBytes },
		{ "total", r.wireTotal },
	};
	j["datagrams"] = {
		{ "session", r.wire.sessionDatagrams },
		{ "texture", r.wire.textureDatagrams },
		{ "keyframes", r.wire.keyframeDatagrams },
		{ "bye", r.wire.byeDatagrams },
	};
	j["keyframe_kbps"] = r.keyframeKbps;
	j["keyframe_payload_bytes_mean"] =
		r.wire.keyframeDatagrams ? static_cast<double>(r.wire.keyframeBytes) / static_cast<double>(r.wire.keyframeDatagrams) : 0.0;
	j["frames_held"] = r.framesHeld;
	j["decoded_point_error_px"] = { { "p99", r.decodedErrorP99 }, { "max", r.decodedErrorMax } };
	return j;
}

json rateSweepJson(const SweepResult &sweep)
{
	json list = json::array();
	for (const SweepPoint &p : sweep.points) {
		const SweepMeasures &m = p.measures;
		json j = {
			{ "system", p.system }, { "target_kbps", p.targetKbps }, { "actual_kbps", p.actualKbps },
			{ "within_budget", p.withinBudget }, { "ok", p.ok },
		};
		if (!p.ok) {
			j["error"] = p.error;
			list.push_back(j);
			continue;
		}
		j["psnr_y_db"] = number(m.psnrYDb);
		j["ssim_y"] = number(m.ssimY);
		j["psnr_face_db"] = number(m.psnrFaceDb);
		j["gmsd"] = number(m.gmsd);
		j["brisque"] = number(m.brisque);
		j["fps"] = p.fps;
		j["landmark_error_iod"] = number(m.landmarkErrorIod);
		j["landmark_error_iod_p95"] = number(m.landmarkErrorIodP95);
		j["iris_error_iod"] = number(m.irisErrorIod);
		j["iris_error_iod_p95"] = number(m.irisErrorIodP95);
		j["landmark_frames"] = m.landmarkFrames;
		j["output_faces_missing"] = m.outputFacesMissing;
		j["iris_frames"] = m.irisFrames;
		json v = { { "width", p.width }, { "height", p.height }, { "fps", p.fps },
			   { "variants_tried", p.variantsTried } };
		if (p.system == "facewire") {
			v["lookahead"] = p.lookahead;
			v["threshold"] = p.threshold;
			v["quant_step"] = p.quantStep;
			v["texture_quality"] = p.textureQuality;
			v["texture_format"] = p.textureFormat;
			v["texture_bytes"] = p.textureBytes;
			v["keyframe_bytes"] = p.keyframeBytes;
			v["other_bytes"] = p.otherBytes;
			v["datagrams"] = p.datagrams;
			v["keyframes_per_s"] = p.keyframesPerSecond;
			v["wire_kbps_udp"] = p.wireKbpsUdp;
		}
		j["variant"] = v;
		list.push_back(j);
	}
	return list;
}

const char *thresholdModeName(common::ThresholdMode m)
{
	return m == common::ThresholdMode::Pixels ? "px" : "iod";
}

/* Runs /usr/bin/python3 make_report.py; the report needs Debian's matplotlib. */
int runReportScript(const fs::path &json, const fs::path &dir)
{
	fs::path script = fs::path(FACEWIRE_SOURCE_DIR) / "tools/report/make_report.py";
	if (const char *env = std::getenv("FACEWIRE_REPORT_SCRIPT"))
		script = env;
	const std::string py = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
	std::vector<std::string> args = { py, script.string(), "--json", json.string(), "--out", dir.string() };
	std::vector<char *> argv;
	for (auto &a : args)
		argv.push_back(a.data());
	argv.push_back(nullptr);
	pid_t pid;
	if (posix_spawnp(&pid, py.c_str(), nullptr, nullptr, argv.data(), environ) != 0)
		return -1;
	int status = 0;
	waitpid(pid, &status, 0);
	return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string hexDump(const std::vector<uint8_t> &bytes)
{
	std::string out;
	for (std::size_t i = 0; i < bytes.size(); i += 16) {
		out += fmt::format("{:04x} ", i);
		for (std::size_t j = i; j < std::min(bytes.size(), i + 16); ++j)
			out += fmt::format(" {:02x}", bytes[j]);
		out += "\n";
	}
	return out;
}

} /* namespace */

int main(int argc, char **argv)
{
	EvalOptions opt;
	std::string thresholdMode = "px";
	std::string selectorName = "paper", maxError, operatingPoint = "paper";
	std::string textureFormat = "auto";
	std::string logLevel = "info";
	bool quiet = false;

	CLI::App app{ "facewire-eval: keyframe selection, wire encoding and reconstruction of a clip, "
		      "measured the way the paper measures it (modes `key`: every frame's feature vector "
		      "sent, `interp`: keyframes only)." };
	app.add_option("--input,-i", opt.input, "Clip, image, image directory or printf pattern")->required();
	app.add_option("--frames,-n", opt.maxFrames, "Use at most this many frames (0: all)")->check(CLI::NonNegativeNumber);
	app.add_option("--operating-point", operatingPoint,
		       "Keyframe stream as facewire-sender makes it: paper (the paper's selector, N 5, 1 px steps) or thin "
		       "(error-bounded, N 7, 14 px, 1.5 px steps, 1 px slack); auto is paper here (no link rate). -N, "
		       "--selector, --max-error, --quant-step and --coord-tolerance given by hand win (and --sweep's, "
		       "--rate-sweep's own N and steps)")
		->check(CLI::IsMember({ "auto", "paper", "thin" }))
		->capture_default_str();
	app.add_option("--lookahead,-N", opt.stream.selector.lookahead, "Predictive frames N of the selector")
		->check(CLI::Range(1, 64))->capture_default_str();
	app.add_option("--threshold,-t", opt.stream.selector.threshold, "Reversal threshold (pixels, or IOD fraction)")
		->check(CLI::PositiveNumber)->capture_default_str();
	app.add_option("--threshold-mode", thresholdMode, "px (paper) or iod (fraction of the inter-ocular distance)")
		->check(CLI::IsMember({ "px", "iod" }))->capture_default_str();
	app.add_option("--point-prediction", opt.stream.pointPrediction,
		       "Wire v2: predict each point's residual from its parent in the face's prediction tree (tree) "
		       "or from the point numbered before it (chain, v1's)")
		->transform(CLI::CheckedTransformer(sender::pointPredictionNames(), CLI::ignore_case));
	app.add_option("--quant-step", opt.stream.quantStep, "Quantisation step of coordinates in pixels")
		->check(CLI::Range(1.0 / 64, 8.0))->capture_default_str();
	app.add_option("--coord-tolerance", opt.stream.coordTolerance,
		       "Send a coordinate up to this far (px) from where it was measured when that makes its record cheaper (0: the nearest step)")
		->check(common::finiteRange(0.0, 8.0))->capture_default_str();
	app.add_option("--selector", selectorName,
		       "Keyframe selector: paper (Fig. 3 reversals), even (every N-th frame) or error-bounded "
		       "(the receiver's interpolation kept within --max-error; N is its longest gap)")
		->check(CLI::IsMember({ "paper", "even", "error-bounded" }))->capture_default_str();
	app.add_option("--max-error", maxError, "error-bounded: the bound on every point, e.g. 6px or 5%iod (default 6px)");
	app.add_option("--texture-quality", opt.stream.textureQuality, "JPEG quality of the base texture")
		->check(CLI::Range(1, 100))->capture_default_str();
	app.add_flag("!--no-smooth", opt.stream.smooth, "Send the detector's raw landmarks (no One-Euro smoothing)");
	app.add_flag("--smooth-selection-only", opt.stream.smoothSelectionOnly,
		     "Smooth only the points the keyframe selector sees; send the raw ones");
	app.add_option("--smooth-cutoff", opt.stream.filter.minCutoffHz, "One-Euro minimum cut-off, Hz")
		->check(CLI::Range(0.01, 100.0))->capture_default_str();
	app.add_option("--smooth-beta", opt.stream.filter.beta, "One-Euro speed coefficient, 1/px")
		->check(CLI::Range(0.0, 10.0))->capture_default_str();
	app.add_option("--mesh", opt.mesh, "builtin or candide3")->check(CLI::IsMember({ "builtin", "candide3" }))->capture_default_str();
	app.add_option("--candide", opt.candidePath, "CANDIDE-3 .wfm file (with --mesh candide3)");
	app.add_option("--model", opt.stream.modelPath, "dlib 68-point shape predictor")->capture_default_str();
	app.add_option("--detect-scale", opt.stream.detectScale, "Downscale of the frame for face detection")
		->check(CLI::Range(0.1, 1.0))->capture_default_str();
	app.add_option("--json", opt.jsonPath, "Write the results as JSON here");
	app.add_option("--report", opt.reportDir, "Write an HTML report (and frames, plots) into this directory");
	app.add_option("--video", opt.videoPath, "Write the interp reconstruction as an H.264 video");
	app.add_option("--y4m", opt.y4mPath, "Write the interp reconstruction as raw YUV4MPEG2 (what a receiver's y4m sink gets)");
	app.add_option("--dump-keyframes", opt.dumpKeyframesPath, "Write a hex dump of KEYFRAME datagrams here");
	app.add_option("--landmarks", opt.landmarksPath, "Write every frame's feature vector as CSV here (the detector's raw points, before the sender's smoothing)");
	app.add_flag("--sweep", opt.sweep, "Also run N in {3,5,7} x several thresholds (paper Fig. 6)");
	app.add_flag("--compare-codecs", opt.compareCodecs, "Encode the clip with x264/AV1 at the same bits and score them");
	app.add_option("--rate-sweep", opt.rateSweep,
		       "Total rates in kbit/s, e.g. 2,4,8,16,32: facewire (texture included) and x264, SVT-AV1, "
		       "libaom 2-pass at each, every measure (JSON rate_sweep)");
	app.add_option("--texture-format", textureFormat,
		       "Rate sweep: the texture's format within each budget (auto: AVIF, as the sender daemon's)")
		->check(CLI::IsMember({ "auto", "avif", "webp", "jpeg" }))
		->capture_default_str();
	app.add_option("--brisque-stride", opt.brisqueStride, "Rate sweep: BRISQUE on every n-th output frame")
		->check(CLI::Range(1, 1000))->capture_default_str();
	app.add_flag("--quiet,-q", quiet, "No progress lines");
	app.add_option("--log-level", logLevel, "trace, debug, info, warn, error, off")->capture_default_str();
	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		/* --help exits 0; every malformed command line is one documented code. */
		return app.exit(e) == 0 ? 0 : kExitUsage;
	}

	opt.progress = !quiet;
	std::vector<double> sweepRates;
	if (!opt.rateSweep.empty()) {
		auto rates = parseRates(opt.rateSweep);
		if (!rates) {
			fmt::print(stderr, "facewire-eval: --rate-sweep: {}\n", rates.error());
			return kExitUsage;
		}
		sweepRates = *rates;
	}
	{
		sender::GivenFlags given;
		given.lookahead = app.count("--lookahead") > 0;
		given.selector = app.count("--selector") > 0;
		given.maxError = app.count("--max-error") > 0;
		given.quantStep = app.count("--quant-step") > 0;
		given.coordTolerance = app.count("--coord-tolerance") > 0;
		const auto point = sender::operatingPointFromFlag(operatingPoint, 0);
		if (!point) {
			fmt::print(stderr, "facewire-eval: {}\n", point.error());
			return kExitUsage;
		}
		sender::fillFromOperatingPoint(*point, given, opt.stream, selectorName, maxError);
		operatingPoint = sender::operatingPointName(*point);
	}
	opt.stream.selector.mode = thresholdMode == "px" ? common::ThresholdMode::Pixels : common::ThresholdMode::InterOcular;
	/* After --quant-step: the error-bounded selector models the stream's rounding. */
	auto selector = sender::selectorFromFlags(opt.stream, selectorName, maxError);
	if (!selector) {
		fmt::print(stderr, "facewire-eval: {}\n", selector.error());
		return kExitUsage;
	}
	opt.stream.selector = *selector;
	opt.textureFormat = sender::parseTextureFormat(textureFormat).value_or(sender::TextureFormat::Auto);
	if (!common::setLogLevel(logLevel.c_str())) {
		fmt::print(stderr, "facewire-eval: unknown log level '{}'\n", logLevel);
		return kExitUsage;
	}
	if (opt.mesh == "candide3" && opt.candidePath.empty()) {
		fmt::print(stderr, "facewire-eval: --mesh candide3 needs --candide PATH/candide3.wfm\n");
		return kExitUsage;
	}
	if (!fs::exists(opt.input)) {
		fmt::print(stderr, "facewire-eval: {}: no such file or directory\n", opt.input);
		return kExitInput;
	}
	/* Timings are per core, as the targets are stated. */
	cv::setNumThreads(1);

	auto clipResult = loadAndAnalyse(opt);
	if (!clipResult) {
		fmt::print(stderr, "facewire-eval: {}\n", clipResult.error());
		return clipResult.error().find("no face") != std::string::npos ? kExitNoFace : kExitInput;
	}
	const ClipData &clip = *clipResult;
	const std::size_t n = clip.frames.size();

	auto base = encodeBaseTexture(clip, opt.stream.textureQuality);
	if (!base) {
		fmt::print(stderr, "facewire-eval: {}\n", base.error());
		return kExitFailed;
	}

	/* A few frames, spread over the clip, for the report's side-by-side view. */
	std::set<int64_t> sampleFrames;
	fs::path framesDir;
	if (!opt.reportDir.empty()) {
		for (int i = 0; i < 4; ++i)
			sampleFrames.insert(static_cast<int64_t>((static_cast<double>(i) + 0.5) * static_cast<double>(n) / 4.0));
		framesDir = fs::path(opt.reportDir) / "frames";
		std::error_code ec;
		fs::create_directories(framesDir, ec);
		if (ec) {
			fmt::print(stderr, "facewire-eval: cannot create {}: {}\n", framesDir.string(), ec.message());
			return kExitFailed;
		}
	}
	auto sampler = [&](const char *tag) -> FrameCallback {
		if (sampleFrames.empty())
			return {};
		return [&, tag](int64_t f, const cv::Mat &img) {
			if (sampleFrames.count(f))
				cv::imwrite((framesDir / fmt::format("{:06d}_{}.png", f, tag)).string(), img);
		};
	};

	if (opt.progress)
		FW_LOG(Eval, info, "mode key: every frame's feature vector");
	auto key = runMode(clip, *base, opt, opt.stream.selector, sender::KeyframeMode::Every, sampler("key"));
	if (!key) {
		fmt::print(stderr, "facewire-eval: key mode: {}\n", key.error());
		return kExitFailed;
	}

	VideoWriter video;
	if (!opt.videoPath.empty()) {
		if (auto err = video.open(opt.videoPath, clip.size, clip.fps); !err.empty()) {
			fmt::print(stderr, "facewire-eval: --video {}: {}\n", opt.videoPath, err);
			return kExitFailed;
		}
	}
	std::unique_ptr<receiver::FrameSink> y4m;
	if (!opt.y4mPath.empty()) {
		auto sink = receiver::createSink("y4m:" + opt.y4mPath);
		std::string err = sink ? (*sink)->open(clip.size, clip.fps) : sink.error();
		if (!err.empty()) {
			fmt::print(stderr, "facewire-eval: --y4m {}: {}\n", opt.y4mPath, err);
			return kExitFailed;
		}
		y4m = std::move(*sink);
	}
	FrameCallback interpSample = sampler("interp");
	if (opt.progress)
		FW_LOG(Eval, info, "mode interp: keyframes only (N = {}, threshold {} {})", opt.stream.selector.lookahead,
		       opt.stream.selector.threshold, thresholdModeName(opt.stream.selector.mode));
	auto interp = runMode(clip, *base, opt, opt.stream.selector, sender::KeyframeMode::Interp,
			      [&](int64_t f, const cv::Mat &img) {
				      if (interpSample)
					      interpSample(f, img);
				      if (video.isOpen())
					      video.write(img);
				      if (y4m)
					      y4m->write(img, f);
			      });
	if (!interp) {
		fmt::print(stderr, "facewire-eval: interp mode: {}\n", interp.error());
		return kExitFailed;
	}
	if (video.isOpen() && !video.close()) {
		fmt::print(stderr, "facewire-eval: ffmpeg failed writing {}\n", opt.videoPath);
		return kExitFailed;
	}
	if (y4m)
		y4m->close();
	const ModeResult baseline = runBaseline(clip, *base, sampler("baseline"));
	if (!sampleFrames.empty())
		for (int64_t f : sampleFrames)
			cv::imwrite((framesDir / fmt::format("{:06d}_input.png", f)).string(),
				    clip.frames[static_cast<std::size_t>(f)]);

	const double duration = static_cast<double>(n) / clip.fps;
	json out;
	out["input"] = opt.input;
	out["frames"] = n;
	out["width"] = clip.size.width;
	out["height"] = clip.size.height;
	out["fps"] = clip.fps;
	out["duration_s"] = duration;
	out["truncated"] = clip.truncated;
	if (clip.truncated)
		out["truncated_reason"] = clip.truncatedReason;
	out["settings"] = {
		{ "operating_point", operatingPoint },
		{ "selector", sender::selectorKindName(opt.stream.selector.kind) },
		{ "max_error", rounded(opt.stream.selector.maxError) },
		{ "max_error_unit", thresholdModeName(opt.stream.selector.errorUnit) },
		{ "lookahead", opt.stream.selector.lookahead },
		{ "threshold", rounded(opt.stream.selector.threshold) },
		{ "threshold_mode", thresholdModeName(opt.stream.selector.mode) },
		{ "quant_step", rounded(opt.stream.quantStep) },
		{ "coord_tolerance", rounded(opt.stream.coordTolerance) },
		{ "texture_quality", opt.stream.textureQuality },
		{ "mesh", opt.mesh },
		{ "smooth", opt.stream.smooth },
		{ "smooth_selection_only", opt.stream.smoothSelectionOnly },
		{ "smooth_cutoff_hz", rounded(opt.stream.filter.minCutoffHz) },
		{ "smooth_beta", rounded(opt.stream.filter.beta) },
		{ "detect_scale", opt.stream.detectScale },
	};
	out["faces"] = { { "found", clip.facesFound }, { "missing", clip.facesMissing },
			 { "base_frame", clip.baseFrame } };
	out["modes"]["key"] = modeJson(*key);
	out["modes"]["interp"] = modeJson(*interp);
	out["modes"]["interp"]["total_kbps"] = static_cast<double>(interp->wireTotal) * 8.0 / duration / 1000.0;
	json bj = metricsJson(baseline.summary.mean);
	bj["std"] = metricsJson(baseline.summary.std);
	bj["wire_bytes"] = { { "texture", interp->wire.textureBytes }, { "keyframes", 0 },
			     { "total", interp->wire.sessionBytes + interp->wire.textureBytes } };
	out["baseline"] = bj;
	out["timing"] = {
		{ "analysis_ms_per_frame", median(clip.analysisMs) },
		{ "analysis_track_ms_per_frame", median(clip.trackMs) },
		{ "analysis_detect_ms_per_frame", median(clip.detectMs) },
		{ "detector_runs", clip.detectMs.size() },
		{ "keyframe_decision_ns", median(interp->decisionNs) },
		{ "reconstruct_ms_per_frame", median(interp->renderMs) },
	};
	json perFrame;
	std::vector<int> isKey(n, 0);
	for (int64_t f : interp->keyframes)
		isKey[static_cast<std::size_t>(f)] = 1;
	perFrame["keyframe"] = isKey;
	perFrame["face_found"] = json::array();
	for (const auto &a : clip.analysis)
		perFrame["face_found"].push_back(a.faceFound ? 1 : 0);
	const std::pair<const char *, const ModeResult *> modes[] = { { "key", &*key }, { "interp", &*interp }, { "baseline", &baseline } };
	for (auto [name, mode] : modes) {
		json v = json::array();
		for (const auto &m : mode->perFrame)
			v.push_back(number(m.psnrFaceDb));
		perFrame[std::string("psnr_face_") + name] = v;
	}
	out["per_frame"] = perFrame;

	if (!sampleFrames.empty()) {
		json samples = json::array();
		for (int64_t f : sampleFrames) {
			json s = { { "frame", f } };
			for (const char *tag : { "input", "key", "interp", "baseline" })
				s[tag] = fmt::format("frames/{:06d}_{}.png", f, tag);
			samples.push_back(s);
		}
		out["samples"] = samples;
	}

	if (opt.sweep) {
		json sweep = json::array();
		for (int lookahead : { 3, 5, 7 }) {
			for (float thr : { 1.0f, 2.0f, 3.0f, 4.0f, 6.0f, 8.0f }) {
				common::SelectorConfig sc = opt.stream.selector;
				sc.lookahead = lookahead;
				sc.threshold = opt.stream.selector.mode == common::ThresholdMode::Pixels ? thr : thr / 100.0f;
				auto r = runMode(clip, *base, opt, sc, sender::KeyframeMode::Interp);
				if (!r) {
					fmt::print(stderr, "facewire-eval: sweep: {}\n", r.error());
					return kExitFailed;
				}
				sweep.push_back({ { "lookahead", lookahead }, { "threshold", rounded(sc.threshold) },
						  { "volume_ratio", r->volumeRatio }, { "mse1", number(r->summary.mean.mse1) },
						  { "psnr_face_db", number(r->summary.mean.psnrFaceDb) },
						  { "ssim", number(r->summary.mean.ssim) },
						  { "keyframe_kbps", r->keyframeKbps } });
				if (opt.progress)
					FW_LOG(Eval, info, "sweep N={} threshold={}: V={:.3f} MSE1={:.2f}", lookahead,
					       sc.threshold, r->volumeRatio, r->summary.mean.mse1);
			}
		}
		out["sweep"] = sweep;
	}

	if (opt.compareCodecs) {
		/*
		 * Two budgets: the interp mode's total bits (texture included: what a
		 * short call costs) and its keyframe stream alone (what a long call
		 * costs once the texture has arrived).
		 */
		const std::pair<const char *, double> budgets[] = {
			{ "total", out["modes"]["interp"]["total_kbps"].get<double>() },
			{ "keyframes", interp->keyframeKbps },
		};
		const fs::path work = fs::temp_directory_path() / fmt::format("facewire-codecs-{}", getpid());
		fs::create_directories(work);
		json codecs = json::array();
		for (const auto &[budget, target] : budgets) {
			if (opt.progress)
				FW_LOG(Eval, info, "codecs at {:.2f} kbit/s ({} budget)", target, budget);
			const auto results = compareCodecs(clip.frames, clip.fps, target, clip.faceBoxes,
							   defaultCodecVariants(), work.string());
			for (const auto &c : results) {
				json cj = metricsJson(c.mean);
				cj["budget"] = budget;
				cj["encoder"] = c.encoder;
				cj["width"] = c.width;
				cj["height"] = c.height;
				cj["fps"] = c.fps;
				cj["target_kbps"] = c.targetKbps;
				cj["actual_kbps"] = c.actualKbps;
				cj["ok"] = c.ok;
				if (!c.ok)
					cj["error"] = c.error;
				codecs.push_back(cj);
			}
		}
		std::error_code ec;
		fs::remove_all(work, ec);
		out["codecs"] = codecs;
	}

	if (!sweepRates.empty()) {
		const fs::path work = fs::temp_directory_path() / fmt::format("facewire-sweep-{}", getpid());
		RateSweepOptions so;
		so.ratesKbps = sweepRates;
		so.brisqueStride = opt.brisqueStride;
		so.workDir = work.string();
		auto sweep = runRateSweep(clip, opt, so);
		std::error_code ec;
		fs::remove_all(work, ec);
		if (!sweep) {
			fmt::print(stderr, "facewire-eval: rate sweep: {}\n", sweep.error());
			return kExitFailed;
		}
		out["rate_sweep"] = rateSweepJson(*sweep);
		out["rate_sweep_reference"] = { { "brisque", number(sweep->inputBrisque) },
						{ "brisque_stride", opt.brisqueStride },
						{ "budget_tolerance", kBudgetTolerance } };
	}

	if (!opt.dumpKeyframesPath.empty()) {
		std::ofstream dump(opt.dumpKeyframesPath);
		for (std::size_t i = 0; i < std::min<std::size_t>(3, interp->keyframeDatagrams.size()); ++i)
			dump << fmt::format("KEYFRAME datagram {} (frame {}), {} bytes:\n{}\n", i, interp->keyframes[i],
					    interp->keyframeDatagrams[i].size(), hexDump(interp->keyframeDatagrams[i]));
	}

	if (!opt.landmarksPath.empty()) {
		std::ofstream csv(opt.landmarksPath);
		csv << "frame,face";
		for (std::size_t p = 0; p < common::kFeaturePointCount; ++p)
			csv << ",x" << p << ",y" << p;
		csv << "\n";
		for (std::size_t f = 0; f < n; ++f) {
			const auto &a = clip.analysis[f];
			csv << f << "," << (a.faceFound ? 1 : 0);
			for (const auto &pt : a.points)
				csv << fmt::format(",{:.3f},{:.3f}", pt.x, pt.y);
			csv << "\n";
		}
	}

	const std::string text = out.dump(2);
	if (!opt.jsonPath.empty()) {
		std::ofstream f(opt.jsonPath);
		f << text << "\n";
		if (!f) {
			fmt::print(stderr, "facewire-eval: cannot write {}\n", opt.jsonPath);
			return kExitFailed;
		}
	}
	if (!opt.reportDir.empty()) {
		const fs::path jsonFile = fs::path(opt.reportDir) / "eval.json";
		std::ofstream(jsonFile) << text << "\n";
		if (int rc = runReportScript(jsonFile, opt.reportDir); rc != 0) {
			fmt::print(stderr, "facewire-eval: the report script failed ({})\n", rc);
			return kExitFailed;
		}
		FW_LOG(Eval, info, "report: {}", (fs::path(opt.reportDir) / "index.html").string());
	}

	fmt::print(stderr,
		   "{}: {} frames, faces {}/{}; interp V={:.3f} keyframes {:.2f} kbit/s; "
		   "MSE1 key {:.2f} interp {:.2f}; face PSNR key {:.2f} interp {:.2f} baseline {:.2f} dB\n",
		   opt.input, n, clip.facesFound, n, interp->volumeRatio, interp->keyframeKbps,
		   key->summary.mean.mse1, interp->summary.mean.mse1, key->summary.mean.psnrFaceDb,
		   interp->summary.mean.psnrFaceDb, baseline.summary.mean.psnrFaceDb);
	if (opt.jsonPath.empty() && opt.reportDir.empty())
		fmt::print("{}\n", text);
	return 0;
}
