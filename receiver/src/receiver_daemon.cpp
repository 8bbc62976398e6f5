/* SPDX-License-Identifier: MIT */
/* The receiver daemon: link -> session -> feature track + playout -> reconstruction -> sinks. */
#include "facewire/receiver/receiver_daemon.h"

#include <chrono>
#include <deque>
#include <fstream>
#include <optional>

#include <asio.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/histogram.h"
#include "facewire/common/log.h"
#include "facewire/common/log_rate_limiter.h"
#include "facewire/common/quantization.h"
#include "facewire/protocol/key_file.h"
#include "facewire/protocol/receiver_session.h"
#include "facewire/protocol/replay_window.h"
#include "facewire/protocol/secure_channel.h"
#include "facewire/protocol/traffic_report.h"
#include "facewire/protocol/transport/address.h"
#include "facewire/protocol/transport/link.h"
#include "facewire/receiver/feature_track.h"
#include "facewire/receiver/playout.h"
#include "facewire/receiver/reconstructor.h"
#include "facewire/receiver/sink_factory.h"

namespace facewire::receiver {

namespace {

using Clock = std::chrono::steady_clock;
/* Longest playout waits for the base texture before it shows grey frames. */
constexpr auto kTextureWait = std::chrono::seconds(10);
/* Sessions whose start-up times the stats keep (a restart loop must not grow them). */
constexpr std::size_t kSessionHistory = 16;
namespace proto = facewire::protocol;
namespace transport = facewire::protocol::transport;

class ReceiverDaemon
{
public:
	explicit ReceiverDaemon(const ReceiverDaemonConfig &config)
		: config_(config), playout_(PlayoutConfig{}), tickTimer_(io_), statsTimer_(io_),
		  signals_(io_, SIGINT, SIGTERM)
	{
	}

	int run();

private:
	proto::SessionTime now() const
	{
		return std::chrono::duration_cast<proto::SessionTime>(Clock::now() - start_);
	}

	int setUp();
	void onDatagram(std::span<const uint8_t> bytes);
	void handle(const proto::ReceiverEvent &event);
	void sendAll(const std::vector<proto::Outgoing> &out);
	void tick();
	void scheduleTick();
	/* Playout holds until the base texture is in, for up to kTextureWait. */
	bool textureWait() const { return !recon_ && haveSession_ && Clock::now() - sessionStart_ < kTextureWait; }
	void render(int64_t frame);
	void maybeCreateReconstructor();
	void stop(int code);
	nlohmann::json statsJson() const;
	void scheduleStats();
	void logStatsLine();
	void noteDrops(const proto::ReceiverStats &before);
	double secondsSinceStart() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

	ReceiverDaemonConfig config_;
	asio::io_context io_;
	Clock::time_point start_ = Clock::now();
	std::unique_ptr<transport::Link> link_;
	std::optional<proto::ReceiverSession> session_;
	std::optional<proto::SecureChannel> secure_;
	proto::ReplayTracker replay_;
	std::vector<std::unique_ptr<FrameSink>> sinks_;
	std::vector<std::string> sinkSpecs_;
	cv::Size sinkSize_;

	proto::SessionParams params_;
	bool haveSession_ = false;
	Clock::time_point sessionStart_;
	float quantStep_ = 1.0f;
	FeatureTrack track_;
	Playout playout_;
	std::vector<uint8_t> texture_;
	std::unique_ptr<Reconstructor> recon_;
	std::optional<common::FeatureVector> baseFv_;
	cv::Mat frame_;
	std::optional<int64_t> byeFrame_;

	asio::steady_timer tickTimer_;
	asio::steady_timer statsTimer_;
	asio::signal_set signals_;
	bool stopped_ = false;
	int exitCode_ = kReceiverExitOk;

	/* Counters of this stage; the session and link keep their own. */
	uint64_t framesRendered_ = 0, framesInterpolated_ = 0, framesHeld_ = 0, framesNoTexture_ = 0;
	uint64_t sessions_ = 0, openErrors_ = 0, sinkErrors_ = 0;
	common::Histogram renderMs_{ 0.05, 200.0 };

