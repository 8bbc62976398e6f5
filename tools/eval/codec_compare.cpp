/* SPDX-License-Identifier: MIT */
/* Conventional codecs at facewire's bit rate: ffmpeg child processes, hold, upscale, score. */
#include "codec_compare.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>

#include <fcntl.h>
#include <pthread.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/imgproc.hpp>

#include "facewire/common/log.h"

extern char **environ;

namespace facewire::tools {

using common::FrameMetrics;

namespace codec {

namespace {

/* Field table so that MetricsMean never depends on the struct's layout. */
constexpr double FrameMetrics::*kMetricFields[] = {
	&FrameMetrics::mse1, &FrameMetrics::mse4, &FrameMetrics::mse9,
	&FrameMetrics::dEnergy, &FrameMetrics::dCorrelation, &FrameMetrics::dContrast,
	&FrameMetrics::dHomogeneity, &FrameMetrics::psnrDb, &FrameMetrics::psnrYDb,
	&FrameMetrics::psnrFaceDb, &FrameMetrics::psnrFaceYDb, &FrameMetrics::ssim,
};
static_assert(std::size(kMetricFields) * sizeof(double) == sizeof(FrameMetrics),
	      "kMetricFields must list every FrameMetrics field");

/*
 * Rate-control buffer in seconds of the target rate: what a videoconference
 * sender tolerates (CALIBRATION.md's x264 line uses 16k at 8k).
 */
constexpr double kBufferSeconds = 2.0;
/* At least this many frames between keyframes: with it, one keyframe per clip. */
constexpr int kMinGop = 600;

std::string bits(double kbps)
{
	return std::to_string(std::max<long long>(1, std::llround(kbps * 1000.0)));
}

} /* namespace */

int scaledDimension(int full, int divisor)
{
	if (divisor < 1)
		divisor = 1;
	return std::max(2, (full / divisor) & ~1);
}

std::vector<int> sentFrames(int frameCount, int divisorFps)
{
	std::vector<int> out;
	const int d = std::max(1, divisorFps);
	for (int i = 0; i < frameCount; i += d)
		out.push_back(i);
	return out;
}

std::vector<int> heldFrames(int frameCount, int divisorFps, int decodedCount)
{
	std::vector<int> out;
	if (decodedCount <= 0)
		return out;
	const int d = std::max(1, divisorFps);
	out.reserve(std::max(0, frameCount));
	for (int i = 0; i < frameCount; ++i)
		out.push_back(std::min(i / d, decodedCount - 1));
	return out;
}

double kbps(std::uint64_t bytes, double seconds)
{
	if (!(seconds > 0.0))
		return 0.0;
	return static_cast<double>(bytes) * 8.0 / seconds / 1000.0;
}

std::string frameRate(double fps, int divisor)
{
	/* Millihertz resolution covers 29.97 and 23.976 exactly enough. */
	long long num = std::llround(fps * 1000.0);
	long long den = 1000LL * std::max(1, divisor);
	if (num <= 0)
		return "1";
	const long long g = std::gcd(num, den);
	num /= g;
	den /= g;
	return den == 1 ? std::to_string(num) : std::to_string(num) + "/" + std::to_string(den);
}

std::string bitstreamFormat(const std::string &encoder)
{
	if (encoder == "libx264")
		return "h264";
	if (encoder == "libsvtav1" || encoder == "libaom-av1")
		return "obu";
	return {};
}

std::vector<std::string> encodeArguments(const CodecVariant &variant, int width, int height,
					 double fps, double targetKbps, int sentCount,
					 const std::string &outPath, int pass, const std::string &passLog)
{
	const int w = scaledDimension(width, variant.divisorSize);
	const int h = scaledDimension(height, variant.divisorSize);
	const std::string rate = bits(targetKbps);
	const std::string buffer = bits(targetKbps * kBufferSeconds);
	const std::string gop = std::to_string(std::max(kMinGop, sentCount + 1));

	std::vector<std::string> a = {
		"ffmpeg", "-hide_banner", "-v", "error", "-y",
		"-f", "rawvideo", "-pix_fmt", "bgr24",
		"-s", std::to_string(width) + "x" + std::to_string(height),
		"-r", frameRate(fps, variant.divisorFps),
		"-i", "pipe:0", "-an",
	};
	if (w != width || h != height) {
		a.insert(a.end(), { "-vf", "scale=" + std::to_string(w) + ":" +
						   std::to_string(h) + ":flags=bicubic" });
	}
	a.insert(a.end(), { "-pix_fmt", "yuv420p" });

	if (variant.encoder == "libx264") {
		/* -qmax 51: without it x264 drives QP to ~69 and the picture falls apart. */
		a.insert(a.end(), { "-c:v", "libx264", "-preset", "veryfast", "-tune", "zerolatency",
				    "-b:v", rate, "-maxrate", rate, "-bufsize", buffer,
				    "-g", gop, "-qmax", "51",
				    "-bsf:v", "filter_units=remove_types=6" });
	} else if (variant.encoder == "libsvtav1") {
		/* Low-delay prediction, CBR: the real-time configuration. */
		a.insert(a.end(), { "-c:v", "libsvtav1", "-preset", "10", "-b:v", rate,
				    "-g", gop, "-svtav1-params", "pred-struct=1:rc=2" });
	} else if (variant.encoder == "libaom-av1" && variant.passes == 2) {
		/* Good-quality two-pass VBR: what an offline encoder reaches, the ceiling. */
		a.insert(a.end(), { "-c:v", "libaom-av1", "-usage", "good", "-cpu-used", "6",
				    "-b:v", rate, "-g", gop, "-pass", std::to_string(pass == 1 ? 1 : 2),
				    "-passlogfile", passLog });
		if (pass == 1) {
			a.insert(a.end(), { "-f", "null", "/dev/null" });
			return a;
		}
	} else if (variant.encoder == "libaom-av1") {
		a.insert(a.end(), { "-c:v", "libaom-av1", "-usage", "realtime", "-cpu-used", "8",
				    "-b:v", rate, "-maxrate", rate, "-minrate", rate,
				    "-bufsize", buffer, "-g", gop, "-lag-in-frames", "0" });
	} else {
		a.insert(a.end(), { "-c:v", variant.encoder, "-b:v", rate });
	}
	a.insert(a.end(), { "-f", bitstreamFormat(variant.encoder), outPath });
	return a;
}

std::vector<std::string> decodeArguments(const std::string &encoder, const std::string &inPath)
{
	return { "ffmpeg", "-hide_banner", "-nostdin", "-v", "error",
		 "-f", bitstreamFormat(encoder), "-i", inPath,
		 "-f", "rawvideo", "-pix_fmt", "bgr24", "-fps_mode", "passthrough", "pipe:1" };
}

void MetricsMean::add(const FrameMetrics &m)
{
	for (int i = 0; i < kFields; ++i) {
		const double v = m.*kMetricFields[i];
		if (std::isnan(v))
			continue;
		sum_[i] += v;
		++n_[i];
	}
	++frames_;
}

FrameMetrics MetricsMean::mean() const
{
	FrameMetrics m{};
	for (int i = 0; i < kFields; ++i)
		m.*kMetricFields[i] = n_[i] ? sum_[i] / n_[i]
					    : std::numeric_limits<double>::quiet_NaN();
	return m;
}

} /* namespace codec */

namespace {

/* A child ffmpeg with optional pipes to its stdin or from its stdout. */
struct Child {
	pid_t pid = -1;
	int stdinFd = -1; /* ours to write, when asked for */
	int stdoutFd = -1; /* ours to read, when asked for */
};

/* Returns 0 or a negative errno. stderr goes to logPath, unused ends to /dev/null. */
int spawn(const std::vector<std::string> &args, bool pipeIn, bool pipeOut,
	  const std::string &logPath, Child &child)
{
	int in[2] = { -1, -1 }, out[2] = { -1, -1 };
	const auto closeAll = [&] {
		for (int fd : { in[0], in[1], out[0], out[1] })
			if (fd >= 0)
				close(fd);
	};
	if (pipeIn && pipe2(in, O_CLOEXEC) < 0)
		return -errno;
	if (pipeOut && pipe2(out, O_CLOEXEC) < 0) {
		const int ret = -errno;
		closeAll();
		return ret;
	}

	posix_spawn_file_actions_t actions;
	posix_spawn_file_actions_init(&actions);
	if (pipeIn)
		posix_spawn_file_actions_adddup2(&actions, in[0], STDIN_FILENO);
	else
		posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
	if (pipeOut)
		posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
	else
		posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
	posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, logPath.c_str(),
					 O_WRONLY | O_CREAT | O_TRUNC, 0644);

