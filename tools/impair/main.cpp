/* SPDX-License-Identifier: MIT */
/* facewire-impair: a userspace UDP relay that drops, duplicates, reorders, delays and corrupts datagrams. */
#include <cstdio>
#include <string>

#include <asio/io_context.hpp>
#include <asio/signal_set.hpp>
#include <CLI/CLI.hpp>

#include "facewire/common/log.h"
#include "facewire/protocol/transport/impair_relay.h"

using namespace facewire::protocol::transport;

namespace {

/* Exit codes: 0 clean stop, 1 runtime failure (bind, stats file), 2 usage. */
constexpr int kExitRuntime = 1;
constexpr int kExitUsage = 2;

std::string directionJson(const RelayDirectionStats &s)
{
	return "{\"in\": " + std::to_string(s.in) + ", \"out\": " + std::to_string(s.out) +
	       ", \"dropped\": " + std::to_string(s.dropped) + ", \"duplicated\": " + std::to_string(s.duplicated) +
	       ", \"reordered\": " + std::to_string(s.reordered) + ", \"corrupted\": " + std::to_string(s.corrupted) +
	       ", \"overflow\": " + std::to_string(s.overflow) + ", \"send_errors\": " + std::to_string(s.sendErrors) + "}";
}

void logDirection(const char *name, const RelayDirectionStats &s)
{
	FW_LOG(Net, info, "{}: in {} out {} dropped {} duplicated {} reordered {} corrupted {} overflow {} send errors {}",
	       name, s.in, s.out, s.dropped, s.duplicated, s.reordered, s.corrupted, s.overflow, s.sendErrors);
}

} /* namespace */

int main(int argc, char **argv)
{
	CLI::App app{ "facewire-impair: relays UDP datagrams between --listen and --forward, both ways, "
		      "impairing each one by a decision that depends only on --seed and its index per direction." };
	std::string listenText;
	std::string forwardText;
	ImpairmentConfig config;
	double delayMs = 0.0;
	double jitterMs = 0.0;
	double reorderHoldMs = 30.0;
	std::size_t maxQueued = ImpairRelay::kDefaultMaxQueued;
	std::string statsJson;
	std::string logLevel = "info";

	app.add_option("--listen", listenText, "where senders send, e.g. udp://127.0.0.1:6000")->required();
	app.add_option("--forward", forwardText, "where to relay to, e.g. udp://127.0.0.1:5000; "
			"replies go back to the latest --listen source")->required();
	app.add_option("--loss", config.loss, "probability a datagram is dropped")->check(CLI::Range(0.0, 1.0));
	app.add_option("--duplicate", config.duplicate, "probability a datagram is sent twice")->check(CLI::Range(0.0, 1.0));
	app.add_option("--reorder", config.reorder, "probability a datagram is held back by --reorder-hold-ms")
		->check(CLI::Range(0.0, 1.0));
	app.add_option("--reorder-hold-ms", reorderHoldMs, "extra delay of a reordered datagram")
		->check(CLI::Range(0.0, 10000.0))->capture_default_str();
	app.add_option("--delay-ms", delayMs, "fixed one-way delay")->check(CLI::Range(0.0, 10000.0));
	app.add_option("--jitter-ms", jitterMs, "uniform +-jitter on the delay (can reorder, as netem)")
		->check(CLI::Range(0.0, 10000.0));
	app.add_option("--corrupt", config.corrupt, "probability 1-3 bits of a datagram are flipped")
		->check(CLI::Range(0.0, 1.0));
	app.add_option("--seed", config.seed, "seed of every decision")->capture_default_str();
	app.add_option("--max-queued", maxQueued, "datagrams held for later; beyond, dropped and counted")
		->check(CLI::Range(std::size_t(1), std::size_t(1) << 20))->capture_default_str();
	app.add_option("--stats-json", statsJson, "write the per-direction counters here at exit");
	app.add_option("--log-level", logLevel, "trace, debug, info, warn, error, off")->capture_default_str();
	app.footer("Exit codes: 0 stopped by SIGINT/SIGTERM, 1 runtime error (bind, stats file), 2 bad usage.");

	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		const int rc = app.exit(e);
		return rc == 0 ? 0 : kExitUsage;
	}
	if (!facewire::common::setLogLevel(logLevel.c_str())) {
		std::fprintf(stderr, "facewire-impair: bad --log-level '%s'\n", logLevel.c_str());
		return kExitUsage;
	}
	config.delay = std::chrono::microseconds(static_cast<int64_t>(delayMs * 1000.0));
	config.jitter = std::chrono::microseconds(static_cast<int64_t>(jitterMs * 1000.0));
	config.reorderHold = std::chrono::microseconds(static_cast<int64_t>(reorderHoldMs * 1000.0));

	const auto listen = parseAddress(listenText);
	if (!listen) {
		FW_LOG(Net, error, "--listen: {}", listen.error().message);
		return kExitUsage;
	}
	const auto forward = parseAddress(forwardText);
	if (!forward) {
		FW_LOG(Net, error, "--forward: {}", forward.error().message);
		return kExitUsage;
	}

	asio::io_context io;
	auto relay = ImpairRelay::open(io, *listen, *forward, config, maxQueued);
	if (!relay) {
		FW_LOG(Net, error, "{} ({})", relay.error().message, toString(relay.error().code));
		return relay.error().code == TransportErrc::BadAddress ? kExitUsage : kExitRuntime;
	}

	asio::signal_set signals(io, SIGINT, SIGTERM);
	signals.async_wait([&](const std::error_code &ec, int signal) {
		if (ec)
			return;
		FW_LOG(Net, info, "signal {}: stopping", signal);
		(*relay)->stop();
		io.stop();
	});

	FW_LOG(Net, info, "relaying {} <-> {} (loss {} duplicate {} reorder {} corrupt {} delay {} ms jitter {} ms seed {})",
	       listen->toString(), forward->toString(), config.loss, config.duplicate, config.reorder, config.corrupt,
	       delayMs, jitterMs, config.seed);
	io.run();

	const RelayStats &stats = (*relay)->stats();
	logDirection("forward", stats.forward);
	logDirection("backward", stats.backward);
	if (!statsJson.empty()) {
		std::FILE *file = std::fopen(statsJson.c_str(), "w");
		if (!file) {
			FW_LOG(Net, error, "cannot write --stats-json {}", statsJson);
			return kExitRuntime;
		}
		const std::string json = "{\"forward\": " + directionJson(stats.forward) +
					 ", \"backward\": " + directionJson(stats.backward) +
					 ", \"foreign\": " + std::to_string(stats.foreign) +
					 ", \"oversize\": " + std::to_string(stats.oversize) + ", \"seed\": " +
					 std::to_string(config.seed) + "}\n";
		std::fputs(json.c_str(), file);
		std::fclose(file);
	}
	return 0;
}
