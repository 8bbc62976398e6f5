/* SPDX-License-Identifier: MIT */
/* --rate-sweep: facewire's whole stream and three codecs at each total rate, scored by the same code. */
#include "rate_sweep.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

#include "facewire/common/image_header.h"
#include "facewire/common/image_metrics.h"
#include "facewire/common/log.h"
#include "facewire/protocol/texture_fragmenter.h"
#include "facewire/sender/dlib_face_analyzer.h"
#include "facewire/sender/texture_encoder.h"

#include "codec_compare.h"

namespace facewire::tools {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/* Bytes of UDP/IPv4 header per datagram, for wireKbpsUdp. */
constexpr uint64_t kUdpIpv4Header = 28;

/* Attempts at fitting the texture into what the keyframes leave of the budget. */
constexpr int kTextureFitAttempts = 4;

/* libaom two-pass is slow: it tries the best few of SVT-AV1's variants at the same rate. */
constexpr std::size_t kAomVariants = 3;

double meanOf(const std::vector<double> &v)
{
	double s = 0;
	int n = 0;
	for (double x : v)
		if (std::isfinite(x)) {
			s += x;
			++n;
		}
	return n ? s / n : kNaN;
}

double kbpsOf(uint64_t bytes, double seconds)
{
	return static_cast<double>(bytes) * 8.0 / seconds / 1000.0;
}

} /* namespace */

SweepScorer::SweepScorer(const ClipData &clip, const std::vector<common::GmsdReference> &gmsdRefs,
			 sender::FaceAnalyzer *analyzer, common::BrisqueScorer *brisque, int brisqueStride)
	: clip_(clip), gmsdRefs_(gmsdRefs), analyzer_(analyzer), brisque_(brisque),
	  brisqueStride_(std::max(1, brisqueStride))
{
	if (analyzer_)
		analyzer_->reset();
}

void SweepScorer::add(int frame, const cv::Mat &output)
{
	const std::size_t f = static_cast<std::size_t>(frame);
	const common::ReferenceFrame &ref = clip_.refs[f];
	const cv::Mat luma = common::toLuma(output);
	psnrY_.push_back(common::psnr(ref.luma, luma));
	ssim_.push_back(common::ssim(ref.luma, luma));
	const cv::Rect box = clip_.faceBoxes[f] & cv::Rect(0, 0, output.cols, output.rows);
	psnrFace_.push_back(box.empty() ? kNaN : common::psnr(ref.bgr(box), output(box)));
	gmsd_.push_back(common::gmsd(gmsdRefs_[f], luma));
	if (brisque_ && frame % brisqueStride_ == 0)
		brisqueScores_.push_back(brisque_->score(output));

	if (!analyzer_)
		return;
	const sender::AnalysisResult out = analyzer_->analyze(output);
	const sender::AnalysisResult &in = clip_.analysis[f];
	if (!in.faceFound)
		return;
	++landmarkFrames_;
	if (!out.faceFound) {
		++missing_;
		return;
	}
	landmark_.push_back(common::landmarkErrorIod(in.points, out.points));
	if (in.irisFound[0] && in.irisFound[1])
		iris_.push_back(common::irisErrorIod(in.points, out.points));
}

SweepMeasures SweepScorer::result() const
{
	SweepMeasures m;
	m.psnrYDb = meanOf(psnrY_);
	m.ssimY = meanOf(ssim_);
	m.psnrFaceDb = meanOf(psnrFace_);
	m.gmsd = meanOf(gmsd_);
	m.brisque = brisque_ ? meanOf(brisqueScores_) : kNaN;
	m.landmarkErrorIod = analyzer_ ? meanOf(landmark_) : kNaN;
	m.landmarkErrorIodP95 = analyzer_ ? common::percentile(landmark_, 95) : kNaN;
	m.irisErrorIod = analyzer_ ? meanOf(iris_) : kNaN;
	m.irisErrorIodP95 = analyzer_ ? common::percentile(iris_, 95) : kNaN;
	m.landmarkFrames = landmarkFrames_;
	m.outputFacesMissing = missing_;
	m.irisFrames = static_cast<int>(iris_.size());
	return m;
}

