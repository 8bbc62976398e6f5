/* SPDX-License-Identifier: MIT */
/* The evaluation pipeline, the same stages the daemons run, in one process. */
#include "eval_run.h"

#include "facewire/common/image_codec.h"

#include <algorithm>
#include <map>
#include <chrono>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/log.h"
#include "facewire/common/quantization.h"
#include "facewire/receiver/feature_track.h"
#include "facewire/receiver/reconstructor.h"
#include "facewire/sender/dlib_face_analyzer.h"
#include "facewire/sender/file_frame_source.h"

namespace facewire::tools {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0)
{
	return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/* Bits of UDP/IPv4 header a daemon pays per datagram. */
constexpr uint64_t kUdpIpv4Header = 28;

cv::Rect clipRect(const cv::Rect2f &r, cv::Size size)
{
	cv::Rect box(cv::Point(static_cast<int>(std::floor(r.x)), static_cast<int>(std::floor(r.y))),
		     cv::Point(static_cast<int>(std::ceil(r.x + r.width)), static_cast<int>(std::ceil(r.y + r.height))));
	return box & cv::Rect(cv::Point(0, 0), size);
}

} /* namespace */

double median(std::vector<double> v)
{
	if (v.empty())
		return 0;
	const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
	std::nth_element(v.begin(), mid, v.end());
	if (v.size() % 2)
		return *mid;
	return (*mid + *std::max_element(v.begin(), mid)) / 2;
}

common::Result<ClipData, std::string> loadAndAnalyse(const EvalOptions &options)
{
	auto source = sender::openFileSource(options.input);
	if (!source)
		return common::unexpected(source.error());

	sender::DlibAnalyzerConfig acfg;
	acfg.modelPath = options.stream.modelPath;
	acfg.detectScale = options.stream.detectScale;
	auto analyzer = sender::createDlibAnalyzer(acfg);
	if (!analyzer)
		return common::unexpected(analyzer.error());

	ClipData clip;
	clip.fps = (*source)->fps();
	clip.size = (*source)->size();
	const int64_t hint = (*source)->frameCountHint();
	const int64_t limit = options.maxFrames > 0 ? options.maxFrames : -1;
	const int64_t expected = limit > 0 ? (hint > 0 ? std::min(limit, hint) : limit) : hint;

	sender::Frame frame;
	std::optional<cv::Rect> lastBox;
	common::LandmarkFilter filter(options.stream.filter);
	while (limit < 0 || static_cast<int64_t>(clip.frames.size()) < limit) {
		const sender::ReadStatus st = (*source)->read(frame);
		if (st == sender::ReadStatus::End)
			break;
		if (st == sender::ReadStatus::Error) {
			clip.truncated = true;
			clip.truncatedReason = (*source)->lastError();
			FW_LOG(Eval, warn, "{}: stopped after {} frames: {}", options.input,
			       clip.frames.size(), clip.truncatedReason);
			break;
		}
		if (frame.bgr.size() != clip.size) {
			clip.truncated = true;
			clip.truncatedReason = "frame size changed mid-stream";
			FW_LOG(Eval, warn, "{}: frame {} changed size, stopping", options.input, clip.frames.size());
			break;
		}

		const auto t0 = Clock::now();
		sender::AnalysisResult r = (*analyzer)->analyze(frame.bgr);
		const double ms = msSince(t0);
		clip.analysisMs.push_back(ms);
		(r.detectorRan ? clip.detectMs : clip.trackMs).push_back(ms);

		if (r.faceFound) {
			++clip.facesFound;
			if (clip.baseFrame < 0)
				clip.baseFrame = static_cast<int64_t>(clip.frames.size());
			lastBox = clipRect(common::landmarkBox(r.points, 0.1f), clip.size);
			clip.points.push_back(options.stream.smooth ? filter.filter(r.points, static_cast<float>(1.0 / clip.fps))
							     : r.points);
		} else {
			++clip.facesMissing;
			filter.reset();
			clip.points.push_back(r.points);
		}
		clip.faceBoxes.push_back(lastBox.value_or(cv::Rect()));
		clip.analysis.push_back(r);
		clip.refs.push_back(common::makeReferenceFrame(frame.bgr));
		clip.frames.push_back(frame.bgr.clone());
		clip.refs.back().bgr = clip.frames.back();

		const std::size_t n = clip.frames.size();
		if (options.progress && n % 100 == 0)
			FW_LOG(Eval, info, "analysed {}{} frames", n,
			       expected > 0 ? fmt::format("/{}", expected) : std::string());
	}

	if (clip.frames.empty())
		return common::unexpected(options.input + ": no frames could be read" +
					  (clip.truncatedReason.empty() ? "" : ": " + clip.truncatedReason));
	if (clip.baseFrame < 0)
		return common::unexpected(fmt::format("{}: no face found in {} frames", options.input,
						      clip.frames.size()));
	/* Frames before the first face are scored on the first face's box. */
	for (int64_t f = 0; f < clip.baseFrame; ++f)
		clip.faceBoxes[static_cast<std::size_t>(f)] = clip.faceBoxes[static_cast<std::size_t>(clip.baseFrame)];
	if (clip.facesMissing)
		FW_LOG(Eval, warn, "{}: {} of {} frames without a face", options.input, clip.facesMissing,
		       clip.frames.size());
	return clip;
}

