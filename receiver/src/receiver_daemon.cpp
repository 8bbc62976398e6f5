/* SPDX-License-Identifier: MIT */
/* The receiver daemon: a link, the secure layer, timers and signals around ReceiverCore's stages. */
#include "facewire/receiver/receiver_daemon.h"

#include <chrono>
#include <deque>
#include <fstream>
#include <optional>

#include <asio.hpp>
#include <nlohmann/json.hpp>

#include "facewire/common/atomic_file.h"
#include "facewire/common/log.h"
#include "facewire/common/log_rate_limiter.h"
#include "facewire/protocol/key_file.h"
#include "facewire/protocol/path_token.h"
#include "facewire/protocol/replay_window.h"
#include "facewire/protocol/secure_channel.h"
#include "facewire/protocol/transport/address.h"
#include "facewire/protocol/transport/link.h"
#include "facewire/receiver/receiver_core.h"
#include "facewire/receiver/sink_factory.h"

namespace facewire::receiver {

namespace {

using Clock = std::chrono::steady_clock;
namespace proto = facewire::protocol;
namespace transport = facewire::protocol::transport;
/* The preview's counters (and anything else that shows them) are fresh every second, whatever the log interval. */
constexpr auto kPublishInterval = std::chrono::seconds(1);

/* The daemon: a link, the secure layer, timers and signals around a ReceiverCore. */
class ReceiverDaemon
{
public:
	explicit ReceiverDaemon(const ReceiverDaemonConfig &config)
		: config_(config), tickTimer_(io_), statsTimer_(io_), publishTimer_(io_), signals_(io_, SIGINT, SIGTERM)
	{
	}

	int run();

private:
	int setUp();
	void onDatagram(transport::PeerId from, std::span<const uint8_t> bytes);
	void apply(const CoreStep &step);
	void tick();
	void scheduleTick();
	void scheduleStats();
	void writeStatsFile();
	void schedulePublish();
	void stop(int code);

	ReceiverDaemonConfig config_;
	asio::io_context io_;
	std::unique_ptr<transport::Link> link_;
	std::optional<proto::SecureChannel> secure_;
	proto::ReplayTracker replay_;
	std::unique_ptr<ReceiverCore> core_;

