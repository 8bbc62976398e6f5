/* SPDX-License-Identifier: MIT */
/* What a sender stream is made with: one set of defaults for the daemon and the eval tool. */
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>

#include <opencv2/core/types.hpp>

#include "facewire/common/keyframe_selector.h"
#include "facewire/common/landmark_filter.h"
#include "facewire/common/result.h"
#include "facewire/protocol/messages.h"

namespace facewire::sender {

struct StreamSettings {
	/* The paper's N = 5 and 4 px. */
	common::SelectorConfig selector{ 5, 4.0f, common::ThresholdMode::Pixels };
	/*
	 * 1 px: its 0.29 px RMS rounding error is far below the detector's own
	 * 0.8-2.5 px jitter (talk_d3: MSE1 645.2 at 1 px vs 645.7 at 0.5 px),
	 * and each halving of the step costs 1 bit per coordinate, 140 a keyframe.
	 */
	float quantStep = 1.0f;
	/*
	 * A coordinate may be sent up to this far from where it was measured
	 * (px), not only rounded to the nearest step: a PREDICTIVE record then
	 * takes the codes its prediction makes cheapest (protocol's
	 * chooseWithinSlack). 0, or below quantStep / 2: the nearest step.
	 */
	float coordTolerance = 0.0f;
	/* Wire v2: PREDICTIVE records tree-predicted (docs/protocol.md 11.17); v1 always chains. */
	protocol::PointPrediction pointPrediction = protocol::PointPrediction::Tree;
	/* JPEG quality of the base texture; 85 keeps a 512x512 face at ~20-35 KB. */
	int textureQuality = 85;
	/* Smooth landmark jitter before keyframe selection (false: the raw detector). */
	bool smooth = true;
	/* Smooth only what the selector sees and send the raw points: fewer keyframes, no lag. */
	bool smoothSelectionOnly = false;
	common::LandmarkFilterConfig filter;
	std::string modelPath = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
	double detectScale = 0.5;
};

/*
 * The selector of a stream from the --selector and --max-error flags (one
 * parser for the daemon and the eval tool): kind "paper", "even" or
 * "error-bounded"; maxError "1.5", "1.5px" (pixels) or "2%iod" / "2%"
 * (percent of the inter-ocular distance), empty for the default. The
 * result's quantStep is settings.quantStep, so the error-bounded selector
 * models the rounding the receiver sees. An error says which flag is wrong.
 */
common::Result<common::SelectorConfig, std::string> selectorFromFlags(const StreamSettings &settings,
								      std::string_view kind,
								      std::string_view maxError);

/* --point-prediction's names, "chain" and "tree", for CLI11's CheckedTransformer. */
const std::map<std::string, protocol::PointPrediction> &pointPredictionNames();

/* "paper", "even", "error-bounded": the names selectorFromFlags reads. */
const char *selectorKindName(common::SelectorKind kind);

/*
 * The keyframe stream's operating points: what -N, --selector, --max-error,
 * --quant-step and --coord-tolerance are when not given (docs/operations.md,
 * "Fewer bits a keyframe").
 * - Paper: the paper's selector, N = 5, 4 px reversals, 1 px steps, no slack.
 * - Thin: error-bounded, N = 7, 14 px, 1.5 px steps, 1 px of slack. On the
 *   shared clips 2.86 kbit/s of keyframes on the wire against 4.79, at
 *   -0.01 to -0.23 dB of face PSNR and 66-69 ms more latency; on a thin link it
 *   leaves fewer keyframes to drop and more of the link to the texture.
 */
enum class OperatingPoint { Paper, Thin };

struct OperatingPointFlags {
	int lookahead;
	std::string_view selector;	/* selectorFromFlags' kind */
	std::string_view maxError;	/* its bound; empty: the selector's default */
	float quantStep;
	float coordTolerance;
};

OperatingPointFlags operatingPointFlags(OperatingPoint point);

/* "auto" takes the thin point on a --max-kbps link below this, the paper's otherwise. */
inline constexpr double kThinPointBelowKbps = 12.0;

/* --operating-point: "paper", "thin", or "auto" (from maxKbps; 0 is unlimited). An error names the flag. */
common::Result<OperatingPoint, std::string> operatingPointFromFlag(std::string_view name, double maxKbps);

const char *operatingPointName(OperatingPoint point);

/* Which of a point's flags were given by hand, on the command line or in --config: those win. */
struct GivenFlags {
	bool lookahead = false, selector = false, maxError = false, quantStep = false, coordTolerance = false;
};

/* The point's values where not given: into settings, and into the selector flags' text (for selectorFromFlags). */
void fillFromOperatingPoint(OperatingPoint point, const GivenFlags &given, StreamSettings &settings,
			    std::string &selector, std::string &maxError);

/* The SESSION a stream of these settings announces (texture fields left to the fragmenter). */
protocol::SessionParams sessionParams(const StreamSettings &settings, cv::Size size, double fps, int64_t baseFrame);

} /* namespace facewire::sender */