MetricSummary summarise(const std::vector<common::FrameMetrics> &perFrame)
{
	constexpr std::size_t kFields = sizeof(common::FrameMetrics) / sizeof(double);
	static_assert(sizeof(common::FrameMetrics) == kFields * sizeof(double));
	std::array<double, kFields> sum{}, sq{};
	std::array<std::size_t, kFields> count{};
	for (const auto &m : perFrame) {
		const double *v = reinterpret_cast<const double *>(&m);
		for (std::size_t i = 0; i < kFields; ++i) {
			/* Face PSNR is NaN where the box left the frame; skip, do not poison the mean. */
			if (!std::isfinite(v[i]))
				continue;
			sum[i] += v[i];
			sq[i] += v[i] * v[i];
			++count[i];
		}
	}
	MetricSummary s;
	double *mean = reinterpret_cast<double *>(&s.mean);
	double *sd = reinterpret_cast<double *>(&s.std);
	for (std::size_t i = 0; i < kFields; ++i) {
		if (!count[i]) {
			mean[i] = sd[i] = std::nan("");
			continue;
		}
		mean[i] = sum[i] / static_cast<double>(count[i]);
		sd[i] = std::sqrt(std::max(0.0, sq[i] / static_cast<double>(count[i]) - mean[i] * mean[i]));
	}
	return s;
}

common::Result<BaseTexture, std::string> encodeBaseTexture(const ClipData &clip, int quality)
{
	BaseTexture base;
	const cv::Mat &img = clip.frames[static_cast<std::size_t>(clip.baseFrame)];
	if (!cv::imencode(".jpg", img, base.bytes, { cv::IMWRITE_JPEG_QUALITY, quality }))
		return common::unexpected(std::string("JPEG encoding of the base frame failed"));
	return base;
}

std::vector<sender::Keyframe> selectKeyframes(const ClipData &clip, const EvalOptions &options,
					      const common::SelectorConfig &selector, sender::KeyframeMode mode,
					      std::vector<double> *decisionNs)
{
	sender::KeyframePipeline pipeline(selector, mode);
	std::vector<sender::Keyframe> keys;
	for (std::size_t f = 0; f < clip.frames.size(); ++f) {
		const auto &a = clip.analysis[f];
		const auto t0 = Clock::now();
		/* Selection always sees the smoothed points; what is sent may be the raw ones. */
		const common::FeatureVector &sent = options.stream.smoothSelectionOnly ? a.points : clip.points[f];
		pipeline.push(static_cast<int64_t>(f), a.faceFound, sent, clip.points[f], keys);
		if (a.faceFound && decisionNs)
			decisionNs->push_back(std::chrono::duration<double, std::nano>(Clock::now() - t0).count());
	}
	pipeline.finish(keys);
	return keys;
}

common::Result<WireResult, std::string> sendOverWire(const ClipData &clip, const EvalOptions &options,
						     const common::SelectorConfig &selector,
						     std::span<const uint8_t> texture,
						     const std::vector<sender::Keyframe> &keys)
{
	sender::StreamSettings settings = options.stream;
	settings.selector = selector;
	WireSetup setup;
	setup.session = sender::sessionParams(settings, clip.size, clip.fps, clip.baseFrame);
	setup.quantStep = settings.quantStep;
	setup.coordTolerance = settings.coordTolerance;
	setup.prediction = settings.pointPrediction;
	return transmit(setup, texture, keys);
}

uint64_t wireBytes(const WireStats &w)
{
	return w.sessionBytes + w.textureBytes + w.keyframeBytes + w.byeBytes;
}

uint64_t wireDatagrams(const WireStats &w)
{
	return w.sessionDatagrams + w.textureDatagrams + w.keyframeDatagrams + w.byeDatagrams;
}

