/* SPDX-License-Identifier: MIT */
/* facewire-shape-study: which K, training window, quantisation and residual bound a shape-model keyframe needs (docs/shape-model.md). */
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "affine_pose_study.h"
#include "shape_study.h"

using namespace facewire;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

constexpr int kExitFailed = 1, kExitUsage = 2, kExitInput = 3;
/* Bytes every KEYFRAME datagram pays besides its records today: UDP/IPv4, and facewire's header, CRC, point count and frame number (docs/protocol.md 9). */
constexpr double kUdpIpv4Bytes = 28, kFacewireFixedBytes = 20;

struct StepSet {
	std::string name;
	common::ShapeQuantisation q;
};

std::vector<StepSet> stepSets(bool quick)
{
	std::vector<StepSet> out;
	const std::pair<const char *, std::pair<float, float>> poses[] = {
		{ "t0.25_ab1", { 0.25f, 1.0f } }, { "t0.5_ab2", { 0.5f, 2.0f } }, { "t1_ab4", { 1.0f, 4.0f } }
	};
	const std::pair<const char *, std::pair<common::ShapeQuantisation::CoefficientStep, float>> coefs[] = {
		{ "c0.25px", { common::ShapeQuantisation::CoefficientStep::Pixels, 0.25f } },
		{ "c0.5px", { common::ShapeQuantisation::CoefficientStep::Pixels, 0.5f } },
		{ "c1px", { common::ShapeQuantisation::CoefficientStep::Pixels, 1.0f } },
		{ "c0.25sd", { common::ShapeQuantisation::CoefficientStep::SdFraction, 0.25f } },
	};
	for (const auto &[cn, c] : coefs)
		for (const auto &[pn, p] : poses) {
			if (quick && std::string(pn) != "t0.5_ab2")
				continue;
			StepSet s;
			s.name = std::string(cn) + "_" + pn;
			s.q.mode = c.first;
			s.q.coefficientStep = c.second;
			s.q.translationStep = p.first;
			s.q.poseScaleStep = p.second;
			out.push_back(s);
		}
	return out;
}

double r4(double v)
{
	return std::isfinite(v) ? std::round(v * 1e4) / 1e4 : 0.0;
}

json groupJson(const tools::ErrorStats &s)
{
	json g = json::object();
	for (std::size_t i = 0; i < s.groupP99Px.size() && i < std::size(tools::kPointGroups); ++i)
		g[tools::kPointGroups[i].name] = r4(s.groupP99Px[i]);
	return g;
}

json toJson(const tools::ErrorStats &s)
{
	return { { "frames", s.frames },	       { "mean_px", r4(s.meanPx) },	{ "p99_px", r4(s.p99Px) },
		 { "max_px", r4(s.maxPx) },	       { "mean_iod_pct", r4(s.meanIod) }, { "p99_iod_pct", r4(s.p99Iod) },
		 { "max_iod_pct", r4(s.maxIod) },      { "over_1px", r4(s.overBound[0]) }, { "over_1.5px", r4(s.overBound[1]) },
		 { "over_2px", r4(s.overBound[2]) },  { "group_p99_px", groupJson(s) } };
}

/* Payload bytes of one keyframe's model part: adaptive Rice coefficients and pose plus the residual at 1.5 px. */
double payloadBytes(const tools::CodingStats &c)
{
	return (c.coefficientRiceBits + c.poseRiceBits + c.residualBits[1]) / 8.0;
}