	std::vector<char *> argv;
	for (const std::string &s : args)
		argv.push_back(const_cast<char *>(s.c_str()));
	argv.push_back(nullptr);

	const int err = posix_spawnp(&child.pid, argv[0], &actions, nullptr, argv.data(), environ);
	posix_spawn_file_actions_destroy(&actions);
	if (err != 0) {
		closeAll();
		return -err;
	}
	if (pipeIn) {
		close(in[0]);
		child.stdinFd = in[1];
	}
	if (pipeOut) {
		close(out[1]);
		child.stdoutFd = out[0];
	}
	return 0;
}

/* Exit status of the child, or a negative errno; -1000 - signal if killed. */
int waitChild(Child &child)
{
	int status = 0;
	pid_t r;
	do {
		r = waitpid(child.pid, &status, 0);
	} while (r < 0 && errno == EINTR);
	child.pid = -1;
	if (r < 0)
		return -errno;
	if (WIFEXITED(status))
		return WEXITSTATUS(status);
	return -1000 - (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

/*
 * Writes all of buf; returns 0 or a negative errno. SIGPIPE is blocked in
 * this thread around the write, so that an ffmpeg that died gives EPIPE here
 * instead of killing the whole tool; a SIGPIPE left pending is consumed.
 */
int writeAll(int fd, const std::uint8_t *buf, std::size_t len)
{
	sigset_t pipeSet, old;
	sigemptyset(&pipeSet);
	sigaddset(&pipeSet, SIGPIPE);
	pthread_sigmask(SIG_BLOCK, &pipeSet, &old);

	int ret = 0;
	while (len > 0) {
		const ssize_t n = write(fd, buf, len);
		if (n < 0) {
			if (errno == EINTR)
				continue;
			ret = -errno;
			break;
		}
		buf += n;
		len -= static_cast<std::size_t>(n);
	}

	if (ret == -EPIPE) {
		const timespec zero{ 0, 0 };
		sigtimedwait(&pipeSet, nullptr, &zero);
	}
	pthread_sigmask(SIG_SETMASK, &old, nullptr);
	return ret;
}

/* Reads exactly len bytes: 1 done, 0 clean end of stream, negative errno or -EPIPE if cut short. */
int readAll(int fd, std::uint8_t *buf, std::size_t len)
{
	std::size_t got = 0;
	while (got < len) {
		const ssize_t n = read(fd, buf + got, len - got);
		if (n < 0) {
			if (errno == EINTR)
				continue;
			return -errno;
		}
		if (n == 0)
			return got == 0 ? 0 : -EPIPE;
		got += static_cast<std::size_t>(n);
	}
	return 1;
}

/* The last lines of an ffmpeg log, to say why it failed. */
std::string logTail(const std::string &path)
{
	std::ifstream f(path);
	std::stringstream ss;
	ss << f.rdbuf();
	std::string s = ss.str();
	while (!s.empty() && (s.back() == '\n' || s.back() == '\r'))
		s.pop_back();
	constexpr std::size_t kTail = 400;
	if (s.size() > kTail)
		s = "..." + s.substr(s.size() - kTail);
	return s;
}

std::string describe(int ret, const std::string &what, const std::string &log)
{
	std::string msg = what;
	if (ret <= -1000)
		msg += ": killed by signal " + std::to_string(-1000 - ret);
	else if (ret < 0)
		msg += ": " + std::string(std::strerror(-ret));
	else if (ret > 0)
		msg += ": exit status " + std::to_string(ret);
	const std::string tail = logTail(log);
	if (!tail.empty())
		msg += " (" + tail + ")";
	return msg;
}

/* Pipes the sent frames into one ffmpeg run; 0 or the error. */
std::string encodeOnce(const std::vector<cv::Mat> &frames, const std::vector<int> &sent,
		       const std::vector<std::string> &args, const std::string &log)
{
	const int width = frames[0].cols, height = frames[0].rows;
	Child enc;
	int ret = spawn(args, true, false, log, enc);
	if (ret < 0)
		return describe(ret, "cannot start ffmpeg", log);
	int writeRet = 0;
	for (int i : sent) {
		const cv::Mat &f = frames[i];
		const std::size_t row = static_cast<std::size_t>(width) * 3;
		if (f.isContinuous())
			writeRet = writeAll(enc.stdinFd, f.data, row * height);
		else
			for (int y = 0; y < height && writeRet == 0; ++y)
				writeRet = writeAll(enc.stdinFd, f.ptr<std::uint8_t>(y), row);
		if (writeRet < 0)
			break;
	}
	close(enc.stdinFd);
	ret = waitChild(enc);
	if (ret != 0 || writeRet < 0)
		return describe(ret != 0 ? ret : writeRet, "encoder failed", log);
	return {};
}

CodecResult runVariant(const std::vector<cv::Mat> &frames, double fps, double targetKbps,
		       const std::vector<cv::Rect> &faceBoxes, const CodecVariant &variant,
		       const std::filesystem::path &dir)
{
	const int frameCount = static_cast<int>(frames.size());
	const EncodedStream s = encodeVariant(frames, fps, targetKbps, variant, dir.string());

	CodecResult r;
	r.encoder = variant.encoder;
	r.width = s.width;
	r.height = s.height;
	r.fps = s.fps;
	r.targetKbps = targetKbps;
	r.actualKbps = s.actualKbps;
	r.mean = codec::MetricsMean().mean();
	r.ok = false;
	if (!s.ok) {
		r.error = s.error;
		return r;
	}

	/* Score as frames arrive: nothing but one frame is kept. */
	codec::MetricsMean mean;
	int decoded = 0;
	const std::string err = decodeShown(s, frameCount, frames[0].size(), [&](int i, const cv::Mat &shown) {
		mean.add(common::compareFrames(frames[i], shown, faceBoxes[i]));
	}, &decoded);
	if (!err.empty()) {
		r.error = err;
		return r;
	}
	r.mean = mean.mean();
	r.ok = true;
	return r;
}

std::string streamStem(const CodecVariant &variant)
{
	return variant.encoder + "_s" + std::to_string(variant.divisorSize) + "_f" +
	       std::to_string(std::max(1, variant.divisorFps)) + (variant.passes == 2 ? "_2pass" : "");
}

} /* namespace */

EncodedStream encodeVariant(const std::vector<cv::Mat> &frames, double fps, double targetKbps,
			    const CodecVariant &variant, const std::string &workDir)
{
	const int width = frames[0].cols, height = frames[0].rows;
	const int frameCount = static_cast<int>(frames.size());
	const int d = std::max(1, variant.divisorFps);
	const std::filesystem::path dir(workDir);

	EncodedStream s;
	s.variant = variant;
	s.width = codec::scaledDimension(width, variant.divisorSize);
	s.height = codec::scaledDimension(height, variant.divisorSize);
	s.fps = fps / d;
	s.targetKbps = targetKbps;

	const std::string format = codec::bitstreamFormat(variant.encoder);
	if (format.empty()) {
		s.error = "unknown encoder " + variant.encoder;
		return s;
	}
	const auto &encoders = availableEncoders();
	if (std::find(encoders.begin(), encoders.end(), variant.encoder) == encoders.end()) {
		s.error = "encoder " + variant.encoder + " not available in this ffmpeg";
		return s;
	}
	if (variant.passes == 2 && variant.encoder != "libaom-av1") {
		s.error = "two passes only with libaom-av1";
		return s;
	}

	const std::string stem = streamStem(variant);
	s.path = (dir / (stem + "." + format)).string();
	const std::string encLog = (dir / (stem + ".enc.log")).string();
	const std::string passLog = (dir / (stem + ".pass")).string();

	const std::vector<int> sent = codec::sentFrames(frameCount, d);
	s.sentFrames = static_cast<int>(sent.size());
	if (variant.passes == 2) {
		const std::string err = encodeOnce(frames, sent,
			codec::encodeArguments(variant, width, height, fps, targetKbps, s.sentFrames, s.path, 1, passLog),
			encLog + ".1");
		if (!err.empty()) {
			s.error = "pass 1: " + err;
			return s;
		}
	}
	if (const std::string err = encodeOnce(frames, sent,
		    codec::encodeArguments(variant, width, height, fps, targetKbps, s.sentFrames, s.path,
					   variant.passes == 2 ? 2 : 0, passLog), encLog);
	    !err.empty()) {
		s.error = err;
		return s;
	}

	std::error_code ec;
	const std::uintmax_t bytes = std::filesystem::file_size(s.path, ec);
	if (ec) {
		s.error = "no bit stream at " + s.path + ": " + ec.message();
		return s;
	}
	s.actualKbps = codec::kbps(bytes, frameCount / fps);
	s.ok = true;
	return s;
}

std::string decodeShown(const EncodedStream &stream, int frameCount, cv::Size size,
			const ShownFrameCallback &onFrame, int *decodedOut)
{
	const int d = std::max(1, stream.variant.divisorFps);
	const std::string decLog = stream.path + ".dec.log";
	Child dec;
	int ret = spawn(codec::decodeArguments(stream.variant.encoder, stream.path), false, true, decLog, dec);
	if (ret < 0)
		return describe(ret, "cannot start ffmpeg decoder", decLog);

	cv::Mat small(stream.height, stream.width, CV_8UC3), full;
	int decoded = 0, next = 0;
	while (next < frameCount && readAll(dec.stdoutFd, small.data, small.total() * 3) == 1) {
		if (small.size() == size)
			full = small;
		else
			cv::resize(small, full, size, 0, 0, cv::INTER_CUBIC);
		/* Decoded frame k is shown for source frames k*d .. k*d + d - 1. */
		const int end = std::min(frameCount, (decoded + 1) * d);
		for (; next < end; ++next)
			onFrame(next, full);
		++decoded;
	}
	close(dec.stdoutFd);
	ret = waitChild(dec);
	if (decodedOut)
		*decodedOut = decoded;
	if (decoded == 0)
		return describe(ret, "decoder produced no frame", decLog);
	/* Past the last decoded frame, the last one stays on screen. */
	for (; next < frameCount; ++next)
		onFrame(next, full);
	if (decoded != stream.sentFrames)
		FW_LOG(Eval, warn, "{}: {} frames sent, {} decoded", stream.path, stream.sentFrames, decoded);
	return {};
}

const std::vector<std::string> &availableEncoders()
{
	static const std::vector<std::string> names = [] {
		std::vector<std::string> out;
		Child child;
		if (spawn({ "ffmpeg", "-hide_banner", "-nostdin", "-encoders" }, false, true,
			  "/dev/null", child) < 0)
			return out;
		std::string text;
		char buf[4096];
		ssize_t n;
		while ((n = read(child.stdoutFd, buf, sizeof(buf))) > 0 ||
		       (n < 0 && errno == EINTR))
			if (n > 0)
				text.append(buf, static_cast<std::size_t>(n));
		close(child.stdoutFd);
		waitChild(child);

		/* Lines look like " V....D libx264   libx264 H.264 ...": flags, then the name. */
		std::istringstream lines(text);
		std::string line;
		bool table = false;
		while (std::getline(lines, line)) {
			std::istringstream words(line);
			std::string flags, name;
			if (!(words >> flags))
				continue;
			if (flags == "------") {
				table = true;
				continue;
			}
			if (table && flags.size() == 6 && (words >> name))
				out.push_back(name);
		}
		return out;
	}();
	return names;
}

std::vector<CodecVariant> defaultCodecVariants()
{
	const auto &encoders = availableEncoders();
	const auto has = [&](const char *name) {
		return std::find(encoders.begin(), encoders.end(), name) != encoders.end();
	};
	const std::string av1 = has("libsvtav1") || !has("libaom-av1") ? "libsvtav1" : "libaom-av1";

	std::vector<CodecVariant> out;
	for (const std::string &encoder : { std::string("libx264"), av1 })
		for (int size : { 1, 2, 4 })
			for (int rate : { 1, 2, 4 })
				out.push_back({ encoder, size, rate });
	return out;
}

std::vector<CodecResult> compareCodecs(const std::vector<cv::Mat> &frames, double fps,
				       double targetKbps, const std::vector<cv::Rect> &faceBoxes,
				       const std::vector<CodecVariant> &variants,
				       const std::string &workDir)
{
	std::string error;
	if (frames.empty())
		error = "no frames";
	else if (!(fps > 0.0) || !(targetKbps > 0.0))
		error = "fps and target rate must be positive";
	else if (faceBoxes.size() != frames.size())
		error = "one face box per frame needed";
	else if (std::any_of(frames.begin(), frames.end(), [&](const cv::Mat &f) {
			 return f.type() != CV_8UC3 || f.size() != frames[0].size();
		 }))
		error = "frames must be BGR 8UC3 of one size";

	std::error_code ec;
	if (error.empty()) {
		std::filesystem::create_directories(workDir, ec);
		if (ec)
			error = "cannot create " + workDir + ": " + ec.message();
	}

	std::vector<CodecResult> results;
	for (const CodecVariant &v : variants) {
		if (!error.empty()) {
			CodecResult r{};
			r.encoder = v.encoder;
			r.targetKbps = targetKbps;
			r.mean = codec::MetricsMean().mean();
			r.ok = false;
			r.error = error;
			results.push_back(r);
			continue;
		}
		CodecResult r = runVariant(frames, fps, targetKbps, faceBoxes, v, workDir);
		if (r.ok)
			FW_LOG(Eval, info, "{} {}x{} @ {:.2f} fps: {:.2f} kbit/s (target {:.2f}), "
			       "PSNR-Y {:.2f} dB, SSIM-Y {:.3f}", r.encoder, r.width, r.height,
			       r.fps, r.actualKbps, r.targetKbps, r.mean.psnrYDb, r.mean.ssim);
		else
			FW_LOG(Eval, warn, "{} /{} size /{} fps: {}", v.encoder, v.divisorSize,
			       v.divisorFps, r.error);
		results.push_back(std::move(r));
	}
	return results;
}

} /* namespace facewire::tools */
