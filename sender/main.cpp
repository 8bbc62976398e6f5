/* SPDX-License-Identifier: MIT */
/* facewire-sender: command line and config file; the work is in sender_daemon.cpp. */
#include <CLI/CLI.hpp>
#include <opencv2/core/utility.hpp>

#include "facewire/common/log.h"
#include "facewire/sender/sender_daemon.h"

using namespace facewire;

int main(int argc, char **argv)
{
	sender::SenderDaemonConfig cfg;
	std::string thresholdMode = "px", logLevel = "info";

	CLI::App app{ "facewire-sender: reads frames, finds the face's landmarks, selects keyframes and "
		      "sends the base texture and keyframes to a facewire-receiver. Every option can also be "
		      "set in the --config file (TOML: key = value, the long option names)." };
	app.set_config("--config", "", "Read options from this TOML file");
	/* A misspelt key in a config file is an error, not silently ignored. */
	app.allow_config_extras(CLI::config_extras_mode::error);
	app.add_option("--input,-i", cfg.input, "Clip, image sequence or image (read at its own frame rate)")->required();
	app.add_option("--dest,-d", cfg.dest, "udp://host:port, udp://239.x.y.z:port (multicast) or tcp://host:port")->required();
	app.add_option("--frames,-n", cfg.maxFrames, "Stop after this many frames (0: all)")->check(CLI::NonNegativeNumber);
	app.add_option("--max-kbps", cfg.maxKbps, "Link rate including UDP/IP headers (0: unlimited)")
		->check(CLI::NonNegativeNumber)->capture_default_str();
	app.add_option("--redundancy", cfg.redundancy, "Keyframe records per datagram (new + previous)")
		->check(CLI::Range(1, 8))->capture_default_str();
	app.add_flag("!--fixed-redundancy", cfg.adaptiveRedundancy,
		     "Always send --redundancy records (default: 2 while receivers report under 2% loss)");
	app.add_option("--texture-bytes", cfg.textureBytes,
		       "Base texture budget in bytes (0: half of what --max-kbps carries in 3 s; none when unlimited)")
		->capture_default_str();
	app.add_option("--key-file", cfg.keyFile, "Pre-shared key (32 raw bytes or 64 hex digits, mode 0600): encrypted mode");
	app.add_option("--key-env", cfg.keyEnv, "Name of an environment variable holding the key in hex");
	app.add_option("--stats-json", cfg.statsJson, "Write counters here at exit");
	app.add_option("--stats-interval", cfg.statsIntervalSeconds, "Seconds between stats lines in the log (0: none)")
		->check(CLI::NonNegativeNumber)->capture_default_str();
	app.add_option("--lookahead,-N", cfg.stream.selector.lookahead, "Predictive frames N")->check(CLI::Range(1, 64))->capture_default_str();
	app.add_option("--threshold,-t", cfg.stream.selector.threshold, "Reversal threshold")->check(CLI::PositiveNumber)->capture_default_str();
	app.add_option("--threshold-mode", thresholdMode, "px or iod")->check(CLI::IsMember({ "px", "iod" }))->capture_default_str();
	app.add_option("--quant-step", cfg.stream.quantStep, "Coordinate step in pixels")->check(CLI::Range(1.0 / 64, 8.0))->capture_default_str();
	app.add_option("--texture-quality", cfg.stream.textureQuality, "JPEG quality of the base texture")->check(CLI::Range(1, 100))->capture_default_str();
	app.add_flag("!--no-smooth", cfg.stream.smooth, "Send the detector's raw landmarks");
	app.add_flag("--smooth-selection-only", cfg.stream.smoothSelectionOnly, "Smooth only what the selector sees");
	app.add_option("--model", cfg.stream.modelPath, "dlib 68-point shape predictor")->capture_default_str();
	app.add_option("--linger", cfg.lingerSeconds, "Seconds to answer repairs after the input ends, before BYE")
		->check(CLI::Range(0.0, 60.0))->capture_default_str();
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
	cfg.stream.selector.mode = thresholdMode == "px" ? common::ThresholdMode::Pixels : common::ThresholdMode::InterOcular;
	cv::setNumThreads(1);
	return sender::runSenderDaemon(cfg);
}