void PsnrYMean::add(int frame, const cv::Mat &output)
{
	const double p = common::psnr(clip_.refs[static_cast<std::size_t>(frame)].luma, common::toLuma(output));
	if (std::isfinite(p)) {
		sum_ += p;
		++n_;
	}
}

int chooseVariant(const std::vector<SweepCandidate> &candidates, double targetKbps)
{
	int best = -1, cheapest = -1;
	for (int i = 0; i < static_cast<int>(candidates.size()); ++i) {
		const SweepCandidate &c = candidates[static_cast<std::size_t>(i)];
		if (cheapest < 0 || c.actualKbps < candidates[static_cast<std::size_t>(cheapest)].actualKbps)
			cheapest = i;
		if (!c.scored || c.actualKbps > targetKbps * (1.0 + kBudgetTolerance))
			continue;
		if (best < 0 || c.psnrYDb > candidates[static_cast<std::size_t>(best)].psnrYDb)
			best = i;
	}
	return best >= 0 ? best : cheapest;
}

std::vector<FacewireVariant> facewireLadder()
{
	/*
	 * From the paper's settings down to about a keyframe a second: longer
	 * look-ahead (more delay: N / fps), higher reversal thresholds and a
	 * coarser quantisation step take keyframe bits off and leave them to the
	 * texture. The same ladder at every rate; the best PSNR-Y that fits wins.
	 */
	return {
		{ 5, 4.0f, 1.0f }, /* the paper's N and threshold */
		{ 7, 4.0f, 1.0f },
		{ 7, 8.0f, 2.0f },
		{ 12, 8.0f, 2.0f },
		{ 30, 16.0f, 2.0f },
	};
}

common::Result<std::vector<double>, std::string> parseRates(const std::string &text)
{
	std::vector<double> out;
	std::stringstream ss(text);
	std::string item;
	while (std::getline(ss, item, ',')) {
		char *end = nullptr;
		const double v = std::strtod(item.c_str(), &end);
		if (item.empty() || end != item.c_str() + item.size() || !(v > 0) || !std::isfinite(v))
			return common::unexpected("not a positive rate in kbit/s: '" + item + "'");
		out.push_back(v);
	}
	if (out.empty())
		return common::unexpected(std::string("no rates given"));
	return out;
}

