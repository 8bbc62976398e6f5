/* SPDX-License-Identifier: MIT */
/* Conventional codecs (ffmpeg x264 / SVT-AV1 / libaom) at facewire's bit rate, scored like facewire. */
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "facewire/common/image_metrics.h"

namespace facewire::tools {

struct CodecVariant {
	std::string encoder; /* "libx264" | "libsvtav1" | "libaom-av1" */
	int divisorSize; /* 1, 2, 4: encode at width/d x height/d (rounded down to even) */
	int divisorFps; /* 1, 2, 4: send every d-th frame */
	/*
	 * 1: one pass with the real-time settings (libaom-av1: -usage realtime);
	 * 2: libaom-av1 only, two-pass good-quality VBR at -cpu-used 6, the
	 * rate sweep's best-effort ceiling (no delay or buffer constraint).
	 */
	int passes = 1;
};

struct CodecResult {
	std::string encoder;
	int width, height; /* encoded size */
	double fps; /* encoded frame rate */
	double targetKbps, actualKbps;
	common::FrameMetrics mean; /* per-frame metrics averaged over the clip, NaN frames skipped */
	bool ok;
	std::string error;
};

/*
 * Encodes `frames` (BGR, all one size, at `fps`) with ffmpeg at targetKbps
 * (the total bits the facewire interp mode used, over the clip's duration),
 * decodes, upscales back to full size (bicubic) and frame-holds back to full
 * rate, and scores every frame with compareFrames against the original using
 * faceBoxes[i]. actualKbps = the encoded stream's size * 8 / duration.
 *
 * What is counted: the elementary stream only (Annex B H.264, low-overhead
 * AV1 OBUs), no container, and without the SEI in which x264 writes its own
 * settings string (~0.6 KB, more than a second of the whole budget at 4
 * kbit/s, and no receiver needs it). Rate control targets
 * targetKbps with a 2 s buffer and a single keyframe (videoconference-style
 * settings, see CALIBRATION.md).
 *
 * Frame hold: decoded frame k stands for source frame k * divisorFps and is
 * scored against source frames k*d .. k*d + d - 1, i.e. without the latency
 * a real receiver would add; that flatters the codec slightly.
 *
 * ffmpeg is run as a child process (posix_spawnp, argument vector, no shell),
 * raw bgr24 piped in and out; the bit streams and ffmpeg's logs stay in
 * workDir (created if missing) as <encoder>_s<d>_f<d>.{h264,obu,log}. A
 * missing encoder or a failing ffmpeg gives ok = false and an error for that
 * variant; the others still run.
 */
std::vector<CodecResult> compareCodecs(const std::vector<cv::Mat> &frames, double fps,
				       double targetKbps, const std::vector<cv::Rect> &faceBoxes,
				       const std::vector<CodecVariant> &variants,
				       const std::string &workDir);

/*
 * libx264 and libsvtav1 (libaom-av1 if this ffmpeg lacks SVT-AV1) at size
 * divisors 1, 2, 4 times frame-rate divisors 1, 2, 4: all 9 combinations,
 * since at a few kbit/s only the smallest and slowest come near the target.
 */
std::vector<CodecVariant> defaultCodecVariants();

/* One variant encoded: the bit stream on disk and what it cost. */
struct EncodedStream {
	CodecVariant variant;
	int width = 0, height = 0; /* encoded size */
	double fps = 0; /* encoded frame rate */
	double targetKbps = 0, actualKbps = 0;
	std::string path; /* the elementary stream */
	int sentFrames = 0;
	bool ok = false;
	std::string error;
};

/*
 * Encodes `frames` with one variant (see compareCodecs for what is counted),
 * into workDir/<encoder>_s<d>_f<d>[_2pass].<h264|obu>. The same preconditions
 * as compareCodecs, checked by the caller.
 */
EncodedStream encodeVariant(const std::vector<cv::Mat> &frames, double fps, double targetKbps,
			    const CodecVariant &variant, const std::string &workDir);

/* Called once per source frame, in order, with the decoded frame shown at it (full size). */
using ShownFrameCallback = std::function<void(int sourceFrame, const cv::Mat &shown)>;

/*
 * Decodes stream, upscales (bicubic) to `size` and frame-holds to frameCount
 * source frames (see compareCodecs), calling onFrame for each. Returns the
 * number of frames decoded, or an error.
 */
std::string decodeShown(const EncodedStream &stream, int frameCount, cv::Size size,
			const ShownFrameCallback &onFrame, int *decoded = nullptr);

/* Encoder names `ffmpeg -encoders` lists (run once, then cached); empty if ffmpeg is missing. */
const std::vector<std::string> &availableEncoders();

/* The pure pieces of the comparison, exposed for unit tests. */
namespace codec {

/* full / divisor, rounded down to even (yuv420p), at least 2. */
int scaledDimension(int full, int divisor);

/* The source frames that are sent: 0, d, 2d, ... below frameCount. */
std::vector<int> sentFrames(int frameCount, int divisorFps);

/*
 * For each of frameCount source frames, the decoded frame shown: i / d,
 * clamped to the last decoded frame. Empty if nothing was decoded.
 */
std::vector<int> heldFrames(int frameCount, int divisorFps, int decodedCount);

/* bytes * 8 / seconds / 1000; 0 if seconds <= 0. */
double kbps(std::uint64_t bytes, double seconds);

/* An exact ffmpeg rate for fps / divisor, e.g. 30, 4 -> "15/2"; 29.97, 1 -> "2997/100". */
std::string frameRate(double fps, int divisor);

/* "h264" or "obu" (also the ffmpeg muxer/demuxer name); empty for an unknown encoder. */
std::string bitstreamFormat(const std::string &encoder);

/*
 * ffmpeg arguments (argv[0] = "ffmpeg") to encode raw bgr24 from stdin. For
 * a two-pass variant, pass is 1 (statistics to passLog, no output) or 2.
 */
std::vector<std::string> encodeArguments(const CodecVariant &variant, int width, int height,
					 double fps, double targetKbps, int sentCount,
					 const std::string &outPath, int pass = 0,
					 const std::string &passLog = {});

/* ffmpeg arguments to decode outPath to raw bgr24 on stdout, one frame out per frame in. */
std::vector<std::string> decodeArguments(const std::string &encoder, const std::string &inPath);

/* Running mean of FrameMetrics, field by field, NaN values skipped. */
class MetricsMean
{
public:
	void add(const common::FrameMetrics &m);
	common::FrameMetrics mean() const;
	int count() const { return frames_; }

private:
	static constexpr int kFields = 12;
	double sum_[kFields] = {};
	int n_[kFields] = {};
	int frames_ = 0;
};

} /* namespace codec */

} /* namespace facewire::tools */