	asio::steady_timer tickTimer_;
	asio::steady_timer statsTimer_;
	common::LogRateLimiter statsErrorLog_;
	Clock::time_point startedAt_ = Clock::now();
	asio::steady_timer publishTimer_;
	asio::signal_set signals_;
	bool stopped_ = false;
	int exitCode_ = kReceiverExitOk;
	common::LogRateLimiter dropLog_;
};

int ReceiverDaemon::setUp()
{
	std::vector<std::unique_ptr<FrameSink>> sinks;
	for (const auto &spec : config_.sinks) {
		auto sink = createSink(spec);
		if (!sink) {
			FW_LOG(Sink, error, "--sink {}: {}", spec, sink.error());
			return kReceiverExitSink;
		}
		if (auto err = (*sink)->start(); !err.empty()) {
			FW_LOG(Sink, error, "--sink {}: {}", spec, err);
			return kReceiverExitSink;
		}
		sinks.push_back(std::move(*sink));
	}
	if (!config_.keyFile.empty() || !config_.keyEnv.empty()) {
		auto key = !config_.keyFile.empty() ? proto::loadKeyFile(config_.keyFile)
						    : proto::loadKeyFromEnv(config_.keyEnv.c_str());
		if (!key) {
			FW_LOG(Net, error, "key: {}", key.error());
			return kReceiverExitKey;
		}
		secure_.emplace(std::move(*key), proto::SecureRole::Receiver, proto::SecureChannel::randomEndpointId());
	}
	auto listen = transport::parseAddress(config_.listen);
	if (!listen) {
		FW_LOG(Net, error, "--listen {}: {}", config_.listen, listen.error().message);
		return kReceiverExitNetwork;
	}
	auto link = transport::openReceiverLink(io_, *listen);
	if (!link) {
		FW_LOG(Net, error, "--listen {}: {}", config_.listen, link.error().message);
		return kReceiverExitNetwork;
	}
	link_ = std::move(*link);
	link_->setReceiveHandler([this](transport::PeerId from, std::span<const uint8_t> bytes) { onDatagram(from, bytes); });

	const auto start = Clock::now();
	ReceiverCoreConfig cc;
	cc.session.returnPath = config_.returnPath;
	cc.session.ipHeaderSize = listen->isV6() ? transport::kUdpIpv6Overhead : transport::kUdpIpv4Overhead;
	cc.session.challengeKey = proto::randomTokenKey();
	/* In the secure mode "it opened" proves the key, not the time: a recording of an earlier run must prove it is fresh. */
	cc.session.requireFresh = secure_.has_value();
	if (secure_)
		cc.session.sealGrowth = proto::kSealGrowthReceiver;
	cc.session.maxPixels = config_.maxPixels;
	cc.wallMicrosAtStart = std::chrono::duration_cast<std::chrono::microseconds>(
		std::chrono::system_clock::now().time_since_epoch()).count();
	cc.session.wallClockAtZero = cc.wallMicrosAtStart;
	cc.session.maxClockSkew = std::chrono::milliseconds(static_cast<int64_t>(config_.maxClockSkewSeconds * 1000));
	cc.jitterMs = config_.jitterMs;
	cc.exitAfterBye = config_.exitAfterBye;
	cc.mesh = config_.mesh;
	cc.candidePath = config_.candidePath;
	core_ = std::make_unique<ReceiverCore>(cc, std::move(sinks), start);
	FW_LOG(Net, info, "listening on {} ({}), {} sink(s)", listen->toString(), secure_ ? "encrypted" : "plain",
	       config_.sinks.size());
	return kReceiverExitOk;
}

/* Each datagram goes to the one peer the session named; nothing is ever broadcast to every source. */
void ReceiverDaemon::apply(const CoreStep &step)
{
	if (config_.returnPath)
		for (const auto &o : step.send) {
			if (!o.to)
				continue;
			const transport::PeerId to{ static_cast<uint32_t>(*o.to) };
			if (secure_) {
				if (auto sealed = secure_->seal(o.bytes))
					link_->send(*sealed, to);
			} else {
				link_->send(o.bytes, to);
			}
		}
	if (step.finished)
		stop(kReceiverExitOk);
}

void ReceiverDaemon::onDatagram(transport::PeerId from, std::span<const uint8_t> bytes)
{
	if (stopped_)
		return;
	CoreStep step;
	if (secure_) {
		auto opened = secure_->open(bytes, replay_);
		if (!opened && opened.error() == proto::DecodeError::NoSessionKey && bytes.size() >= 7) {
			/* Authentic or not, it names a session whose SESSION we lack: ask its source, within the 3x budget. */
			const uint32_t session = (uint32_t{ bytes[3] } << 24) | (uint32_t{ bytes[4] } << 16) |
						 (uint32_t{ bytes[5] } << 8) | bytes[6];
			apply(core_->onUnreadable(from.value, session, bytes.size(), Clock::now()));
			scheduleTick();
			return;
		}
		if (!opened) {
			core_->countOpenError();
			uint64_t held = 0;
			if (dropLog_.allow(Clock::now(), held))
				FW_LOG(Net, warn, "dropped a {}-byte datagram: {}{}", bytes.size(), proto::toString(opened.error()),
				       held ? fmt::format(" ({} more dropped since the last such line)", held) : "");
			return;
		}
		step = core_->onDatagram(from.value, *opened, Clock::now());
	} else {
		step = core_->onDatagram(from.value, bytes, Clock::now());
	}
	/*
	 * A TCP connection that sent a datagram the live session took is no
	 * idle squatter. Not a newcomer's: a replayed recording would earn a
	 * slot (a restarted sender is taken over well within the probation).
	 */
	if (step.verdict == proto::DatagramVerdict::Accepted)
		link_->confirmPeer(from);
	apply(step);
	scheduleTick();
}

void ReceiverDaemon::tick()
{
	if (stopped_)
		return;
	apply(core_->tick(Clock::now()));
	scheduleTick();
}

void ReceiverDaemon::scheduleTick()
{
	if (stopped_)
		return;
	tickTimer_.expires_at(core_->nextWakeup(Clock::now()));
	tickTimer_.async_wait([this](const std::error_code &ec) {
		if (!ec)
			tick();
	});
}

void ReceiverDaemon::writeStatsFile()
{
	if (config_.statsJson.empty())
		return;
	nlohmann::json j = core_->statsJson();
	/* When it was written, on the daemon's own clock: snapshots of a long call are compared by it. */
	j["elapsed_s"] = std::chrono::duration<double>(Clock::now() - startedAt_).count();
	if (!common::writeFileAtomically(config_.statsJson, j.dump(2) + "\n")) {
		uint64_t held = 0;
		if (statsErrorLog_.allow(Clock::now(), held))
			FW_LOG(Net, warn, "--stats-json {}: cannot write it", config_.statsJson);
	}
}

void ReceiverDaemon::scheduleStats()
{
	if (config_.statsIntervalSeconds <= 0)
		return;
	statsTimer_.expires_after(std::chrono::milliseconds(static_cast<int64_t>(config_.statsIntervalSeconds * 1000)));
	statsTimer_.async_wait([this](const std::error_code &ec) {
		if (ec || stopped_)
			return;
		core_->logStatsLine(Clock::now());
		/* The file too, for whoever watches a long call (it is also written at the end). */
		writeStatsFile();
		scheduleStats();
	});
}

void ReceiverDaemon::schedulePublish()
{
	publishTimer_.expires_after(kPublishInterval);
	publishTimer_.async_wait([this](const std::error_code &ec) {
		if (ec || stopped_)
			return;
		core_->publishStats();
		schedulePublish();
	});
}

void ReceiverDaemon::stop(int code)
{
	if (stopped_)
		return;
	stopped_ = true;
	exitCode_ = code;
	core_->close();
	tickTimer_.cancel();
	statsTimer_.cancel();
	publishTimer_.cancel();
	signals_.cancel();
	link_->close();
}

int ReceiverDaemon::run()
{
	if (int rc = setUp(); rc != kReceiverExitOk)
		return rc;
	signals_.async_wait([this](const std::error_code &ec, int) {
		if (!ec)
			stop(kReceiverExitOk);
	});
	core_->publishStats();
	scheduleTick();
	scheduleStats();
	schedulePublish();
	io_.run();
	writeStatsFile();
	return exitCode_;
}

} /* namespace */

int runReceiverDaemon(const ReceiverDaemonConfig &config)
{
	ReceiverDaemon daemon(config);
	return daemon.run();
}

} /* namespace facewire::receiver */