namespace {

/* What facewire sends with one ladder variant at one rate. */
struct FacewireRun {
	FacewireVariant variant;
	EvalOptions options;
	common::SelectorConfig selector;
	sender::TextureImage texture;
	WireResult wire;
	double actualKbps = 0;
};

common::Result<FacewireRun, std::string> fitFacewire(const ClipData &clip, const EvalOptions &base,
						     const FacewireVariant &v,
						     const std::vector<sender::Keyframe> &keys, double targetKbps)
{
	const double duration = static_cast<double>(clip.frames.size()) / clip.fps;
	const double budget = targetKbps * 1000.0 / 8.0 * duration;

	FacewireRun run;
	run.variant = v;
	run.options = base;
	run.options.stream.quantStep = v.quantStep;
	run.selector = base.stream.selector;
	run.selector.lookahead = v.lookahead;
	run.selector.threshold = v.threshold;
	run.selector.mode = common::ThresholdMode::Pixels;

	/* What everything but the texture costs: the same wire with a one-byte texture. */
	const std::vector<uint8_t> probe(1, 0);
	auto empty = sendOverWire(clip, run.options, run.selector, probe, keys);
	if (!empty)
		return common::unexpected(empty.error());
	const double fragmentHeader = static_cast<double>(empty->stats.textureBytes) - 1.0;
	const double rest = static_cast<double>(wireBytes(empty->stats) - empty->stats.textureBytes);
	double textureBudget = budget - rest;
	/* Each fragment carries a header too. */
	textureBudget -= fragmentHeader * std::ceil(std::max(1.0, textureBudget) / protocol::kMaxFragmentPayload);

	const cv::Mat &frame = clip.frames[static_cast<std::size_t>(clip.baseFrame)];
	for (int attempt = 0; attempt < kTextureFitAttempts; ++attempt) {
		/* Budget 1 byte when nothing is left: the smallest texture, over budget. */
		const std::size_t bytes = textureBudget >= 1.0 ? static_cast<std::size_t>(textureBudget) : 1;
		sender::TextureEncoderConfig tc;
		tc.format = base.textureFormat;
		tc.quality = base.stream.textureQuality;
		tc.budgetBytes = bytes;
		/* Judged on the face, as the sender daemon judges it. */
		if (static_cast<std::size_t>(clip.baseFrame) < clip.faceBoxes.size())
			tc.scoreRegion = clip.faceBoxes[static_cast<std::size_t>(clip.baseFrame)] & cv::Rect({}, frame.size());
		run.texture = sender::encodeTexture(frame, tc);
		auto wire = sendOverWire(clip, run.options, run.selector, run.texture.bytes, keys);
		if (!wire)
			return common::unexpected(wire.error());
		run.wire = std::move(*wire);
		const double total = static_cast<double>(wireBytes(run.wire.stats));
		run.actualKbps = kbpsOf(wireBytes(run.wire.stats), duration);
		if (total <= budget || textureBudget < 1.0)
			break;
		textureBudget -= total - budget;
	}
	return run;
}

SweepPoint codecPoint(const std::string &system, const EncodedStream &s, int tried)
{
	SweepPoint p;
	p.system = system;
	p.targetKbps = s.targetKbps;
	p.actualKbps = s.actualKbps;
	p.withinBudget = s.actualKbps <= s.targetKbps * (1.0 + kBudgetTolerance);
	p.width = s.width;
	p.height = s.height;
	p.fps = s.fps;
	p.variantsTried = tried;
	return p;
}

} /* namespace */