common::Result<int, std::string> renderReceived(const ClipData &clip, const EvalOptions &options,
						const WireResult &wire, const FrameCallback &onFrame,
						std::vector<double> *renderMs)
{
	/* Receiver: the texture as decoded from the reassembled bytes, within the SESSION's size as receiver_core.cpp does. */
	common::ImageLimits limits;
	limits.maxWidth = static_cast<uint32_t>(clip.size.width);
	limits.maxHeight = static_cast<uint32_t>(clip.size.height);
	limits.maxPixels = static_cast<uint64_t>(limits.maxWidth) * limits.maxHeight;
	auto decoded = common::decodeImage(wire.texture, limits);
	if (!decoded)
		return common::unexpected(std::string("the receiver could not decode the base texture: ") +
					  common::toString(decoded.error()));
	cv::Mat texture = decoded->bgr;
	if (texture.size() != clip.size) {
		/* A thin link's texture is smaller: scaled up as receiver_core.cpp does. */
		cv::Mat full;
		cv::resize(texture, full, clip.size, 0, 0, cv::INTER_CUBIC);
		texture = full;
	}

	receiver::FeatureTrack track;
	common::FeatureVector baseFv{};
	bool haveBase = false;
	for (const auto &k : wire.keyframes) {
		common::FeatureVector fv;
		if (!common::dequantise(k.coords, options.stream.quantStep, fv))
			return common::unexpected(fmt::format("keyframe {} has {} coordinates", k.frame, k.coords.size()));
		track.addKeyframe(k.frame, fv);
		if (k.frame == clip.baseFrame) {
			baseFv = fv;
			haveBase = true;
		}
	}
	if (!haveBase)
		return common::unexpected(std::string("the base frame's keyframe did not arrive"));

	receiver::ReconstructorConfig rcfg;
	rcfg.mesh = options.mesh == "candide3" ? receiver::MeshKind::Candide3 : receiver::MeshKind::Builtin;
	rcfg.candidePath = options.candidePath;
	auto recon = receiver::Reconstructor::create(rcfg, texture, baseFv);
	if (!recon)
		return common::unexpected(recon.error());

	int held = 0;
	cv::Mat rendered;
	for (std::size_t f = 0; f < clip.frames.size(); ++f) {
		common::FeatureVector fv;
		const receiver::TrackStatus st = track.featuresAt(static_cast<int64_t>(f), fv);
		if (st == receiver::TrackStatus::Before || st == receiver::TrackStatus::Held) {
			/* Before the base frame or after the last keyframe there is nothing to move to. */
			++held;
			if (st == receiver::TrackStatus::Before)
				fv = baseFv;
		}
		const auto t0 = Clock::now();
		(*recon)->render(fv, rendered);
		if (renderMs)
			renderMs->push_back(msSince(t0));
		onFrame(static_cast<int64_t>(f), rendered);
	}
	return held;
}

common::Result<ModeResult, std::string> runMode(const ClipData &clip, const BaseTexture &base,
						const EvalOptions &options, const common::SelectorConfig &selector,
						sender::KeyframeMode mode, const FrameCallback &onFrame)
{
	ModeResult out;

	/* Sender: keyframe decisions, timed per frame. */
	const std::vector<sender::Keyframe> keys = selectKeyframes(clip, options, selector, mode, &out.decisionNs);

	/* The wire: every message to bytes and back. */
	auto wire = sendOverWire(clip, options, selector, base.bytes, keys);
	if (!wire)
		return common::unexpected(wire.error());
	out.wire = wire->stats;
	out.wireTotal = wireBytes(out.wire);
	for (const auto &k : wire->keyframes)
		out.keyframes.push_back(k.frame);
	{
		std::vector<double> errors;
		std::map<int64_t, const common::FeatureVector *> sent;
		for (const auto &k : keys)
			sent[k.frame] = &k.points;
		for (const auto &k : wire->keyframes) {
			common::FeatureVector fv;
			const auto it = sent.find(k.frame);
			if (it == sent.end() || !common::dequantise(k.coords, options.stream.quantStep, fv))
				continue;
			for (std::size_t p = 0; p < fv.size(); ++p)
				errors.push_back(std::hypot(fv[p].x - (*it->second)[p].x, fv[p].y - (*it->second)[p].y));
		}
		if (!errors.empty()) {
			std::sort(errors.begin(), errors.end());
			out.decodedErrorMax = errors.back();
			out.decodedErrorP99 = errors[std::min(errors.size() - 1, errors.size() * 99 / 100)];
		}
	}

	out.perFrame.reserve(clip.frames.size());
	auto held = renderReceived(clip, options, *wire, [&](int64_t f, const cv::Mat &rendered) {
		out.perFrame.push_back(common::compareFrames(clip.refs[static_cast<std::size_t>(f)], rendered,
							     clip.faceBoxes[static_cast<std::size_t>(f)]));
		if (onFrame)
			onFrame(f, rendered);
	}, &out.renderMs);
	if (!held)
		return common::unexpected(held.error());
	out.framesHeld = *held;
	out.keyframeDatagrams = std::move(wire->keyframeDatagrams);

	const double duration = static_cast<double>(clip.frames.size()) / clip.fps;
	out.volumeRatio = static_cast<double>(keys.size()) / static_cast<double>(clip.frames.size());
	out.keyframeKbps = static_cast<double>(out.wire.keyframeBytes + kUdpIpv4Header * out.wire.keyframeDatagrams) *
			   8.0 / duration / 1000.0;
	out.summary = summarise(out.perFrame);
	return out;
}

ModeResult runBaseline(const ClipData &clip, const BaseTexture &base, const FrameCallback &onFrame)
{
	ModeResult out;
	const cv::Mat texture = cv::imdecode(base.bytes, cv::IMREAD_COLOR);
	for (std::size_t f = 0; f < clip.frames.size(); ++f) {
		out.perFrame.push_back(common::compareFrames(clip.refs[f], texture, clip.faceBoxes[f]));
		if (onFrame)
			onFrame(static_cast<int64_t>(f), texture);
	}
	out.summary = summarise(out.perFrame);
	return out;
}

} /* namespace facewire::tools */