	/*
	 * Capture-to-display latency: the sender's clock reports say when a
	 * frame was captured on its wall clock; frame k was captured
	 * (k - frame) / fps after that. Rendering it is the display time.
	 */
	std::optional<proto::ClockReport> clock_;
	uint64_t framesUnmeasured_ = 0;
	common::Histogram latencyMs_{ 1.0, 10000.0 };
	common::Histogram latencyWindowMs_{ 1.0, 10000.0 };

	/* Start-up of each session: when it was heard, its SESSION, texture and first reconstructed frame. */
	struct SessionTiming {
		uint32_t id = 0;
		double heardAt = -1, startedAt = -1, textureAt = -1, firstFrameAt = -1;
	};
	std::deque<SessionTiming> timings_;

	/* For the periodic line: the previous snapshot. */
	proto::TrafficCounters lastIn_, lastOut_;
	uint64_t lastRendered_ = 0, lastReconstructed_ = 0;
	uint64_t reconstructed_ = 0;
	Clock::time_point lastStatsAt_ = Clock::now();
	common::LogRateLimiter dropLog_;
};

int ReceiverDaemon::setUp()
{
	for (const auto &spec : config_.sinks) {
		auto sink = createSink(spec);
		if (!sink) {
			FW_LOG(Sink, error, "--sink {}: {}", spec, sink.error());
			return kReceiverExitSink;
		}
		sinks_.push_back(std::move(*sink));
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
	link_->setReceiveHandler([this](transport::PeerId, std::span<const uint8_t> bytes) { onDatagram(bytes); });

	proto::ReceiverConfig rc;
	rc.returnPath = config_.returnPath;
	rc.ipHeaderSize = listen->isV6() ? transport::kUdpIpv6Overhead : transport::kUdpIpv4Overhead;
	session_.emplace(rc);
	FW_LOG(Net, info, "listening on {} ({}), {} sink(s)", listen->toString(), secure_ ? "encrypted" : "plain",
	       sinks_.size());
	return kReceiverExitOk;
}

void ReceiverDaemon::sendAll(const std::vector<proto::Outgoing> &out)
{
	if (!config_.returnPath)
		return;
	for (const auto &o : out) {
		if (secure_) {
			if (auto sealed = secure_->seal(o.bytes))
				link_->send(*sealed);
		} else {
			link_->send(o.bytes);
		}
	}
}

void ReceiverDaemon::onDatagram(std::span<const uint8_t> bytes)
{
	if (stopped_)
		return;
	std::vector<proto::ReceiverEvent> events;
	const proto::ReceiverStats before = session_->stats();
	if (secure_) {
		auto opened = secure_->open(bytes, replay_);
		if (!opened) {
			++openErrors_;
			uint64_t held = 0;
			if (dropLog_.allow(Clock::now(), held))
				FW_LOG(Net, warn, "dropped a {}-byte datagram: {}{}", bytes.size(), proto::toString(opened.error()),
				       held ? fmt::format(" ({} more dropped since the last such line)", held) : "");
			return;
		}
		events = session_->onDatagram(*opened, now());
	} else {
		events = session_->onDatagram(bytes, now());
	}
	noteDrops(before);
	for (const auto &e : events)
		handle(e);
	auto polled = session_->poll(now());
	for (const auto &e : polled.events)
		handle(e);
	sendAll(polled.send);
	scheduleTick();
}

/* What the session refused of the last datagram, logged at a rate limit (it is counted anyway). */
void ReceiverDaemon::noteDrops(const proto::ReceiverStats &before)
{
	const proto::ReceiverStats &s = session_->stats();
	const char *why = nullptr;
	std::string detail;
	if (s.malformedTotal != before.malformedTotal) {
		why = "malformed";
		for (int e = 0; e < 16; ++e)
			if (s.malformed[e] != before.malformed[e])
				detail = proto::toString(static_cast<proto::DecodeError>(e));
	} else if (s.staleSession != before.staleSession) {
		why = "of an ended session";
	} else if (s.otherSession != before.otherSession) {
		why = "of another session (the current one is live)";
	} else if (s.tooFar != before.tooFar) {
		why = "implausible sequence jump";
	} else if (s.unexpected != before.unexpected) {
		why = "a message type receivers do not take";
	} else if (s.textureErrors != before.textureErrors) {
		why = "inconsistent with the session";
	}
	if (!why)
		return;
	uint64_t held = 0;
	if (dropLog_.allow(Clock::now(), held))
		FW_LOG(Proto, warn, "dropped a datagram: {}{}{}", why, detail.empty() ? "" : " (" + detail + ")",
		       held ? fmt::format("; {} more dropped since the last such line", held) : "");
}

void ReceiverDaemon::handle(const proto::ReceiverEvent &event)
{
	if (const auto *s = std::get_if<proto::SessionStarted>(&event)) {
		params_ = s->params;
		haveSession_ = true;
		sessionStart_ = Clock::now();
		++sessions_;
		clock_.reset();
		SessionTiming timing;
		timing.id = s->sessionId;
		timing.heardAt = std::chrono::duration<double>(session_->trackingSince()).count();
		timing.startedAt = secondsSinceStart();
		timings_.push_back(timing);
		if (timings_.size() > kSessionHistory)
			timings_.pop_front();
		quantStep_ = static_cast<float>(params_.quantStep) / 1024.0f;
		const double fps = params_.frameRateDen ? static_cast<double>(params_.frameRateNum) / params_.frameRateDen : 30.0;
		PlayoutConfig pc;
		pc.fps = fps > 0 ? fps : 30.0;
		pc.delay = std::chrono::microseconds(static_cast<int64_t>((params_.lookahead / pc.fps + config_.jitterMs / 1000.0) * 1e6));
		playout_ = Playout(pc);
		track_ = FeatureTrack();
		texture_.clear();
		recon_.reset();
		baseFv_.reset();
		byeFrame_.reset();
		const cv::Size size(params_.width, params_.height);
		frame_ = cv::Mat(size, CV_8UC3, cv::Scalar(128, 128, 128));
		if (size != sinkSize_) {
			for (auto &sink : sinks_) {
				sink->close();
				if (auto err = sink->open(size, pc.fps); !err.empty())
					FW_LOG(Sink, error, "{}: {}", sink->describe(), err);
			}
			sinkSize_ = size;
		}
		FW_LOG(Proto, info, "session {:08x}: {}x{} at {:.3f} fps, N = {}, playout delay {} ms", s->sessionId,
		       params_.width, params_.height, pc.fps, params_.lookahead, pc.delay.count() / 1000);
	} else if (const auto *t = std::get_if<proto::TextureComplete>(&event)) {
		texture_ = t->bytes;
		if (!timings_.empty())
			timings_.back().textureAt = secondsSinceStart();
		FW_LOG(Proto, info, "base texture complete: {} bytes after {} ms", texture_.size(), t->elapsed.count() / 1000);
		maybeCreateReconstructor();
	} else if (const auto *k = std::get_if<proto::KeyframesReceived>(&event)) {
		const auto arrival = Clock::now();
		for (const auto &r : k->records) {
			common::FeatureVector fv;
			if (!common::dequantise(r.coords, quantStep_, fv))
				continue;
			/* The base frame's points map the texture, whenever they arrive (a late joiner gets them again). */
			if (r.frame == params_.baseFrame)
				baseFv_ = fv;
			/* Frames already played out cannot change; a late keyframe for them is only counted. */
			if (playout_.nextFrame() >= 0 && static_cast<int64_t>(r.frame) < playout_.nextFrame())
				continue;
			track_.addKeyframe(r.frame, fv);
			playout_.onKeyframe(r.frame, arrival);
		}
		maybeCreateReconstructor();
	} else if (const auto *c = std::get_if<proto::ClockReport>(&event)) {
		if (!clock_)
			FW_LOG(Proto, debug, "sender clock: frame {} at {} us", c->frame, c->wallMicros);
		clock_ = *c;
	} else if (const auto *b = std::get_if<proto::SessionEnded>(&event)) {
		byeFrame_ = b->bye.lastFrame;
		FW_LOG(Proto, info, "BYE: last frame {}", b->bye.lastFrame);
		if (config_.exitAfterBye) {
			/* Flush: everything up to the last frame now, then leave. */
			if (playout_.nextFrame() >= 0)
				for (int64_t f : playout_.due(Clock::now() + std::chrono::hours(1), *byeFrame_))
					render(f);
			stop(kReceiverExitOk);
		}
	}
}

void ReceiverDaemon::maybeCreateReconstructor()
{
	if (recon_ || texture_.empty() || !haveSession_)
		return;
	if (!baseFv_)
		return;
	const common::FeatureVector baseFv = *baseFv_;
	cv::Mat base = cv::imdecode(texture_, cv::IMREAD_COLOR);
	/* A thin link's texture may be smaller, at the frame's aspect ratio (docs/protocol.md): scale it up. */
	const bool sameAspect = !base.empty() && base.cols <= params_.width && base.rows <= params_.height &&
				std::abs(static_cast<double>(base.cols) * params_.height -
					 static_cast<double>(base.rows) * params_.width) <=
					0.02 * static_cast<double>(params_.width) * params_.height;
	if (!sameAspect) {
		FW_LOG(Proto, warn, "base texture does not decode to {}x{} or a smaller picture of its shape",
		       params_.width, params_.height);
		return;
	}
	if (base.cols != params_.width || base.rows != params_.height) {
		cv::Mat full;
		cv::resize(base, full, cv::Size(params_.width, params_.height), 0, 0, cv::INTER_CUBIC);
		base = full;
	}
	ReconstructorConfig rc;
	rc.mesh = config_.mesh == "candide3" ? MeshKind::Candide3 : MeshKind::Builtin;
	rc.candidePath = config_.candidePath;
	auto r = Reconstructor::create(rc, base, baseFv);
	if (!r) {
		FW_LOG(Proto, error, "reconstruction: {}", r.error());
		return;
	}
	recon_ = std::move(*r);
	frame_ = base.clone();
	scheduleTick();
}

void ReceiverDaemon::render(int64_t frame)
{
	common::FeatureVector fv;
	const TrackStatus st = track_.featuresAt(frame, fv);
	if (recon_ && st != TrackStatus::Before) {
		const auto t0 = Clock::now();
		recon_->render(fv, frame_);
		renderMs_.add(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
		++reconstructed_;
		if (!timings_.empty() && timings_.back().firstFrameAt < 0)
			timings_.back().firstFrameAt = secondsSinceStart();
		if (st == TrackStatus::Interpolated)
			++framesInterpolated_;
		else if (st == TrackStatus::Held)
			++framesHeld_;
	} else {
		/* No texture yet: the frame is still shown (grey, or the last one) and counted. */
		++framesNoTexture_;
	}
	/* Sinks see one increasing count across sessions: a new sender starts at frame 0 again. */
	for (auto &sink : sinks_)
		if (!sink->write(frame_, static_cast<int64_t>(framesRendered_)))
			++sinkErrors_;
	++framesRendered_;
	/* Displayed now: the sinks have it. */
	if (clock_ && playout_.fps() > 0) {
		const double captured = static_cast<double>(clock_->wallMicros) +
					(static_cast<double>(frame) - clock_->frame) * 1e6 / playout_.fps();
		const double nowUs = static_cast<double>(std::chrono::duration_cast<std::chrono::microseconds>(
			std::chrono::system_clock::now().time_since_epoch()).count());
		latencyMs_.add((nowUs - captured) / 1000.0);
		latencyWindowMs_.add((nowUs - captured) / 1000.0);
	} else {
		++framesUnmeasured_;
	}
	session_->setRenderedFrame(static_cast<uint32_t>(frame));
	track_.dropBefore(frame);
}

void ReceiverDaemon::tick()
{
	if (stopped_)
		return;
	/*
	 * Until the base texture is in there is nothing to show: playout waits
	 * (the frames come out late, in order, once it arrives) for up to
	 * kTextureWait, and only then shows them grey, counted.
	 */
	const bool waitForTexture = textureWait();
	/*
	 * Nothing past the newest keyframe: the playout delay covers the
	 * lookahead, so a frame past it waits only when keyframes were lost for
	 * good (then it comes out late, interpolated across the gap, once the
	 * next one arrives) or the sender stopped (then nothing is invented).
	 */
	const int64_t horizon = track_.empty() ? -1 : track_.lastFrame();
	for (int64_t f : waitForTexture ? std::vector<int64_t>{} : playout_.due(Clock::now(), horizon)) {
		if (byeFrame_ && f > *byeFrame_)
			break;
		render(f);
	}
	auto polled = session_->poll(now());
	for (const auto &e : polled.events)
		handle(e);
	sendAll(polled.send);
	scheduleTick();
}

void ReceiverDaemon::scheduleTick()
{
	if (stopped_)
		return;
	Clock::time_point wake = Clock::now() + std::chrono::milliseconds(100);
	/*
	 * A frame that is due but cannot go out yet (no texture, or past the
	 * newest keyframe) waits for a datagram, which schedules a tick itself:
	 * waking for it now would only spin.
	 */
	const int64_t horizon = track_.empty() ? -1 : track_.lastFrame();
	const bool blocked = textureWait() || playout_.nextFrame() < 0 || playout_.nextFrame() > horizon;
	if (auto due = playout_.nextDue(); due && !blocked)
		wake = std::min(wake, *due);
	const proto::SessionTime sw = session_->nextWakeup();
	if (sw != proto::kNever)
		wake = std::min(wake, start_ + sw);
	tickTimer_.expires_at(wake);
	tickTimer_.async_wait([this](const std::error_code &ec) {
		if (!ec)
			tick();
	});
}

nlohmann::json ReceiverDaemon::statsJson() const
{
	const auto &s = session_->stats();
	nlohmann::json j;
	j["sessions"] = sessions_;
	j["fps"] = haveSession_ ? nlohmann::json(playout_.fps()) : nlohmann::json(nullptr);
	j["received"] = proto::trafficJson(s.received);
	j["sent"] = proto::trafficJson(s.sent);
	j["malformed"] = s.malformedTotal;
	j["duplicates"] = s.duplicates;
	j["reordered"] = s.reordered;
	j["stale_session"] = s.staleSession;
	j["other_session"] = s.otherSession;
	j["keyframes"] = { { "received", s.keyframesReceived }, { "repaired", s.keyframesRecovered },
			   { "lost", s.keyframesLost } };
	j["frames"] = { { "rendered", framesRendered_ }, { "reconstructed", reconstructed_ },
			{ "interpolated", framesInterpolated_ }, { "held", framesHeld_ },
			{ "without_texture", framesNoTexture_ } };
	j["texture_ms"] = s.textureTime ? nlohmann::json(static_cast<double>(s.textureTime->count()) / 1000.0)
					: nlohmann::json(nullptr);
	j["nacks_sent"] = s.nacksSent;
	j["requests_sent"] = s.requestsSent;
	j["secure_open_errors"] = openErrors_;
	j["sink_errors"] = sinkErrors_;
	j["jitter_buffer_depth"] = session_->heldDatagrams();
	if (renderMs_.count())
		j["reconstruct_ms"] = { { "p50", renderMs_.percentile(0.5) }, { "p90", renderMs_.percentile(0.9) },
					{ "max", renderMs_.max() } };
	/* Capture at the sender to display here; needs the sender's clock report and synchronised clocks. */
	nlohmann::json lat = { { "frames", latencyMs_.count() }, { "frames_unmeasured", framesUnmeasured_ } };
	if (latencyMs_.count())
		for (auto [name, p] : { std::pair{ "p50", 0.5 }, { "p90", 0.9 }, { "p99", 0.99 } })
			lat[name] = latencyMs_.percentile(p);
	if (latencyMs_.count()) {
		lat["max"] = latencyMs_.max();
		lat["mean"] = latencyMs_.mean();
	}
	if (haveSession_) {
		const double fps = playout_.fps();
		lat["playout_delay_ms"] = (params_.lookahead / fps + config_.jitterMs / 1000.0) * 1000.0;
		lat["lookahead_ms"] = params_.lookahead / fps * 1000.0;
	}
	j["latency_ms"] = lat;
	nlohmann::json timings = nlohmann::json::array();
	for (const SessionTiming &t : timings_) {
		auto at = [](double v) { return v < 0 ? nlohmann::json(nullptr) : nlohmann::json(v); };
		timings.push_back({ { "session_id", fmt::format("{:08x}", t.id) }, { "heard_s", at(t.heardAt) },
				    { "started_s", at(t.startedAt) }, { "texture_s", at(t.textureAt) },
				    { "first_frame_s", at(t.firstFrameAt) } });
	}
	j["session_timings"] = timings;
	return j;
}

void ReceiverDaemon::logStatsLine()
{
	const auto &s = session_->stats();
	const auto t = Clock::now();
	const double secs = std::chrono::duration<double>(t - lastStatsAt_).count();
	const double fps = secs > 0 ? static_cast<double>(framesRendered_ - lastRendered_) / secs : 0.0;
	const double reconFps = secs > 0 ? static_cast<double>(reconstructed_ - lastReconstructed_) / secs : 0.0;
	const std::string latency = latencyWindowMs_.count()
		? fmt::format("latency p50 {:.0f} ms, p90 {:.0f} ms", latencyWindowMs_.percentile(0.5),
			      latencyWindowMs_.percentile(0.9))
		: std::string("latency unmeasured");
	FW_LOG(Net, info, "stats: in {}; out {}; keyframes {} (repaired {}, lost {}); frames {:.1f}/s, "
			   "reconstructed {:.1f}/s (held {}, no texture {}); jitter buffer {}; {}; malformed {}",
	       proto::formatTrafficRates(s.received, lastIn_, secs), proto::formatTrafficRates(s.sent, lastOut_, secs),
	       s.keyframesReceived, s.keyframesRecovered, s.keyframesLost, fps, reconFps, framesHeld_,
	       framesNoTexture_, session_->heldDatagrams(), latency, s.malformedTotal + openErrors_);
	lastIn_ = s.received;
	lastOut_ = s.sent;
	lastRendered_ = framesRendered_;
	lastReconstructed_ = reconstructed_;
	lastStatsAt_ = t;
	latencyWindowMs_.clear();
}

void ReceiverDaemon::scheduleStats()
{
	if (config_.statsIntervalSeconds <= 0)
		return;
	statsTimer_.expires_after(std::chrono::milliseconds(static_cast<int64_t>(config_.statsIntervalSeconds * 1000)));
	statsTimer_.async_wait([this](const std::error_code &ec) {
		if (ec || stopped_)
			return;
		logStatsLine();
		const std::string text = statsJson().dump();
		for (auto &sink : sinks_)
			sink->updateStats(text);
		scheduleStats();
	});
}

void ReceiverDaemon::stop(int code)
{
	if (stopped_)
		return;
	stopped_ = true;
	exitCode_ = code;
	for (auto &sink : sinks_)
		sink->close();
	tickTimer_.cancel();
	statsTimer_.cancel();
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
	scheduleTick();
	scheduleStats();
	io_.run();
	if (!config_.statsJson.empty())
		std::ofstream(config_.statsJson) << statsJson().dump(2) << "\n";
	return exitCode_;
}

} /* namespace */

int runReceiverDaemon(const ReceiverDaemonConfig &config)
{
	ReceiverDaemon daemon(config);
	return daemon.run();
}

} /* namespace facewire::receiver */
