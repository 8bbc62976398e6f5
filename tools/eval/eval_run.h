/* SPDX-License-Identifier: MIT */
/* One evaluation: analysis once, then each mode through the wire to reconstructed frames. */
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "facewire/common/image_metrics.h"
#include "facewire/common/result.h"
#include "facewire/sender/face_analyzer.h"
#include "facewire/sender/keyframe_pipeline.h"

#include "eval_options.h"
#include "wire_link.h"

namespace facewire::tools {

/* The clip in memory with its analysis: what every mode starts from. */
struct ClipData {
	std::vector<cv::Mat> frames;
	std::vector<common::ReferenceFrame> refs;
	std::vector<sender::AnalysisResult> analysis;
	/* What the sender sends: the analysis' points, smoothed unless --no-smooth. */
	std::vector<common::FeatureVector> points;
	/* Landmark box + 10% of the input's face, held over frames without one. */
	std::vector<cv::Rect> faceBoxes;
	std::vector<double> analysisMs;
	std::vector<double> trackMs; /* frames that did not run the detector */
	std::vector<double> detectMs; /* frames that did */
	double fps = 0;
	cv::Size size;
	int facesFound = 0;
	int facesMissing = 0;
	bool truncated = false;
	std::string truncatedReason;
	int64_t baseFrame = -1; /* first frame with a face */
};

common::Result<ClipData, std::string> loadAndAnalyse(const EvalOptions &options);

/* Per-metric mean and standard deviation over frames. */
struct MetricSummary {
	common::FrameMetrics mean{};
	common::FrameMetrics std{};
};

MetricSummary summarise(const std::vector<common::FrameMetrics> &perFrame);

/* What the receiver got once: the base texture through its codec. */
struct BaseTexture {
	std::vector<uint8_t> bytes;
	cv::Mat decoded;
};

common::Result<BaseTexture, std::string> encodeBaseTexture(const ClipData &clip, int quality);

struct ModeResult {
	std::vector<int64_t> keyframes;
	WireStats wire;
	uint64_t wireTotal = 0;
	double volumeRatio = 0;
	double keyframeKbps = 0;
	std::vector<common::FrameMetrics> perFrame;
	MetricSummary summary;
	std::vector<double> renderMs;
	std::vector<double> decisionNs;
	std::vector<std::vector<uint8_t>> keyframeDatagrams;
	int framesHeld = 0;
	/* Each keyframe point as decoded against as measured (sent), px: the wire's rounding and slack. */
	double decodedErrorP99 = 0, decodedErrorMax = 0;
};

using FrameCallback = std::function<void(int64_t frame, const cv::Mat &output)>;

/* The sender's keyframe decisions over the clip (decisionNs, if given, gets each face frame's time). */
std::vector<sender::Keyframe> selectKeyframes(const ClipData &clip, const EvalOptions &options,
					      const common::SelectorConfig &selector, sender::KeyframeMode mode,
					      std::vector<double> *decisionNs = nullptr);

/* SESSION, texture, keyframes and BYE through wire bytes (options.stream: quant step, SESSION). */
common::Result<WireResult, std::string> sendOverWire(const ClipData &clip, const EvalOptions &options,
						     const common::SelectorConfig &selector,
						     std::span<const uint8_t> texture,
						     const std::vector<sender::Keyframe> &keys);

/* Every payload byte of a wire run (UDP/IPv4 headers not included). */
uint64_t wireBytes(const WireStats &w);
uint64_t wireDatagrams(const WireStats &w);

/*
 * The receiver half: decodes the texture (scaled up to the frame when it was
 * sent smaller, as the receiver does), interpolates the decoded keyframes and
 * renders every frame, calling onFrame(f, image). Returns the frames held
 * (before the base frame or past the last keyframe); renderMs gets each
 * frame's time if given.
 */
common::Result<int, std::string> renderReceived(const ClipData &clip, const EvalOptions &options,
						const WireResult &wire, const FrameCallback &onFrame,
						std::vector<double> *renderMs = nullptr);

/* Keyframes of `mode` -> wire -> decode -> interpolation -> reconstruction -> metrics. */
common::Result<ModeResult, std::string> runMode(const ClipData &clip, const BaseTexture &base,
						const EvalOptions &options, const common::SelectorConfig &selector,
						sender::KeyframeMode mode, const FrameCallback &onFrame = {});

/* Metrics of showing the base texture unchanged on every frame. */
ModeResult runBaseline(const ClipData &clip, const BaseTexture &base, const FrameCallback &onFrame = {});

double median(std::vector<double> v);

} /* namespace facewire::tools */