common::Result<SweepResult, std::string> runRateSweep(const ClipData &clip, const EvalOptions &options,
						       const RateSweepOptions &sweep)
{
	SweepResult result;
	const int n = static_cast<int>(clip.frames.size());
	const double duration = static_cast<double>(n) / clip.fps;

	sender::DlibAnalyzerConfig acfg;
	acfg.modelPath = options.stream.modelPath;
	acfg.detectScale = options.stream.detectScale;
	auto analyzer = sender::createDlibAnalyzer(acfg);
	if (!analyzer)
		return common::unexpected(analyzer.error());
	std::unique_ptr<common::BrisqueScorer> brisque;
	if (auto b = common::BrisqueScorer::create())
		brisque = std::move(*b);
	else
		FW_LOG(Eval, warn, "rate sweep without BRISQUE: {}", b.error());

	std::vector<common::GmsdReference> gmsdRefs;
	gmsdRefs.reserve(clip.refs.size());
	for (const auto &r : clip.refs)
		gmsdRefs.push_back(common::makeGmsdReference(r.luma));
	{
		std::vector<double> s;
		for (int f = 0; brisque && f < n; f += std::max(1, sweep.brisqueStride))
			s.push_back(brisque->score(clip.frames[static_cast<std::size_t>(f)]));
		result.inputBrisque = brisque ? meanOf(s) : kNaN;
	}

	auto fullScore = [&](const auto &produce) {
		SweepScorer scorer(clip, gmsdRefs, analyzer->get(), brisque.get(), sweep.brisqueStride);
		const std::string err = produce(scorer);
		return std::make_pair(err, scorer.result());
	};

	/* facewire's keyframes per ladder variant do not depend on the rate. */
	const std::vector<FacewireVariant> ladder = facewireLadder();
	std::vector<std::vector<sender::Keyframe>> ladderKeys;
	for (const FacewireVariant &v : ladder) {
		common::SelectorConfig sc = options.stream.selector;
		sc.lookahead = v.lookahead;
		sc.threshold = v.threshold;
		sc.mode = common::ThresholdMode::Pixels;
		ladderKeys.push_back(selectKeyframes(clip, options, sc, sender::KeyframeMode::Interp));
	}

	const std::vector<CodecVariant> grid = [] {
		std::vector<CodecVariant> g;
		for (int size : { 1, 2, 4 })
			for (int rate : { 1, 2, 4 })
				g.push_back({ "", size, rate });
		return g;
	}();
	const auto &encoders = availableEncoders();
	const auto has = [&](const char *name) {
		return std::find(encoders.begin(), encoders.end(), name) != encoders.end();
	};

	for (double rate : sweep.ratesKbps) {
		const std::filesystem::path dir = std::filesystem::path(sweep.workDir) / fmt::format("r{:g}", rate);
		std::error_code ec;
		std::filesystem::create_directories(dir, ec);
		if (ec)
			return common::unexpected("cannot create " + dir.string() + ": " + ec.message());

		/* facewire: each ladder variant with the texture fitted to the rest of the budget. */
		{
			std::vector<FacewireRun> runs;
			std::vector<SweepCandidate> cands;
			for (std::size_t i = 0; i < ladder.size(); ++i) {
				auto run = fitFacewire(clip, options, ladder[i], ladderKeys[i], rate);
				if (!run)
					return common::unexpected("facewire at " + fmt::format("{:g}", rate) +
								  " kbit/s: " + run.error());
				SweepCandidate c;
				c.actualKbps = run->actualKbps;
				if (c.actualKbps <= rate * (1.0 + kBudgetTolerance)) {
					PsnrYMean m(clip);
					auto held = renderReceived(clip, run->options, run->wire,
								   [&](int64_t f, const cv::Mat &img) { m.add(static_cast<int>(f), img); });
					if (!held)
						return common::unexpected(held.error());
					c.psnrYDb = m.mean();
					c.scored = true;
				}
				cands.push_back(c);
				runs.push_back(std::move(*run));
			}
			const int chosen = chooseVariant(cands, rate);
			const FacewireRun &run = runs[static_cast<std::size_t>(chosen)];
			auto [err, measures] = fullScore([&](SweepScorer &scorer) -> std::string {
				auto held = renderReceived(clip, run.options, run.wire,
							   [&](int64_t f, const cv::Mat &img) { scorer.add(static_cast<int>(f), img); });
				return held ? std::string() : held.error();
			});
			if (!err.empty())
				return common::unexpected(err);
			SweepPoint p;
			p.system = "facewire";
			p.targetKbps = rate;
			p.actualKbps = run.actualKbps;
			p.withinBudget = run.actualKbps <= rate * (1.0 + kBudgetTolerance);
			p.width = run.texture.size.width;
			p.height = run.texture.size.height;
			p.fps = clip.fps;
			p.measures = measures;
			p.variantsTried = static_cast<int>(ladder.size());
			p.lookahead = run.variant.lookahead;
			p.threshold = run.variant.threshold;
			p.quantStep = run.variant.quantStep;
			p.textureQuality = run.texture.quality;
			p.textureFormat = common::toString(run.texture.codec);
			p.textureBytes = run.wire.stats.textureBytes;
			p.keyframeBytes = run.wire.stats.keyframeBytes;
			p.otherBytes = run.wire.stats.sessionBytes + run.wire.stats.byeBytes;
			p.datagrams = wireDatagrams(run.wire.stats);
			p.keyframesPerSecond = static_cast<double>(run.wire.keyframes.size()) / duration;
			p.wireKbpsUdp = kbpsOf(wireBytes(run.wire.stats) + kUdpIpv4Header * p.datagrams, duration);
			FW_LOG(Eval, info, "rate {:g}: facewire N={} t={} q={} texture {}x{} q{}: {:.2f} kbit/s, "
			       "PSNR-Y {:.2f}", rate, p.lookahead, p.threshold, p.quantStep, p.width, p.height,
			       p.textureQuality, p.actualKbps, measures.psnrYDb);
			result.points.push_back(p);
		}

		/* The codecs: every variant encoded, those within budget scored by PSNR-Y, the best fully. */
		std::vector<std::pair<double, CodecVariant>> svtRanked;
		const std::pair<const char *, const char *> systems[] = {
			{ "libx264", "libx264" }, { "libsvtav1", "libsvtav1" }, { "libaom", "libaom-av1" } };
		for (const auto &[system, encoder] : systems) {
			if (!has(encoder)) {
				SweepPoint p;
				p.system = system;
				p.targetKbps = rate;
				p.ok = false;
				p.error = std::string("encoder ") + encoder + " not available in this ffmpeg";
				result.points.push_back(p);
				continue;
			}
			std::vector<CodecVariant> variants;
			if (std::string(system) == "libaom") {
				/* The best few of SVT-AV1 at this rate, two-pass. */
				std::sort(svtRanked.begin(), svtRanked.end(),
					  [](const auto &a, const auto &b) { return a.first > b.first; });
				for (std::size_t i = 0; i < std::min(kAomVariants, svtRanked.size()); ++i) {
					CodecVariant v = svtRanked[i].second;
					v.encoder = encoder;
					v.passes = 2;
					variants.push_back(v);
				}
				if (variants.empty())
					variants.push_back({ encoder, 4, 4, 2 });
			} else {
				for (CodecVariant v : grid) {
					v.encoder = encoder;
					variants.push_back(v);
				}
			}

			std::vector<EncodedStream> streams;
			std::vector<SweepCandidate> cands;
			for (const CodecVariant &v : variants) {
				EncodedStream s = encodeVariant(clip.frames, clip.fps, rate, v, dir.string());
				SweepCandidate c;
				c.actualKbps = s.ok ? s.actualKbps : std::numeric_limits<double>::infinity();
				if (s.ok && s.actualKbps <= rate * (1.0 + kBudgetTolerance)) {
					PsnrYMean m(clip);
					const std::string err = decodeShown(s, n, clip.size,
									    [&](int f, const cv::Mat &img) { m.add(f, img); });
					if (err.empty()) {
						c.psnrYDb = m.mean();
						c.scored = true;
					} else {
						FW_LOG(Eval, warn, "{}: {}", s.path, err);
					}
				} else if (!s.ok) {
					FW_LOG(Eval, warn, "{} /{} size /{} fps: {}", encoder, v.divisorSize, v.divisorFps, s.error);
				}
				if (std::string(system) == "libsvtav1" && c.scored)
					svtRanked.emplace_back(c.psnrYDb, v);
				cands.push_back(c);
				streams.push_back(std::move(s));
			}
			const int chosen = chooseVariant(cands, rate);
			if (chosen < 0 || !streams[static_cast<std::size_t>(chosen)].ok) {
				SweepPoint p;
				p.system = system;
				p.targetKbps = rate;
				p.ok = false;
				p.error = streams.empty() ? "no variant" : streams.front().error;
				result.points.push_back(p);
				continue;
			}
			const EncodedStream &s = streams[static_cast<std::size_t>(chosen)];
			auto [err, measures] = fullScore([&](SweepScorer &scorer) {
				return decodeShown(s, n, clip.size, [&](int f, const cv::Mat &img) { scorer.add(f, img); });
			});
			SweepPoint p = codecPoint(system, s, static_cast<int>(variants.size()));
			if (!err.empty()) {
				p.ok = false;
				p.error = err;
			}
			p.measures = measures;
			FW_LOG(Eval, info, "rate {:g}: {} {}x{} @ {:.2f} fps: {:.2f} kbit/s, PSNR-Y {:.2f}", rate, system,
			       p.width, p.height, p.fps, p.actualKbps, measures.psnrYDb);
			result.points.push_back(p);
		}
		std::filesystem::remove_all(dir, ec);
	}
	return result;
}

} /* namespace facewire::tools */