json toJson(const tools::CodingStats &c)
{
	json res = json::array();
	for (int b = 0; b < 3; ++b)
		res.push_back({ { "bound_px", tools::kResidualBounds[b] },
				{ "share", r4(c.residualShare[b]) },
				{ "bits_per_keyframe", r4(c.residualBits[b]) },
				{ "after", toJson(c.withResidual[b]) } });
	const double payload = payloadBytes(c);
	return { { "keyframes", c.keyframes },
		 { "keyframes_per_s", r4(c.keyframesPerSecond) },
		 { "decoded", toJson(c.decoded) },
		 { "coef_entropy_bits", r4(c.coefficientEntropyBits) },
		 { "pose_entropy_bits", r4(c.poseEntropyBits) },
		 { "coef_rice_bits", r4(c.coefficientRiceBits) },
		 { "pose_rice_bits", r4(c.poseRiceBits) },
		 { "residuals", res },
		 { "payload_bytes", r4(payload) },
		 { "kbps_udp", r4((payload + kUdpIpv4Bytes) * 8.0 * c.keyframesPerSecond / 1000.0) },
		 { "kbps_udp_v1_header", r4((payload + kUdpIpv4Bytes + kFacewireFixedBytes) * 8.0 * c.keyframesPerSecond / 1000.0) },
		 { "interpolated", toJson(c.interpolated) },
		 { "interpolated_residual_1.5", toJson(c.interpolatedResidual) },
		 { "interpolated_exact_keyframes", toJson(c.interpolatedExact) } };
}

std::string windowName(double s)
{
	return s > 0 ? fmt::format("{:g}s", s) : std::string("all");
}

/*
 * Mean over clips of a number each clip's JSON holds at `ptr`. Under /fit/W_K
 * or /coding/W_K, a clip whose window W covers it whole is left out unless W
 * is "all": a causal window is scored on frames it did not see.
 */
double meanAt(const std::vector<json> &perClip, const json::json_pointer &ptr)
{
	double sum = 0;
	int n = 0;
	const std::string text = ptr.to_string();
	std::string fitKey;
	for (const char *root : { "/fit/", "/coding/" })
		if (text.rfind(root, 0) == 0) {
			const std::size_t start = std::string(root).size();
			fitKey = text.substr(start, text.find('/', start) - start);
		}
	for (const json &j : perClip)
		if (j.contains(ptr)) {
			if (!fitKey.empty() && fitKey.rfind("all_", 0) != 0 && j.contains("fit") && j["fit"].contains(fitKey) &&
			    j["fit"][fitKey].value("in_sample", false))
				continue;
			sum += j.at(ptr).get<double>();
			++n;
		}
	return n ? sum / n : 0.0;
}

} /* namespace */

