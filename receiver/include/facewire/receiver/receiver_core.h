/* SPDX-License-Identifier: MIT */
/* The receiver's stages without sockets or timers: session -> track + playout -> reconstruction -> sinks. */
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>

#include "facewire/common/histogram.h"
#include "facewire/common/log_rate_limiter.h"
#include "facewire/protocol/receiver_session.h"
#include "facewire/receiver/feature_track.h"
#include "facewire/receiver/frame_sink.h"
#include "facewire/receiver/playout.h"
#include "facewire/receiver/reconstructor.h"
#include "facewire/receiver/shape_model_store.h"

namespace facewire::receiver {

using CoreClock = std::chrono::steady_clock;

struct ReceiverCoreConfig {
	/* The session's rules and limits (challenge key, freshness, max pixels, ...). */
	protocol::ReceiverConfig session;
	/* Playout delay = lookahead N / fps + this network allowance. */
	double jitterMs = 25;
	bool exitAfterBye = false;
	std::string mesh = "builtin";
	std::string candidePath;
	/* Frames rendered per call at most: a backlog drains over several ticks and signals stay honoured. */
	std::size_t maxFramesPerTick = 16;
	/* ... and no more once a call has rendered this long (big pictures at high rates). */
	std::chrono::milliseconds maxRenderPerTick{ 100 };
	/* Wall clock (microseconds since the Unix epoch) at `start`: capture-to-display latency. */
	int64_t wallMicrosAtStart = 0;
};

/* What the daemon must do after a call: datagrams to send, each to one peer; whether it is done. */
struct CoreStep {
	std::vector<protocol::Outgoing> send;
	/* The verdict on the datagram given (onDatagram only). */
	protocol::DatagramVerdict verdict = protocol::DatagramVerdict::Malformed;
	/* The session ended with exitAfterBye: everything is flushed, the daemon may leave. */
	bool finished = false;
};

/*
 * Owns the sinks and every stage between the wire and them. Time comes in
 * from the caller, so the same object runs in the daemon, in tests and in
 * the fuzz target. Not thread-safe: one caller thread.
 */
class ReceiverCore
{
public:
	ReceiverCore(const ReceiverCoreConfig &config, std::vector<std::unique_ptr<FrameSink>> sinks,
		     CoreClock::time_point start);

	/* One datagram (opened already in the secure mode) from the link's peer `from`. */
	CoreStep onDatagram(protocol::PeerId from, std::span<const uint8_t> bytes, CoreClock::time_point now);
	/* A sealed datagram of `session` whose key has not come yet (its SESSION will bring it). */
	CoreStep onUnreadable(protocol::PeerId from, uint32_t session, std::size_t size, CoreClock::time_point now);
	/* Frames due, the session's timers. */
	CoreStep tick(CoreClock::time_point now);
	/* When tick() next has work; at most 100 ms ahead. */
	CoreClock::time_point nextWakeup(CoreClock::time_point now) const;

	/* Closes every sink (idempotent). */
	void close();
	/* Hands the counters to the sinks that show them (the http preview). */
	void publishStats();
	nlohmann::json statsJson() const;
	/* The periodic log line over the interval since the last one. */
	void logStatsLine(CoreClock::time_point now);

	/* Datagrams the secure layer refused before the session saw them. */
	void countOpenError() { ++openErrors_; }

	const protocol::ReceiverSession &session() const { return session_; }
	uint64_t framesRendered() const { return framesRendered_; }
	/* Refusals of this stage: textures whose header declares more than the limits. */
	uint64_t texturesRefused() const { return texturesRefused_; }

private:
	protocol::SessionTime sessionTime(CoreClock::time_point now) const
	{
		return std::chrono::duration_cast<protocol::SessionTime>(now - start_);
	}
	void handle(const protocol::ReceiverEvent &event, CoreClock::time_point now, CoreStep &step);
	double playoutDelaySeconds(double fps) const;
	void onSessionStarted(const protocol::SessionStarted &s, CoreClock::time_point now);
	bool textureWait(CoreClock::time_point now) const;
	void render(int64_t frame, CoreClock::time_point now);
	void renderDue(CoreClock::time_point now, CoreStep &step);
	void drain();
	void maybeCreateReconstructor(CoreClock::time_point now);
	void noteDrops(const protocol::ReceiverStats &before, CoreClock::time_point now);
	void pollSession(CoreClock::time_point now, CoreStep &step);
	double secondsSince(CoreClock::time_point now) const { return std::chrono::duration<double>(now - start_).count(); }

	ReceiverCoreConfig config_;
	CoreClock::time_point start_;
	/* The session's shape models (unless the config brings its own); on the heap, so a moved core keeps the session's pointer valid. */
	std::unique_ptr<ShapeModelStore> models_;
	protocol::ReceiverSession session_;
	std::vector<std::unique_ptr<FrameSink>> sinks_;
	cv::Size sinkSize_;
	double sinkFps_ = 0;
	bool sinksOpen_ = false;

	protocol::SessionParams params_;
	bool haveSession_ = false;
	CoreClock::time_point sessionStart_;
	float quantStep_ = 1.0f;
	FeatureTrack track_;
	Playout playout_;
	std::vector<uint8_t> texture_;
	/* The layer texture_ holds, and the one the reconstructor maps (-1: none). */
	int textureLayer_ = -1;
	int reconLayer_ = -1;
	uint64_t texturesMapped_ = 0;
	std::unique_ptr<Reconstructor> recon_;
	std::optional<common::FeatureVector> baseFv_;
	cv::Mat frame_;
	std::optional<int64_t> byeFrame_;
	/* Set by a BYE with exitAfterBye: the drain's deadline. */
	std::optional<CoreClock::time_point> drainUntil_;
	bool finished_ = false;
	CoreClock::time_point lastNow_;

	uint64_t framesRendered_ = 0, framesInterpolated_ = 0, framesHeld_ = 0, framesNoTexture_ = 0;
	/* Keyframes that came after their frame was played out (a sender held back by a thin link, or jitter). */
	uint64_t keyframesLate_ = 0;
	uint64_t sessions_ = 0, openErrors_ = 0, sinkErrors_ = 0, texturesRefused_ = 0;
	uint64_t reconstructed_ = 0;
	/* Frames up to the BYE's last that the drain's deadline left unshown. */
	uint64_t unshownAtBye_ = 0;
	common::Histogram renderMs_{ 0.05, 200.0 };

	std::optional<protocol::ClockReport> clock_;
	uint64_t framesUnmeasured_ = 0;
	common::Histogram latencyMs_{ 1.0, 10000.0 };
	common::Histogram latencyWindowMs_{ 1.0, 10000.0 };

	struct SessionTiming {
		uint32_t id = 0;
		double heardAt = -1, startedAt = -1, textureAt = -1, firstLayerAt = -1, firstFrameAt = -1;
	};
	std::deque<SessionTiming> timings_;

	protocol::TrafficCounters lastIn_, lastOut_;
	uint64_t lastRendered_ = 0, lastReconstructed_ = 0;
	CoreClock::time_point lastStatsAt_;
	common::LogRateLimiter dropLog_;
};

} /* namespace facewire::receiver */
