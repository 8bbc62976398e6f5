/* SPDX-License-Identifier: MIT */
/* --rate-sweep: facewire and three codecs at the same total rates, scored by the same code. */
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "facewire/common/quality_measures.h"
#include "facewire/common/result.h"
#include "facewire/sender/face_analyzer.h"

#include "eval_options.h"
#include "eval_run.h"

namespace facewire::tools {

/* What one system's output over the clip scores; NaN where nothing could be measured. */
struct SweepMeasures {
	double psnrYDb = 0, ssimY = 0, psnrFaceDb = 0; /* as compareFrames: luma, luma, RGB in the face box */
	double gmsd = 0; /* on luma, common::gmsd */
	double brisque = 0; /* mean over every brisqueStride-th frame */
	/* dlib (the sender's analyzer) on the output against dlib on the input, % of the input's IOD. */
	double landmarkErrorIod = 0, landmarkErrorIodP95 = 0;
	/* The same for the iris centres, over frames where the input's two irises were found. */
	double irisErrorIod = 0, irisErrorIodP95 = 0;
	int landmarkFrames = 0; /* input frames with a face */
	int outputFacesMissing = 0; /* of those, frames where dlib found no face in the output */
	int irisFrames = 0;
};

/*
 * Scores one output sequence, frame by frame in order (add(0), add(1), ...).
 * The analyzer is borrowed (reset() at construction: each output is a new
 * stream); brisque may be null (BRISQUE then NaN). Landmark and iris errors
 * are per frame means over the points, then the mean and p95 over frames;
 * an output frame where no face is found counts in outputFacesMissing and
 * not in the errors.
 */
class SweepScorer
{
public:
	SweepScorer(const ClipData &clip, const std::vector<common::GmsdReference> &gmsdRefs,
		    sender::FaceAnalyzer *analyzer, common::BrisqueScorer *brisque, int brisqueStride);
	void add(int frame, const cv::Mat &output);
	SweepMeasures result() const;

private:
	const ClipData &clip_;
	const std::vector<common::GmsdReference> &gmsdRefs_;
	sender::FaceAnalyzer *analyzer_;
	common::BrisqueScorer *brisque_;
	int brisqueStride_;
	std::vector<double> psnrY_, ssim_, psnrFace_, gmsd_, brisqueScores_, landmark_, iris_;
	int landmarkFrames_ = 0, missing_ = 0;
};

/* PSNR-Y of every frame's output, the cheap score variants are chosen by. */
class PsnrYMean
{
public:
	explicit PsnrYMean(const ClipData &clip) : clip_(clip) {}
	void add(int frame, const cv::Mat &output);
	double mean() const { return n_ ? sum_ / n_ : 0.0; }

private:
	const ClipData &clip_;
	double sum_ = 0;
	int n_ = 0;
};

/* A variant tried at one rate: what it cost and the score it is chosen by. */
struct SweepCandidate {
	double actualKbps = 0;
	double psnrYDb = 0;
	bool scored = false; /* false: over budget, not scored */
};

/*
 * The variant a system sends at a rate: the best PSNR-Y among those within
 * kBudgetTolerance of the target; when none is, the cheapest one. -1 if the
 * list is empty.
 */
int chooseVariant(const std::vector<SweepCandidate> &candidates, double targetKbps);

/* A variant may exceed the target rate by this fraction and still count as at that rate. */
inline constexpr double kBudgetTolerance = 0.10;

/* One system at one rate, as the JSON's rate_sweep entry. */
struct SweepPoint {
	std::string system; /* facewire, libx264, libsvtav1, libaom */
	double targetKbps = 0, actualKbps = 0;
	bool withinBudget = false;
	int width = 0, height = 0; /* facewire: the texture's size as sent; codecs: the encoded size */
	double fps = 0; /* frames delivered per second of clip */
	SweepMeasures measures;
	int variantsTried = 0;
	/* facewire only */
	int lookahead = 0;
	double threshold = 0, quantStep = 0;
	int textureQuality = 0;
	std::string textureFormat;	/* "AVIF", "WebP", "JPEG" */
	uint64_t textureBytes = 0, keyframeBytes = 0, otherBytes = 0, datagrams = 0;
	double keyframesPerSecond = 0;
	double wireKbpsUdp = 0; /* with 28 B of UDP/IPv4 per datagram */
	bool ok = true;
	std::string error;
};

struct SweepResult {
	std::vector<SweepPoint> points;
	double inputBrisque = 0; /* the input clip itself, the same frames */
};

struct RateSweepOptions {
	std::vector<double> ratesKbps;
	int brisqueStride = 10;
	std::string workDir;
};

/* A facewire configuration of the sweep's ladder (the texture is fitted to what is left). */
struct FacewireVariant {
	int lookahead;
	float threshold; /* px */
	float quantStep;
};
std::vector<FacewireVariant> facewireLadder();

common::Result<SweepResult, std::string> runRateSweep(const ClipData &clip, const EvalOptions &options,
						       const RateSweepOptions &sweep);

/* "2,4,8" -> {2, 4, 8}; an error for anything but positive numbers. */
common::Result<std::vector<double>, std::string> parseRates(const std::string &text);

} /* namespace facewire::tools */