int main(int argc, char **argv)
{
	std::vector<std::string> inputs;
	std::string jsonPath;
	double fallbackFps = 0;
	bool smooth = true, quick = false;
	std::string keyframeMode = "paper";
	std::size_t reportK = 10;
	double reportWindow = 4;
	CLI::App app{ "facewire-shape-study: learns a point distribution model (common/shape_model.h) from the first seconds "
		      "of each landmark track (facewire-eval --landmarks), then reports its fit error on every frame, the bits "
		      "of keyframes coded as pose + K quantised coefficients (+ residual points), generalisation to other "
		      "people and the value of updating the model. Markdown tables on stdout, everything as JSON." };
	app.add_option("inputs", inputs, "Landmark CSVs (their frame rate from the facewire-eval JSON of the same stem, or --fps)")
		->required()->check(CLI::ExistingFile);
	app.add_option("--json", jsonPath, "Write every number here");
	app.add_option("--fps", fallbackFps, "Frame rate of tracks without a sibling .json")->check(CLI::PositiveNumber);
	app.add_flag("!--no-smooth", smooth, "Use the detector's raw points (default: the sender's One-Euro smoothing)");
	app.add_option("--keyframes", keyframeMode, "paper (sender's selector, N=5, 4 px) or even4 (every 4th frame)")
		->check(CLI::IsMember({ "paper", "even4" }))->capture_default_str();
	app.add_option("--report-k", reportK, "K of the generalisation and update tables")->capture_default_str();
	app.add_option("--report-window", reportWindow, "Training seconds of those tables")->capture_default_str();
	app.add_flag("--quick", quick, "Few K, windows and steps (tests)");
	std::string candide3;
	app.add_option("--affine-pose", candide3,
		       "Only the affine-pose experiment (docs/shape-model.md 3b), with this CANDIDE-3 .wfm for the depths")
		->check(CLI::ExistingFile);
	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		return app.exit(e) == 0 ? 0 : kExitUsage;
	}

	std::vector<tools::ShapeTrack> tracks;
	for (const std::string &path : inputs) {
		double fps = fallbackFps;
		const fs::path meta = fs::path(path).replace_extension(".json");
		if (std::ifstream in(meta); in) {
			const json j = json::parse(in, nullptr, false);
			if (!j.is_discarded() && j.contains("fps") && j["fps"].is_number())
				fps = j["fps"].get<double>();
		}
		auto t = tools::readLandmarkCsv(path, fps, smooth);
		if (!t) {
			std::fprintf(stderr, "facewire-shape-study: %s\n", t.error().c_str());
			return kExitInput;
		}
		t->name = fs::path(path).stem().string();
		tracks.push_back(std::move(*t));
	}

	if (!candide3.empty()) {
		const auto model = common::Candide3Model::load(candide3);
		if (!model) {
			std::fprintf(stderr, "facewire-shape-study: %s\n", model.error().c_str());
			return kExitInput;
		}
		const auto depth = tools::candide3PointDepth(*model);
		if (!depth) {
			std::fprintf(stderr, "facewire-shape-study: %s\n", depth.error().c_str());
			return kExitInput;
		}
		const json report = tools::affinePoseReport(tracks, *depth);
		if (!jsonPath.empty()) {
			std::ofstream o(jsonPath);
			o << report.dump(1) << "\n";
			if (!o) {
				std::fprintf(stderr, "facewire-shape-study: cannot write %s\n", jsonPath.c_str());
				return kExitFailed;
			}
		}
		return 0;
	}

	const std::vector<std::size_t> ks = quick ? std::vector<std::size_t>{ 4, 10 } : std::vector<std::size_t>{ 4, 6, 8, 10, 12, 16, 20 };
	const std::vector<double> windows = quick ? std::vector<double>{ 1, 0 } : std::vector<double>{ 1, 2, 4, 0 };
	const std::vector<StepSet> steps = stepSets(quick);
	/* The recommended steps (c0.25px_t0.5_ab2, or the quick run's first): the model behind the fit tables and the per-clip table. */
	const StepSet &recommended = steps.size() > 1 ? steps[1] : steps[0];
	const common::ShapeQuantisation defaultQ = recommended.q;

	json out;
	out["settings"] = { { "smooth", smooth }, { "keyframes", keyframeMode }, { "report_k", reportK },
			    { "report_window_s", reportWindow } };
	std::vector<json> perClip;
	std::map<std::string, common::ShapeModel> reportModels;
	for (const tools::ShapeTrack &t : tracks) {
		json cj;
		cj["clip"] = t.name;
		cj["frames"] = t.points.size();
		cj["fps"] = t.fps;
		const std::vector<int64_t> keys = keyframeMode == "paper" ? tools::paperKeyframes(t) : tools::evenKeyframes(t, 4);
		cj["keyframes"] = keys.size();
		for (double w : windows) {
			const auto train = tools::trainingFrames(t, w);
			for (std::size_t k : ks) {
				const std::string key = windowName(w) + "_K" + std::to_string(k);
				common::ShapeLearnOptions lo;
				lo.modes = k;
				const auto model = common::learnShapeModel(train, lo);
				if (!model) {
					cj["fit"][key] = { { "error", common::shapeModelErrorName(model.error()) } };
					continue;
				}
				/* Scored as transmitted: the model rounded to its wire values. */
				const auto qm = common::quantiseShapeModel(*model, defaultQ);
				if (!qm) {
					std::fprintf(stderr, "facewire-shape-study: %s: %s\n", t.name.c_str(),
						     common::shapeModelErrorName(qm.error()));
					return kExitFailed;
				}
				const auto sent = common::dequantiseShapeModel(*qm);
				if (!sent) {
					std::fprintf(stderr, "facewire-shape-study: %s: %s\n", t.name.c_str(),
						     common::shapeModelErrorName(sent.error()));
					return kExitFailed;
				}
				const auto fe = tools::fitError(*sent, t);
				if (!fe) {
					std::fprintf(stderr, "facewire-shape-study: %s\n", fe.error().c_str());
					return kExitFailed;
				}
				json fj = toJson(*fe);
				fj["modes"] = model->modes.size();
				fj["explained_variance"] = r4(model->explainedVariance);
				fj["training_frames"] = train.size();
				/* A window that covers the whole clip scores the model on its own training frames. */
				fj["in_sample"] = w <= 0 || static_cast<std::size_t>(std::llround(w * t.fps)) >= t.points.size();
				fj["reference_scale"] = r4(model->referenceScale);
				cj["fit"][key] = fj;
				if (k == reportK && w == reportWindow)
					reportModels[t.name] = *model;
				for (const StepSet &s : steps) {
					const auto q = common::quantiseShapeModel(*model, s.q);
					if (!q)
						continue;
					const auto c = tools::codeKeyframes(*q, t, keys);
					if (!c) {
						std::fprintf(stderr, "facewire-shape-study: %s\n", c.error().c_str());
						return kExitFailed;
					}
					cj["coding"][key][s.name] = toJson(*c);
				}
			}
		}
		/*
		 * Precision of the transmitted modes (ShapeQuantisation::modeBits; the
		 * mean keeps 16 bits): decoded p99 of the keyframes at the report K over
		 * the whole clip's model (where the model is good enough for the
		 * difference to show).
		 */
		{
			common::ShapeLearnOptions lo;
			lo.modes = reportK;
			if (const auto m = common::learnShapeModel(tools::trainingFrames(t, 0), lo))
				for (int bits : { 8, 10, 12, 16 }) {
					common::ShapeQuantisation q = recommended.q;
					q.modeBits = bits;
					const auto qm = common::quantiseShapeModel(*m, q);
					const auto c = qm ? tools::codeKeyframes(*qm, t, keys)
							  : common::Result<tools::CodingStats, std::string>(common::unexpected(std::string("model")));
					if (c)
						cj["mode_bits"][std::to_string(bits)] = c->decoded.p99Px;
				}
		}
		/* K by variance fraction, at the report window. */
		for (double frac : { 0.9, 0.95, 0.98, 0.99 }) {
			common::ShapeLearnOptions lo;
			lo.modes = 0;
			lo.varianceFraction = frac;
			lo.maxModes = common::kMaxShapeModes;
			const auto m = common::learnShapeModel(tools::trainingFrames(t, reportWindow), lo);
			cj["k_for_variance"][fmt::format("{:g}", frac)] = m ? static_cast<int>(m->modes.size()) : -1;
		}
		/* Updating: the model of the first 1 s for the whole clip, or replaced by the report window's at that time. */
		const std::size_t switchAt = std::min(t.points.size(), static_cast<std::size_t>(std::llround(reportWindow * t.fps)));
		if (switchAt < t.points.size()) {
			common::ShapeLearnOptions lo;
			lo.modes = reportK;
			const auto m1 = common::learnShapeModel(tools::trainingFrames(t, 1), lo);
			const auto mw = common::learnShapeModel(tools::trainingFrames(t, reportWindow), lo);
			const auto mall = common::learnShapeModel(tools::trainingFrames(t, 0), lo);
			if (m1 && mw && mall) {
				const auto a = tools::fitError(*m1, t, switchAt), b = tools::fitError(*mw, t, switchAt),
					   c = tools::fitError(*mall, t, switchAt);
				if (a && b && c)
					cj["update"] = { { "after_s", reportWindow },
							 { "first_1s_model", toJson(*a) },
							 { "updated_model", toJson(*b) },
							 { "whole_clip_model", toJson(*c) } };
			}
		}
		/* After a long learning time: the first half of the clip, scored on the second half. */
		{
			const std::size_t half = t.points.size() / 2;
			std::vector<common::FeatureVector> firstHalf;
			for (std::size_t f = 0; f < half; ++f)
				if (t.faceFound[f])
					firstHalf.push_back(t.points[f]);
			for (std::size_t k : ks) {
				common::ShapeLearnOptions lo;
				lo.modes = k;
				const auto m = common::learnShapeModel(firstHalf, lo);
				const auto e = m ? tools::fitError(*m, t, half) : common::Result<tools::ErrorStats, std::string>(common::unexpected(std::string("model")));
				if (e)
					cj["half"]["K" + std::to_string(k)] = toJson(*e);
			}
		}
		/* Schedules over the whole clip from 1 s on: 1 s only; 1 then 4 s; doubling 1, 2, 4, 8 s. */
		const std::pair<const char *, std::vector<double>> schedules[] = {
			{ "1s", { 1 } }, { "1s_4s", { 1, 4 } }, { "doubling", { 1, 2, 4, 8 } }
		};
		for (const auto &[name, sched] : schedules) {
			const auto e = tools::scheduledFitError(t, sched, reportK);
			if (e)
				cj["schedule"][name] = toJson(*e);
		}
		perClip.push_back(cj);
		std::fprintf(stderr, "facewire-shape-study: %s done (%zu frames, %zu keyframes)\n", t.name.c_str(),
			     t.points.size(), keys.size());
	}

	/* Generalisation: each clip's report model on every other clip. */
	json gen = json::object();
	double diag = 0, off = 0;
	int nDiag = 0, nOff = 0;
	for (const auto &[from, model] : reportModels)
		for (const tools::ShapeTrack &t : tracks) {
			const auto e = tools::fitError(model, t);
			if (!e)
				continue;
			gen[from][t.name] = toJson(*e);
			(from == t.name ? diag : off) += e->p99Px;
			++(from == t.name ? nDiag : nOff);
		}
	out["generalisation"] = gen;

	/* A generic model: every frame of the other clips (leave one out), fitted to this clip. */
	json pooled = json::object();
	for (const tools::ShapeTrack &t : tracks) {
		std::vector<common::FeatureVector> train;
		for (const tools::ShapeTrack &o : tracks)
			if (o.name != t.name) {
				const auto f = tools::trainingFrames(o, 0);
				train.insert(train.end(), f.begin(), f.end());
			}
		for (std::size_t k : ks) {
			common::ShapeLearnOptions lo;
			lo.modes = k;
			const auto m = common::learnShapeModel(train, lo);
			if (!m)
				continue;
			const auto e = tools::fitError(*m, t);
			if (e)
				pooled[t.name]["K" + std::to_string(k)] = toJson(*e);
		}
	}
	out["pooled_others"] = pooled;

	/*
	 * Identity + expression: the clip's own mean (its first 1 s or the report
	 * window) with modes learned from the other clips' every frame
	 * transplanted onto it (tools::transplant), plus the own frames.
	 */
	json hybrid = json::object();
	for (const tools::ShapeTrack &t : tracks) {
		for (double w : { 1.0, reportWindow }) {
			const auto own = tools::trainingFrames(t, w);
			common::ShapeLearnOptions meanOnly;
			meanOnly.modes = 1;
			const auto target = common::learnShapeModel(own, meanOnly);
			if (!target)
				continue;
			std::vector<common::FeatureVector> train = own;
			bool ok = true;
			for (const tools::ShapeTrack &o : tracks) {
				if (o.name == t.name)
					continue;
				const auto donorFrames = tools::trainingFrames(o, 0);
				const auto donor = common::learnShapeModel(donorFrames, meanOnly);
				const auto moved = donor ? tools::transplant(*donor, donorFrames, *target)
							 : common::Result<std::vector<common::FeatureVector>, std::string>(
								   common::unexpected(std::string("donor model")));
				if (!moved) {
					ok = false;
					break;
				}
				train.insert(train.end(), moved->begin(), moved->end());
			}
			if (!ok)
				continue;
			for (std::size_t k : ks) {
				common::ShapeLearnOptions lo;
				lo.modes = k;
				const auto m = common::learnShapeModel(train, lo);
				if (!m)
					continue;
				const auto e = tools::fitError(*m, t);
				if (e)
					hybrid[t.name][windowName(w) + "_K" + std::to_string(k)] = toJson(*e);
			}
		}
	}
	out["hybrid"] = hybrid;
	out["clips"] = perClip;
	if (!jsonPath.empty()) {
		std::ofstream f(jsonPath);
		f << out.dump(1) << "\n";
		if (!f) {
			std::fprintf(stderr, "facewire-shape-study: cannot write %s\n", jsonPath.c_str());
			return kExitFailed;
		}
	}

	/* The report: means over clips (each clip weighs the same). */
	const int clips = static_cast<int>(perClip.size());
	fmt::print("## Fit error on every frame (model as transmitted, unquantised coefficients), mean over {} clips\n\n", clips);
	fmt::print("p99 px / max px / % frames with a point over 1.0, 1.5, 2.0 px\n\n| K |");
	for (double w : windows)
		fmt::print(" {} |", windowName(w));
	fmt::print("\n|---|");
	for (std::size_t i = 0; i < windows.size(); ++i)
		fmt::print("---|");
	fmt::print("\n");
	for (std::size_t k : ks) {
		fmt::print("| {} |", k);
		for (double w : windows) {
			const std::string p = "/fit/" + windowName(w) + "_K" + std::to_string(k);
			fmt::print(" {:.2f} / {:.2f} / {:.0f}, {:.0f}, {:.0f} |", meanAt(perClip, json::json_pointer(p + "/p99_px")),
				   meanAt(perClip, json::json_pointer(p + "/max_px")),
				   100 * meanAt(perClip, json::json_pointer(p + "/over_1px")),
				   100 * meanAt(perClip, json::json_pointer(p + "/over_1.5px")),
				   100 * meanAt(perClip, json::json_pointer(p + "/over_2px")));
		}
		fmt::print("\n");
	}

	for (double w : windows) {
		fmt::print("\n## Keyframes coded ({} keyframes), training window {}, mean over clips\n\n", keyframeMode, windowName(w));
		fmt::print("| K | steps | decoded p99 px | max px | coef H / Rice bits | pose H / Rice bits | "
			   "residual share @1.5 | residual bits | p99 after residual | payload B | kbit/s +28 B | +48 B | interp p99 (exact kf) | "
			   "interp p99 +res1.5 |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
		for (std::size_t k : ks)
			for (const StepSet &s : steps) {
				const std::string p = "/coding/" + windowName(w) + "_K" + std::to_string(k) + "/" + s.name;
				auto at = [&](const std::string &rel) { return meanAt(perClip, json::json_pointer(p + rel)); };
				fmt::print("| {} | {} | {:.2f} | {:.2f} | {:.1f} / {:.1f} | {:.1f} / {:.1f} | {:.0f}% | {:.1f} | {:.2f} | {:.1f} | "
					   "{:.2f} | {:.2f} | {:.2f} ({:.2f}) | {:.2f} |\n",
					   k, s.name, at("/decoded/p99_px"), at("/decoded/max_px"), at("/coef_entropy_bits"),
					   at("/coef_rice_bits"), at("/pose_entropy_bits"), at("/pose_rice_bits"),
					   100 * at("/residuals/1/share"), at("/residuals/1/bits_per_keyframe"),
					   at("/residuals/1/after/p99_px"), at("/payload_bytes"),
					   at("/kbps_udp"), at("/kbps_udp_v1_header"), at("/interpolated/p99_px"),
					   at("/interpolated_exact_keyframes/p99_px"), at("/interpolated_residual_1.5/p99_px"));
			}
	}

	fmt::print("\n## Per clip: K {}, window {}, steps {}\n\n", reportK, windowName(reportWindow), recommended.name);
	fmt::print("| clip | frames | kf/s | fit p99 px (% IOD) | decoded p99 px | payload B | kbit/s +28 B | K for 95/98/99% |\n"
		   "|---|---|---|---|---|---|---|---|\n");
	for (const json &cj : perClip) {
		const std::string key = windowName(reportWindow) + "_K" + std::to_string(reportK);
		const std::string sname = recommended.name;
		if (!cj.contains("coding") || !cj["coding"].contains(key))
			continue;
		const json &f = cj["fit"][key];
		const json &c = cj["coding"][key][sname];
		fmt::print("| {} | {} | {:.1f} | {:.2f} ({:.2f}) | {:.2f} | {:.1f} | {:.2f} | {}/{}/{} |\n", cj["clip"].get<std::string>(),
			   cj["frames"].get<int>(), c["keyframes_per_s"].get<double>(), f["p99_px"].get<double>(),
			   f["p99_iod_pct"].get<double>(), c["decoded"]["p99_px"].get<double>(), c["payload_bytes"].get<double>(),
			   c["kbps_udp"].get<double>(), cj["k_for_variance"]["0.95"].get<int>(), cj["k_for_variance"]["0.98"].get<int>(),
			   cj["k_for_variance"]["0.99"].get<int>());
	}

	fmt::print("\n## Generalisation: K {}, window {} model of one clip fitted to every frame of another (p99 px)\n\n| model \\ clip |",
		   reportK, windowName(reportWindow));
	for (const auto &t : tracks)
		fmt::print(" {} |", t.name);
	fmt::print("\n|---|");
	for (std::size_t i = 0; i < tracks.size(); ++i)
		fmt::print("---|");
	fmt::print("\n");
	for (const auto &[from, row] : gen.items()) {
		fmt::print("| {} |", from);
		for (const auto &t : tracks)
			fmt::print(" {:.2f} |", row.contains(t.name) ? row[t.name]["p99_px"].get<double>() : 0.0);
		fmt::print("\n");
	}
	fmt::print("\nOwn clip: mean p99 {:.2f} px; another person's: {:.2f} px\n", nDiag ? diag / nDiag : 0.0, nOff ? off / nOff : 0.0);

	fmt::print("\n## Updating: frames after {} of each clip longer than that, K {} (p99 px / % frames over 1.5 px)\n\n"
		   "| clip | first 1 s model | updated at {} | whole-clip model |\n|---|---|---|---|\n",
		   windowName(reportWindow), reportK, windowName(reportWindow));
	for (const json &cj : perClip) {
		if (!cj.contains("update"))
			continue;
		const json &u = cj["update"];
		fmt::print("| {} | {:.2f} / {:.0f}% | {:.2f} / {:.0f}% | {:.2f} / {:.0f}% |\n", cj["clip"].get<std::string>(),
			   u["first_1s_model"]["p99_px"].get<double>(), 100 * u["first_1s_model"]["over_1.5px"].get<double>(),
			   u["updated_model"]["p99_px"].get<double>(), 100 * u["updated_model"]["over_1.5px"].get<double>(),
			   u["whole_clip_model"]["p99_px"].get<double>(), 100 * u["whole_clip_model"]["over_1.5px"].get<double>());
	}
	fmt::print("\n## Model schedules over each clip from 1 s on, K {} (p99 px / % frames over 1.5 px)\n\n"
		   "| clip | 1 s only | 1 s, then 4 s | 1, 2, 4, 8 s |\n|---|---|---|---|\n", reportK);
	for (const json &cj : perClip) {
		if (!cj.contains("schedule"))
			continue;
		fmt::print("| {} |", cj["clip"].get<std::string>());
		for (const char *name : { "1s", "1s_4s", "doubling" }) {
			const json &e = cj["schedule"][name];
			fmt::print(" {:.2f} / {:.0f}% |", e["p99_px"].get<double>(), 100 * e["over_1.5px"].get<double>());
		}
		fmt::print("\n");
	}

	fmt::print("\n## Learned on the first half of each clip, scored on the second half (p99 px / % frames over 1.5 px)\n\n| clip | seconds learned |");
	for (std::size_t k : ks)
		fmt::print(" K {} |", k);
	fmt::print("\n|---|---|");
	for (std::size_t i = 0; i < ks.size(); ++i)
		fmt::print("---|");
	fmt::print("\n");
	for (const json &cj : perClip) {
		if (!cj.contains("half"))
			continue;
		fmt::print("| {} | {:.1f} |", cj["clip"].get<std::string>(), cj["frames"].get<double>() / 2 / cj["fps"].get<double>());
		for (std::size_t k : ks) {
			const std::string key = "K" + std::to_string(k);
			if (cj["half"].contains(key))
				fmt::print(" {:.2f} / {:.0f}% |", cj["half"][key]["p99_px"].get<double>(), 100 * cj["half"][key]["over_1.5px"].get<double>());
			else
				fmt::print(" - |");
		}
		fmt::print("\n");
	}
	fmt::print("| mean | |");
	for (std::size_t k : ks)
		fmt::print(" {:.2f} / {:.0f}% |", meanAt(perClip, json::json_pointer("/half/K" + std::to_string(k) + "/p99_px")),
			   100 * meanAt(perClip, json::json_pointer("/half/K" + std::to_string(k) + "/over_1.5px")));
	fmt::print("\n");

	fmt::print("\n## A generic model (every frame of the other clips) against the clip's own, mean over clips (p99 px / % frames over 1.5 px)\n\n"
		   "| K | generic | own {} | own whole clip |\n|---|---|---|---|\n", windowName(reportWindow));
	for (std::size_t k : ks) {
		double g = 0, go = 0;
		int n = 0;
		for (const auto &[name, byK] : pooled.items())
			if (byK.contains("K" + std::to_string(k))) {
				g += byK["K" + std::to_string(k)]["p99_px"].get<double>();
				go += byK["K" + std::to_string(k)]["over_1.5px"].get<double>();
				++n;
			}
		const std::string own = "/fit/" + windowName(reportWindow) + "_K" + std::to_string(k);
		const std::string whole = "/fit/all_K" + std::to_string(k);
		fmt::print("| {} | {:.2f} / {:.0f}% | {:.2f} / {:.0f}% | {:.2f} / {:.0f}% |\n", k, n ? g / n : 0.0, n ? 100 * go / n : 0.0,
			   meanAt(perClip, json::json_pointer(own + "/p99_px")), 100 * meanAt(perClip, json::json_pointer(own + "/over_1.5px")),
			   meanAt(perClip, json::json_pointer(whole + "/p99_px")),
			   100 * meanAt(perClip, json::json_pointer(whole + "/over_1.5px")));
	}

	fmt::print("\n## Own mean + other people's expression modes (transplanted), mean over clips (p99 px / % frames over 1.5 px)\n\n"
		   "| K | own mean of 1 s | own mean of {} |\n|---|---|---|\n", windowName(reportWindow));
	for (std::size_t k : ks) {
		fmt::print("| {} |", k);
		for (double w : { 1.0, reportWindow }) {
			double p = 0, o = 0;
			int n = 0;
			for (const auto &[name, byKey] : hybrid.items()) {
				const std::string key = windowName(w) + "_K" + std::to_string(k);
				if (byKey.contains(key)) {
					p += byKey[key]["p99_px"].get<double>();
					o += byKey[key]["over_1.5px"].get<double>();
					++n;
				}
			}
			fmt::print(" {:.2f} / {:.0f}% |", n ? p / n : 0.0, n ? 100 * o / n : 0.0);
		}
		fmt::print("\n");
	}

	fmt::print("\n## Where the fit misses: p99 px per point group, K {}, mean over clips\n\n| window |", reportK);
	for (const auto &g : tools::kPointGroups)
		fmt::print(" {} |", g.name);
	fmt::print("\n|---|");
	for (std::size_t i = 0; i < std::size(tools::kPointGroups); ++i)
		fmt::print("---|");
	fmt::print("\n");
	for (double w : windows) {
		fmt::print("| {} |", windowName(w));
		for (const auto &g : tools::kPointGroups)
			fmt::print(" {:.2f} |", meanAt(perClip, json::json_pointer("/fit/" + windowName(w) + "_K" + std::to_string(reportK) +
										   "/group_p99_px/" + g.name)));
		fmt::print("\n");
	}

	fmt::print("\n## Precision of the transmitted modes (mean int16): decoded keyframe p99 px, K {}, whole-clip model, steps {}\n\n"
		   "| bits | 8 | 10 | 12 | 16 |\n|---|---|---|---|---|\n| mean over clips |", reportK, recommended.name);
	for (const char *b : { "8", "10", "12", "16" })
		fmt::print(" {:.3f} |", meanAt(perClip, json::json_pointer(std::string("/mode_bits/") + b)));
	fmt::print("\n");

	fmt::print("\nModel size as transmitted (bytes, 16-bit / 10-bit modes): ");
	for (std::size_t k : ks)
		fmt::print("K {}: {} / {}{}", k, common::quantisedShapeModelBytes(k), common::quantisedShapeModelBytes(k, 10),
			   k == ks.back() ? "\n" : ", ");
	return 0;
}
