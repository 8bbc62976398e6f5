/* SPDX-License-Identifier: MIT */
/* facewire-sender: command line and config file; the work is in sender_daemon.cpp. */
#include <CLI/CLI.hpp>

#include "facewire/common/finite_range.h"
#include <opencv2/core/utility.hpp>

#include <cstdio>
#include <regex>

#include "facewire/common/log.h"
#include "facewire/common/pixel_format_conversion.h"
#include "facewire/sender/device_discovery.h"
#include "facewire/sender/sender_daemon.h"

using namespace facewire;

int main(int argc, char **argv)
{
	sender::SenderDaemonConfig cfg;
	std::string thresholdMode = "px", logLevel = "info", cameraSize, cameraFormat;
	std::string selectorName = "paper", maxError, operatingPoint = "auto";
	std::string textureFormat = "auto";
	double cameraFps = 0;
	bool listDevices = false;

	CLI::App app{ "facewire-sender: reads frames, finds the face's landmarks, selects keyframes and "
		      "sends the base texture and keyframes to a facewire-receiver. Every option can also be "
		      "set in the --config file (TOML: key = value, the long option names)." };
	app.set_config("--config", "", "Read options from this TOML file");
	/* A misspelt key in a config file is an error, not silently ignored. */
	app.allow_config_extras(CLI::config_extras_mode::error);
	app.add_option("--input,-i", cfg.input,
		       "Clip, image sequence or image (read at its own frame rate), or a camera: v4l2:/dev/videoN, "
		       "libcamera: (the first) or libcamera:ID");
	app.add_option("--dest,-d", cfg.dest, "udp://host:port, udp://239.x.y.z:port (multicast) or tcp://host:port");
	app.add_flag("--list-devices", listDevices, "List the V4L2 and libcamera cameras with their modes, and exit");
	app.add_option("--camera-size", cameraSize, "Camera mode to ask for, WIDTHxHEIGHT (default 640x480; the closest is taken)");
	app.add_option("--camera-fps", cameraFps, "Camera frame rate to ask for (default 30; the closest is taken)")
		->check(common::finiteRange(1.0, 240.0));
	app.add_option("--camera-format", cameraFormat, "Camera pixel format: yuyv, nv12 or mjpeg (default: the camera's best)")
		->check(CLI::IsMember({ "yuyv", "nv12", "mjpeg" }));
	app.add_option("--frames,-n", cfg.maxFrames, "Stop after this many frames (0: all)")->check(CLI::NonNegativeNumber);
	app.add_option("--max-kbps", cfg.maxKbps, "Link rate including UDP/IP headers (0: unlimited)")
		->check(common::finiteNonNegative())->capture_default_str();
	app.add_option("--redundancy", cfg.redundancy, "The most keyframe records per datagram (the new one and those before it)")
		->check(CLI::Range(1, 8))->capture_default_str();
	app.add_option("--max-delay-ms", cfg.maxDelayMs,
		       "Hold a keyframe up to this long to share a datagram with the next: fewer datagrams, fewer header bytes "
		       "(wire v2 tells receivers; with --wire-version 1 they need --jitter-ms raised by as much). "
		       "Default: from --max-kbps, 500 below 8 kbit/s, 250 below 12, else 0")
		->check(CLI::Range(0, 1000));
	app.add_flag("--lookahead-hold", cfg.lookaheadHold,
		     "Let a keyframe decided early wait as long as one a whole lookahead after the keyframe before it "
		     "would, to share a datagram (no latency added, but only the receivers' jitter margin left; "
		     "docs/protocol.md 6d)");
	app.add_option("--wire-version", cfg.wireVersion,
		       "Wire format: 2 (short headers, no CRC on UDP; the default) or 1 (for receivers built before v2; "
		       "what --key speaks)")
		->check(CLI::Range(1, 2));
	app.add_flag("--shape-model", cfg.shapeModel,
		     "Wire v2: learn a shape model of the speaker, send it once, then keyframes as its codes "
		     "(receivers that hold it say so; docs/protocol.md 11.10)");
	app.add_flag("!--fixed-redundancy", cfg.adaptiveRedundancy,
		     "Always send --redundancy records (default: 2 while receivers report under 2% loss)");
	app.add_option("--texture-repeat", cfg.textureRepeatSeconds,
		       "Send the whole texture again this many seconds after a pass, for late joiners without a return path "
		       "(0: never; a multicast group's share is texture bytes * 8 / this)")
		->check(CLI::Validator(
			[](std::string &v) {
				/* A pass right after a pass would be a flood of our own making: 0 (never) or at least a second. */
				if (!common::finiteRange(0.0, 3600.0)(v).empty())
					return std::string("must be 0 (never) or 1 to 3600 seconds");
				const double s = std::stod(v);
				return s == 0 || s >= 1 ? std::string() : "must be 0 (never) or 1 to 3600 seconds";
			},
			"0 or 1..3600"))
		->capture_default_str();
	app.add_option("--texture-bytes", cfg.textureBytes,
		       "Base texture budget in bytes (0: half of what --max-kbps carries in 3 s; none when unlimited)")
		->capture_default_str();
	app.add_option("--key-file", cfg.keyFile, "Pre-shared key (32 raw bytes or 64 hex digits, mode 0600): encrypted mode");
	app.add_option("--key-env", cfg.keyEnv, "Name of an environment variable holding the key in hex");
	app.add_option("--stats-json", cfg.statsJson, "Write counters here at exit");
	app.add_option("--stats-interval", cfg.statsIntervalSeconds, "Seconds between stats lines in the log (0: none)")
		->check(common::finiteNonNegative())->capture_default_str();
	app.add_option("--operating-point", operatingPoint,
		       "Keyframe stream: paper (the paper's selector, N 5, 1 px steps), thin (error-bounded, N 7, 14 px, "
		       "1.5 px steps, 1 px slack: about 0.6 of the bits) or auto (thin below 12 kbit/s of --max-kbps). "
		       "-N, --selector, --max-error, --quant-step and --coord-tolerance given by hand win")
		->check(CLI::IsMember({ "auto", "paper", "thin" }))
		->capture_default_str();
	app.add_option("--lookahead,-N", cfg.stream.selector.lookahead, "Predictive frames N")->check(CLI::Range(1, 64))->capture_default_str();
	app.add_option("--threshold,-t", cfg.stream.selector.threshold, "Reversal threshold")->check(common::finiteRange(1e-9, 1e9))->capture_default_str();
	app.add_option("--selector", selectorName,
		       "Keyframe selector: paper (Fig. 3 reversals), even (every N-th frame) or error-bounded "
		       "(the receiver's interpolation kept within --max-error; N is its longest gap)")
		->check(CLI::IsMember({ "paper", "even", "error-bounded" }))->capture_default_str();
	app.add_option("--max-error", maxError, "error-bounded: the bound on every point, e.g. 6px or 5%iod (default 6px)");
	app.add_option("--threshold-mode", thresholdMode, "px or iod")->check(CLI::IsMember({ "px", "iod" }))->capture_default_str();
	app.add_option("--point-prediction", cfg.stream.pointPrediction,
		       "Wire v2: predict each point's residual from its parent in the face's prediction tree (tree) "
		       "or from the point numbered before it (chain, v1's)")
		->transform(CLI::CheckedTransformer(sender::pointPredictionNames(), CLI::ignore_case));
	app.add_option("--quant-step", cfg.stream.quantStep, "Coordinate step in pixels")->check(common::finiteRange(1.0 / 64, 8.0))->capture_default_str();
	app.add_option("--coord-tolerance", cfg.stream.coordTolerance,
		       "Send a coordinate up to this far (px) from where it was measured when that makes its record cheaper (0: the nearest step)")
		->check(common::finiteRange(0.0, 8.0))->capture_default_str();
	app.add_option("--texture-quality", cfg.stream.textureQuality, "Best quality of the base texture (every format), 1-100")->check(CLI::Range(1, 100))->capture_default_str();
	app.add_option("--texture-format", textureFormat,
		       "Base texture: avif, webp, jpeg, or auto (AVIF within a budget: --max-kbps or --texture-bytes; "
		       "JPEG without one)")
		->check(CLI::IsMember({ "auto", "avif", "webp", "jpeg" }))
		->capture_default_str();
	app.add_flag("!--no-progressive-texture", cfg.progressiveTexture,
		     "With a budget, send the texture as one layer instead of a coarse one first (v2)");
	app.add_option("--texture-crop", cfg.textureCrop,
		       "Texture covers the face box grown by this much of its size on each side (v2; default: 0.5 with a "
		       "budget, the whole frame without)")
		->check(CLI::Range(0.0, 100.0));
	app.add_flag("--no-texture-crop", cfg.textureCropOff, "The texture always covers the whole frame");
	app.add_flag("!--no-smooth", cfg.stream.smooth, "Send the detector's raw landmarks");
	app.add_flag("--smooth-selection-only", cfg.stream.smoothSelectionOnly, "Smooth only what the selector sees");
	app.add_option("--model", cfg.stream.modelPath, "dlib 68-point shape predictor")->capture_default_str();
	app.add_option("--linger", cfg.lingerSeconds, "Seconds to answer repairs after the input ends (and the texture's first pass is out), before BYE")
		->check(common::finiteRange(0.0, 60.0))->capture_default_str();
	app.add_flag("!--no-realtime", cfg.realtime, "Read a clip as fast as analysis goes, not at its frame rate");
	app.add_option("--log-level", logLevel, "trace, debug, info, warn, error, off")->capture_default_str();
	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		return app.exit(e) == 0 ? 0 : sender::kSenderExitUsage;
	}
	if (!common::setLogLevel(logLevel.c_str())) {
		fmt::print(stderr, "facewire-sender: unknown log level '{}'\n", logLevel);
		return sender::kSenderExitUsage;
	}
	if (listDevices) {
		auto cameras = sender::listV4l2Cameras();
		auto more = sender::listLibcameraCameras();
		cameras.insert(cameras.end(), more.begin(), more.end());
		std::fputs(sender::formatCameraList(cameras).c_str(), stdout);
		return 0;
	}
	if (cfg.input.empty() || cfg.dest.empty()) {
		fmt::print(stderr, "facewire-sender: --input and --dest are required (or --list-devices)\nRun with --help for more information.\n");
		return sender::kSenderExitUsage;
	}
	if (!cameraSize.empty()) {
		std::smatch m;
		if (!std::regex_match(cameraSize, m, std::regex("([0-9]{2,5})x([0-9]{2,5})"))) {
			fmt::print(stderr, "facewire-sender: --camera-size {}: expected WIDTHxHEIGHT, e.g. 640x480\n", cameraSize);
			return sender::kSenderExitUsage;
		}
		cfg.camera.size = cv::Size(std::stoi(m[1]), std::stoi(m[2]));
	}
	if (cameraFps > 0)
		cfg.camera.fps = cameraFps;
	if (cameraFormat == "yuyv")
		cfg.camera.pixelFormat = common::kFourccYuyv;
	else if (cameraFormat == "nv12")
		cfg.camera.pixelFormat = common::kFourccNv12;
	else if (cameraFormat == "mjpeg")
		cfg.camera.pixelFormat = common::kFourccMjpeg;
	/* The operating point fills in what was not given, on the command line or in --config. */
	const auto point = sender::operatingPointFromFlag(operatingPoint, cfg.maxKbps);
	if (!point) {
		fmt::print(stderr, "facewire-sender: {}\n", point.error());
		return sender::kSenderExitUsage;
	}
	sender::GivenFlags given;
	given.lookahead = app.count("--lookahead") > 0;
	given.selector = app.count("--selector") > 0;
	given.maxError = app.count("--max-error") > 0;
	given.quantStep = app.count("--quant-step") > 0;
	given.coordTolerance = app.count("--coord-tolerance") > 0;
	sender::fillFromOperatingPoint(*point, given, cfg.stream, selectorName, maxError);
	cfg.operatingPoint = *point;
	cfg.stream.selector.mode = thresholdMode == "px" ? common::ThresholdMode::Pixels : common::ThresholdMode::InterOcular;
	/* After --quant-step: the error-bounded selector models the stream's rounding. */
	auto selector = sender::selectorFromFlags(cfg.stream, selectorName, maxError);
	if (!selector) {
		fmt::print(stderr, "facewire-sender: {}\n", selector.error());
		return sender::kSenderExitUsage;
	}
	cfg.stream.selector = *selector;
	/* Checked by IsMember above. */
	cfg.textureFormat = sender::parseTextureFormat(textureFormat).value_or(sender::TextureFormat::Auto);
	cv::setNumThreads(1);
	return sender::runSenderDaemon(cfg);
}
