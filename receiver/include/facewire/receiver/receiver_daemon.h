/* SPDX-License-Identifier: MIT */
/* facewire-receiver's work: listen, reassemble, reconstruct, play out to sinks; one io_context thread. */
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace facewire::receiver {

struct ReceiverDaemonConfig {
	std::string listen;
	std::vector<std::string> sinks;
	bool exitAfterBye = false;
	std::string keyFile;
	std::string keyEnv;
	std::string statsJson;
	/* Playout delay = lookahead N / fps + this network allowance. */
	double jitterMs = 25;
	/* Multicast receivers may have no way back to the sender. */
	bool returnPath = true;
	std::string mesh = "builtin";
	std::string candidePath;
	/* A stats line in the log this often; 0 = never. */
	double statsIntervalSeconds = 10;
	/* A SESSION of more pixels than this is refused (the frame and the warp maps scale with it). */
	uint64_t maxPixels = 3840ull * 2160;
	/* Secure mode without a return path: a newcomer's clock report must be within this of ours. */
	double maxClockSkewSeconds = 30;
};

inline constexpr int kReceiverExitOk = 0;
inline constexpr int kReceiverExitFailed = 1;
inline constexpr int kReceiverExitUsage = 2;
inline constexpr int kReceiverExitSink = 3;
inline constexpr int kReceiverExitNetwork = 4;
inline constexpr int kReceiverExitKey = 5;

/* Runs until SIGINT/SIGTERM, or the session's BYE with exitAfterBye; returns the exit code. */
int runReceiverDaemon(const ReceiverDaemonConfig &config);

} /* namespace facewire::receiver */
