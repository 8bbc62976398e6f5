/* SPDX-License-Identifier: MIT */
/* The receiver daemon: link -> session -> feature track + playout -> reconstruction -> sinks. */
#include "facewire/receiver/receiver_daemon.h"

#include <chrono>
#include <fstream>
#include <optional>

#include <asio.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "facewire/common/log.h"
#include "facewire/common/quantization.h"
#include "facewire/protocol/key_file.h"
#include "facewire/protocol/receiver_session.h"
#include "facewire/protocol/replay_window.h"
#include "facewire/protocol/secure_channel.h"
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
	void render(int64_t frame);
	void maybeCreateReconstructor();
	void stop(int code);
	nlohmann::json statsJson() const;
	void scheduleStats();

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
	std::vector<double> renderMs_;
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
	if (secure_) {
		auto opened = secure_->open(bytes, replay_);
		if (!opened) {
			++openErrors_;
			return;
		}
		events = session_->onDatagram(*opened, now());
	} else {
		events = session_->onDatagram(bytes, now());
	}
	for (const auto &e : events)
		handle(e);
	auto polled = session_->poll(now());
	for (const auto &e : polled.events)
		handle(e);
	sendAll(polled.send);
	scheduleTick();
}

void ReceiverDaemon::handle(const proto::ReceiverEvent &event)
{
	if (const auto *s = std::get_if<proto::SessionStarted>(&event)) {
		params_ = s->params;
		haveSession_ = true;
		sessionStart_ = Clock::now();
		++sessions_;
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
	if (base.empty() || base.cols != params_.width || base.rows != params_.height) {
		FW_LOG(Proto, warn, "base texture does not decode to {}x{}", params_.width, params_.height);
		return;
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
		renderMs_.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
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
	const bool waitForTexture = !recon_ && haveSession_ && Clock::now() - sessionStart_ < kTextureWait;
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
	if (auto due = playout_.nextDue())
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
	auto traffic = [](const proto::TrafficCounters &c) {
		static const char *names[] = { "malformed", "session", "base_texture", "keyframe", "bye", "nack", "heartbeat", "request" };
		nlohmann::json j;
		for (uint8_t t = 0; t <= proto::kMaxMessageType; ++t)
			if (c.byType[t].datagrams)
				j[names[t]] = { { "datagrams", c.byType[t].datagrams }, { "bytes", c.byType[t].bytes },
						{ "wire_bytes", c.byType[t].wireBytes } };
		const auto total = c.total();
		j["total"] = { { "datagrams", total.datagrams }, { "bytes", total.bytes }, { "wire_bytes", total.wireBytes } };
		return j;
	};
	nlohmann::json j;
	j["sessions"] = sessions_;
	j["received"] = traffic(s.received);
	j["sent"] = traffic(s.sent);
	j["malformed"] = s.malformedTotal;
	j["duplicates"] = s.duplicates;
	j["reordered"] = s.reordered;
	j["keyframes"] = { { "received", s.keyframesReceived }, { "repaired", s.keyframesRecovered },
			   { "lost", s.keyframesLost } };
	j["frames"] = { { "rendered", framesRendered_ }, { "interpolated", framesInterpolated_ },
			{ "held", framesHeld_ }, { "without_texture", framesNoTexture_ } };
	j["texture_ms"] = s.textureTime ? nlohmann::json(static_cast<double>(s.textureTime->count()) / 1000.0)
					: nlohmann::json(nullptr);
	j["nacks_sent"] = s.nacksSent;
	j["requests_sent"] = s.requestsSent;
	j["secure_open_errors"] = openErrors_;
	j["sink_errors"] = sinkErrors_;
	j["jitter_buffer_depth"] = session_->heldDatagrams();
	if (!renderMs_.empty()) {
		auto v = renderMs_;
		std::sort(v.begin(), v.end());
		j["reconstruct_ms"] = { { "p50", v[v.size() / 2] }, { "p90", v[v.size() * 9 / 10] } };
	}
	return j;
}

void ReceiverDaemon::scheduleStats()
{
	if (config_.statsIntervalSeconds <= 0)
		return;
	statsTimer_.expires_after(std::chrono::milliseconds(static_cast<int64_t>(config_.statsIntervalSeconds * 1000)));
	statsTimer_.async_wait([this](const std::error_code &ec) {
		if (ec || stopped_)
			return;
		const auto j = statsJson();
		FW_LOG(Net, info, "stats: in {} B ({} datagrams), keyframes {} (repaired {}, lost {}), frames {} "
				   "(held {}, no texture {}), malformed {}",
		       j["received"]["total"]["wire_bytes"].get<uint64_t>(), j["received"]["total"]["datagrams"].get<uint64_t>(),
		       j["keyframes"]["received"].get<uint64_t>(), j["keyframes"]["repaired"].get<uint64_t>(),
		       j["keyframes"]["lost"].get<uint64_t>(), framesRendered_, framesHeld_, framesNoTexture_,
		       j["malformed"].get<uint64_t>());
		const std::string text = j.dump();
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
