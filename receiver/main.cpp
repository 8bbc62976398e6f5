/* SPDX-License-Identifier: MIT */
/* facewire-receiver: command line and config file; the work is in receiver_daemon.cpp. */
#include <CLI/CLI.hpp>

#include "facewire/common/finite_range.h"
#include <opencv2/core/utility.hpp>

#include "facewire/common/log.h"
#include "facewire/receiver/receiver_daemon.h"

using namespace facewire;

int main(int argc, char **argv)
{
	receiver::ReceiverDaemonConfig cfg;
	std::string logLevel = "info";

	CLI::App app{ "facewire-receiver: listens for a facewire-sender, reconstructs every frame from the base "
		      "texture and the keyframes, and hands the frames to sinks at the source frame rate. Every "
		      "option can also be set in the --config file (TOML: key = value, the long option names)." };
	app.set_config("--config", "", "Read options from this TOML file");
	/* A misspelt key in a config file is an error, not silently ignored. */
	app.allow_config_extras(CLI::config_extras_mode::error);
	app.add_option("--listen,-l", cfg.listen, "udp://host:port, udp://239.x.y.z:port (multicast) or tcp://host:port")->required();
	app.add_option("--sink,-s", cfg.sinks,
		       "y4m:PATH, y4m:- (stdout), video:PATH, png:DIR, http://127.0.0.1:PORT, v4l2:/dev/videoN (repeatable)");
	app.add_flag("--exit-after-bye", cfg.exitAfterBye, "Flush and exit 0 when the session ends");
	app.add_option("--key-file", cfg.keyFile, "Pre-shared key (32 raw bytes or 64 hex digits, mode 0600): encrypted mode");
	app.add_option("--key-env", cfg.keyEnv, "Name of an environment variable holding the key in hex");
	app.add_option("--stats-json", cfg.statsJson, "Write counters here at exit");
	app.add_option("--jitter-ms", cfg.jitterMs, "Playout delay beyond the lookahead, for network jitter")
		->check(common::finiteRange(0.0, 5000.0))->capture_default_str();
	app.add_flag("!--no-return-path", cfg.returnPath, "Never send to the sender (multicast without a way back)");
	app.add_option("--mesh", cfg.mesh, "builtin or candide3")->check(CLI::IsMember({ "builtin", "candide3" }))->capture_default_str();
	app.add_option("--candide", cfg.candidePath, "CANDIDE-3 .wfm file (with --mesh candide3)");
	app.add_option("--stats-interval", cfg.statsIntervalSeconds, "Seconds between stats lines (0: none)")
		->check(common::finiteNonNegative())->capture_default_str();
	app.add_option("--max-pixels", cfg.maxPixels, "Refuse a session of more pixels than this (width x height)")
		->check(CLI::Range(uint64_t{ 1 }, uint64_t{ 65535 } * 65535))->capture_default_str();
	app.add_option("--max-clock-skew", cfg.maxClockSkewSeconds,
		       "Secure mode without a return path: seconds a new sender's clock may differ from ours")
		->check(common::finiteRange(0.1, 86400.0))->capture_default_str();
	app.add_option("--log-level", logLevel, "trace, debug, info, warn, error, off")->capture_default_str();
	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		return app.exit(e) == 0 ? 0 : receiver::kReceiverExitUsage;
	}
	if (!common::setLogLevel(logLevel.c_str())) {
		fmt::print(stderr, "facewire-receiver: unknown log level '{}'\n", logLevel);
		return receiver::kReceiverExitUsage;
	}
	if (cfg.mesh == "candide3" && cfg.candidePath.empty()) {
		fmt::print(stderr, "facewire-receiver: --mesh candide3 needs --candide PATH\n");
		return receiver::kReceiverExitUsage;
	}
	cv::setNumThreads(1);
	return receiver::runReceiverDaemon(cfg);
}
