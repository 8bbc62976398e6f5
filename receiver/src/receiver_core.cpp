/* SPDX-License-Identifier: MIT */
/* ReceiverCore: session events into the feature track and playout, frames into the sinks, counters. */
#include "facewire/receiver/receiver_core.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/image_codec.h"
#include "facewire/common/image_header.h"
#include "facewire/common/log.h"
#include "facewire/common/quantization.h"
#include "facewire/protocol/traffic_report.h"

namespace facewire::receiver {

namespace {

namespace proto = facewire::protocol;

/* Longest playout waits for the base texture before it shows grey frames. */
constexpr auto kTextureWait = std::chrono::seconds(10);
/* Sessions whose start-up times the stats keep (a restart loop must not grow them). */
constexpr std::size_t kSessionHistory = 16;
/* The longest sleep between ticks: stats and signals need the loop now and then. */
constexpr auto kMaxSleep = std::chrono::milliseconds(100);
/*
 * Draining up to the BYE's last frame takes at most this. What is left is
 * at most the playout's backlog (10 s of frames; usually the last
 * lookahead, milliseconds of work); it goes out tick by tick, within each
 * tick's budget, so signals and the stats are served meanwhile.
 */
constexpr auto kMaxDrain = std::chrono::seconds(20);

} /* namespace */

namespace {

/* The session's config, with our store unless the caller brought one. */
proto::ReceiverConfig withModels(proto::ReceiverConfig config, ShapeModelStore &store)
{
	if (!config.models)
		config.models = &store;
	return config;
}

} /* namespace */

ReceiverCore::ReceiverCore(const ReceiverCoreConfig &config, std::vector<std::unique_ptr<FrameSink>> sinks,
			   CoreClock::time_point start)
	: config_(config), start_(start), models_(std::make_unique<ShapeModelStore>()),
	  session_(withModels(config.session, *models_)), sinks_(std::move(sinks)),
	  playout_(PlayoutConfig{}), lastNow_(start), lastStatsAt_(start)
{
}

CoreStep ReceiverCore::onDatagram(proto::PeerId from, std::span<const uint8_t> bytes, CoreClock::time_point now)
{
	CoreStep step;
	lastNow_ = std::max(lastNow_, now);
	/* Draining after the BYE: the session is over, nothing that arrives changes what is left to show. */
	if (finished_ || drainUntil_)
		return step;
	const proto::ReceiverStats before = session_.stats();
	auto events = session_.onDatagram(from, bytes, sessionTime(now));
	step.verdict = session_.lastVerdict();
	noteDrops(before, now);
	for (const auto &e : events)
		handle(e, now, step);
	pollSession(now, step);
	return step;
}

CoreStep ReceiverCore::onUnreadable(proto::PeerId from, uint32_t session, std::size_t size, CoreClock::time_point now)
{
	CoreStep step;
	lastNow_ = std::max(lastNow_, now);
	if (finished_ || drainUntil_)
		return step;
	session_.onUnreadable(from, session, size, sessionTime(now));
	pollSession(now, step);
	return step;
}

CoreStep ReceiverCore::tick(CoreClock::time_point now)
{
	CoreStep step;
	lastNow_ = std::max(lastNow_, now);
	if (finished_)
		return step;
	if (drainUntil_) {
		drain();
		step.finished = finished_;
		return step;
	}
	renderDue(now, step);
	pollSession(now, step);
	step.finished = finished_;
	return step;
}

/*
 * After a BYE with exitAfterBye: every frame up to its last one, as fast as
 * they render (not at the playout's pace: the stream is over), a tick's
 * budget at a time; then the sinks close and the daemon may leave.
 */
void ReceiverCore::drain()
{
	const auto began = CoreClock::now();
	bool done = began >= *drainUntil_;
	for (std::size_t n = 0; !done && n < config_.maxFramesPerTick && CoreClock::now() - began < config_.maxRenderPerTick;
	     n++) {
		const auto next = playout_.nextFrame() >= 0 ? playout_.due(lastNow_ + std::chrono::hours(1), *byeFrame_, 1)
							   : std::vector<int64_t>{};
		if (next.empty()) {
			done = true;
			break;
		}
		render(next.front(), lastNow_);
	}
	if (!done)
		return;
	if (CoreClock::now() >= *drainUntil_ && playout_.nextFrame() >= 0 && playout_.nextFrame() <= *byeFrame_) {
		unshownAtBye_ = static_cast<uint64_t>(*byeFrame_ - playout_.nextFrame() + 1);
		FW_LOG(Proto, warn, "BYE: stopped draining after {} s, frames {} to {} not shown",
		       std::chrono::duration_cast<std::chrono::seconds>(kMaxDrain).count(), playout_.nextFrame(), *byeFrame_);
	}
	close();
	finished_ = true;
}

void ReceiverCore::pollSession(CoreClock::time_point now, CoreStep &step)
{
	/* Draining after the BYE: no takeover or new session may reset what is left to show. */
	if (drainUntil_)
		return;
	auto polled = session_.poll(sessionTime(now));
	for (const auto &e : polled.events)
		handle(e, now, step);
	for (auto &o : polled.send)
		step.send.push_back(std::move(o));
	step.finished = finished_;
}

bool ReceiverCore::textureWait(CoreClock::time_point now) const
{
	return !recon_ && haveSession_ && now - sessionStart_ < kTextureWait;
}

/*
 * Until the base texture is in there is nothing to show: playout waits (the
 * frames come out late, in order, once it arrives) for up to kTextureWait,
 * and only then shows them grey, counted. Nothing past the newest keyframe:
 * the playout delay covers the lookahead, so a frame past it waits only when
 * keyframes were lost for good or the sender stopped.
 */
void ReceiverCore::renderDue(CoreClock::time_point now, CoreStep &step)
{
	(void)step;
	if (textureWait(now))
		return;
	const int64_t horizon = track_.empty() ? -1 : track_.lastFrame();
	/* The budget is real time, whatever clock the caller passes: it is about staying responsive. */
	const auto began = CoreClock::now();
	std::size_t n = 0;
	while (n < config_.maxFramesPerTick && CoreClock::now() - began < config_.maxRenderPerTick) {
		const auto next = playout_.due(now, horizon, 1);
		if (next.empty() || (byeFrame_ && next.front() > *byeFrame_))
			break;
		render(next.front(), now);
		n++;
	}
}

CoreClock::time_point ReceiverCore::nextWakeup(CoreClock::time_point now) const
{
	/* Finished: nothing to do, whatever timers the session still holds (the daemon stops). */
	if (finished_)
		return now + kMaxSleep;
	if (drainUntil_)
		return now;
	CoreClock::time_point wake = now + kMaxSleep;
	/*
	 * A frame that is due but cannot go out yet (no texture, or past the
	 * newest keyframe) waits for a datagram, which ticks itself: waking
	 * for it now would only spin.
	 */
	const int64_t horizon = track_.empty() ? -1 : track_.lastFrame();
	const bool blocked = textureWait(now) || playout_.nextFrame() < 0 || playout_.nextFrame() > horizon;
	if (auto due = playout_.nextDue(); due && !blocked)
		wake = std::min(wake, std::max(*due, now));
	const proto::SessionTime sw = session_.nextWakeup();
	if (sw != proto::kNever)
		wake = std::min(wake, std::max(start_ + sw, now));
	return wake;
}

/* What the session refused of the last datagram, logged at a rate limit (it is counted anyway). */
void ReceiverCore::noteDrops(const proto::ReceiverStats &before, CoreClock::time_point now)
{
	const proto::ReceiverStats &s = session_.stats();
	const char *why = nullptr;
	std::string detail;
	if (s.malformedTotal != before.malformedTotal) {
		why = "malformed";
		for (int e = 0; e < 16; ++e)
			if (s.malformed[e] != before.malformed[e])
				detail = proto::toString(static_cast<proto::DecodeError>(e));
	} else if (s.staleSession != before.staleSession) {
		why = "of an ended session";
	} else if (s.unknownTag != before.unknownTag) {
		why = "a short header not of the tracked stream (it is picked up at its next long header)";
	} else if (s.wrongAddress != before.wrongAddress) {
		why = "of the live session, from an address that is not its sender's";
	} else if (s.candidates != before.candidates && s.takeovers == before.takeovers) {
		why = sessions_ > 0 ? "a new sender (watched until it proves itself and the live one falls silent)"
				    : "a new sender (watched until it proves itself)";
	} else if (s.sessionsRefused != before.sessionsRefused) {
		why = "a SESSION beyond the limits (--max-pixels, frame rate 1-240)";
	} else if (s.framesOutOfWindow != before.framesOutOfWindow) {
		why = "a keyframe too far ahead of the stream's clock";
	} else if (s.tooFar != before.tooFar) {
		why = "implausible sequence jump";
	} else if (s.unexpected != before.unexpected) {
		why = "a message type receivers do not take";
	} else if (s.textureErrors != before.textureErrors) {
		why = "inconsistent with the session";
	} else if (s.modelErrors != before.modelErrors) {
		why = "a shape model fragment or object the session refused";
	} else if (s.unknownModel != before.unknownModel) {
		why = "a MODEL keyframe of a shape model not held (asked for while the SESSION names it)";
	}
	if (s.takeovers != before.takeovers)
		FW_LOG(Proto, info, "session {:08x} is live: it proved itself{}", session_.sessionId(),
		       sessions_ > 0 ? " and the previous one had fallen silent" : "");
	if (!why)
		return;
	uint64_t held = 0;
	if (dropLog_.allow(now, held))
		FW_LOG(Proto, warn, "dropped a datagram: {}{}{}", why, detail.empty() ? "" : " (" + detail + ")",
		       held ? fmt::format("; {} more dropped since the last such line", held) : "");
}

/*
 * Lookahead (the selector's window), the sender's --max-delay-ms (keyframes
 * it holds to share a datagram; v2 SESSION says it) and our jitter margin.
 */
double ReceiverCore::playoutDelaySeconds(double fps) const
{
	return params_.lookahead / fps + params_.maxDelayMs / 1000.0 + config_.jitterMs / 1000.0;
}

void ReceiverCore::onSessionStarted(const proto::SessionStarted &s, CoreClock::time_point now)
{
	params_ = s.params;
	haveSession_ = true;
	sessionStart_ = now;
	++sessions_;
	clock_.reset();
	SessionTiming timing;
	timing.id = s.sessionId;
	timing.heardAt = std::chrono::duration<double>(session_.trackingSince()).count();
	timing.startedAt = secondsSince(now);
	timings_.push_back(timing);
	if (timings_.size() > kSessionHistory)
		timings_.pop_front();
	quantStep_ = static_cast<float>(params_.quantStep) / 1024.0f;
	/* The session refused rates outside 1-240 fps already. */
	const double fps = static_cast<double>(params_.frameRateNum) / params_.frameRateDen;
	PlayoutConfig pc;
	pc.fps = fps;
	pc.delay = std::chrono::microseconds(static_cast<int64_t>(playoutDelaySeconds(pc.fps) * 1e6));
	playout_ = Playout(pc);
	track_ = FeatureTrack();
	texture_.clear();
	textureLayer_ = -1;
	reconLayer_ = -1;
	recon_.reset();
	baseFv_.reset();
	byeFrame_.reset();
	const cv::Size size(params_.width, params_.height);
	frame_ = cv::Mat(size, CV_8UC3, cv::Scalar(128, 128, 128));
	FW_LOG(Proto, info, "session {:08x}: {}x{} at {:.3f} fps, N = {}, playout delay {} ms", s.sessionId,
	       params_.width, params_.height, pc.fps, params_.lookahead, pc.delay.count() / 1000);
}

void ReceiverCore::handle(const proto::ReceiverEvent &event, CoreClock::time_point now, CoreStep &step)
{
	(void)step;
	/* The events after the BYE in the same batch (a takeover, a held datagram) are the session's past. */
	if (drainUntil_)
		return;
	if (const auto *s = std::get_if<proto::SessionStarted>(&event)) {
		onSessionStarted(*s, now);
	} else if (const auto *t = std::get_if<proto::TextureComplete>(&event)) {
		texture_ = t->bytes;
		textureLayer_ = t->layer;
		if (!timings_.empty()) {
			if (t->last)
				timings_.back().textureAt = secondsSince(now);
			if (timings_.back().firstLayerAt < 0)
				timings_.back().firstLayerAt = secondsSince(now);
		}
		if (t->last)
			FW_LOG(Proto, info, "base texture complete: layer {}, {} bytes after {} ms", t->layer, texture_.size(),
			       t->elapsed.count() / 1000);
		else
			FW_LOG(Proto, info, "base texture layer {}: {} bytes after {} ms, shown until a finer one is in", t->layer,
			       texture_.size(), t->elapsed.count() / 1000);
		maybeCreateReconstructor(now);
	} else if (const auto *k = std::get_if<proto::KeyframesReceived>(&event)) {
		for (const auto &r : k->records) {
			common::FeatureVector fv;
			if (!common::dequantise(r.coords, quantStep_, fv))
				continue;
			/* The base frame's points map the texture, whenever they arrive (a late joiner gets them again). */
			if (r.frame == params_.baseFrame)
				baseFv_ = fv;
			/* Frames already played out cannot change; a late keyframe for them is only counted. */
			if (playout_.nextFrame() >= 0 && static_cast<int64_t>(r.frame) < playout_.nextFrame()) {
				++keyframesLate_;
				continue;
			}
			track_.addKeyframe(r.frame, fv);
			playout_.onKeyframe(r.frame, now);
		}
		maybeCreateReconstructor(now);
	} else if (const auto *m = std::get_if<proto::ModelReceived>(&event)) {
		FW_LOG(Proto, info, "shape model {} received after {} ms: MODEL records resolve from now on", m->modelId,
		       m->elapsed.count() / 1000);
	} else if (const auto *c = std::get_if<proto::ClockReport>(&event)) {
		if (!clock_)
			FW_LOG(Proto, debug, "sender clock: frame {} at {} us", c->frame, c->wallMicros);
		clock_ = *c;
	} else if (const auto *b = std::get_if<proto::SessionEnded>(&event)) {
		byeFrame_ = b->bye.lastFrame;
		FW_LOG(Proto, info, "BYE: last frame {}", b->bye.lastFrame);
		/* Bounded in time, whatever the frame numbers and picture size: see drain(). */
		if (config_.exitAfterBye && !drainUntil_) {
			drainUntil_ = CoreClock::now() + kMaxDrain;
			drain();
			step.finished = finished_;
		}
	}
}

void ReceiverCore::maybeCreateReconstructor(CoreClock::time_point now)
{
	if ((recon_ && reconLayer_ >= textureLayer_) || texture_.empty() || !haveSession_ || !baseFv_)
		return;
	/* A cropped texture covers only its rectangle of the frame (docs/protocol.md 11.16). */
	const int targetW = params_.cropped() ? params_.cropWidth : params_.width;
	const int targetH = params_.cropped() ? params_.cropHeight : params_.height;
	const common::FeatureVector baseFv = *baseFv_;
	/*
	 * The image header is read before anything is decoded: a small file
	 * declaring a huge picture (an image bomb) would otherwise take
	 * gigabytes. It must be the SESSION's format, and its size or smaller,
	 * at its shape; the decoder is then held to that size (decodeImage).
	 */
	auto header = common::peekImageHeader(texture_);
	const auto shapeOk = [&](int w, int h) {
		return w > 0 && h > 0 && w <= targetW && h <= targetH &&
		       std::abs(static_cast<double>(w) * targetH - static_cast<double>(h) * targetW) <=
			       0.02 * static_cast<double>(targetW) * targetH;
	};
	/* Each layer is the format the SESSION names for it: the coarse ones may differ from the last. */
	const proto::TextureCodec wanted = params_.layerCodec(static_cast<uint8_t>(std::max(textureLayer_, 0)));
	const bool codecOk = header && static_cast<uint8_t>(header->codec) == static_cast<uint8_t>(wanted);
	if (!header || !codecOk || !shapeOk(static_cast<int>(header->width), static_cast<int>(header->height))) {
		++texturesRefused_;
		FW_LOG(Proto, warn, "base texture refused before decoding: {}", !header
			? fmt::format("not a JPEG, PNG, WebP or AVIF header ({})", common::toString(header.error()))
			: !codecOk ? fmt::format("a {} file, the SESSION says codec {}", common::toString(header->codec),
						 static_cast<int>(wanted))
			: fmt::format("it declares {}x{}, not {}x{} or a smaller picture of its shape", header->width,
				      header->height, targetW, targetH));
		texture_.clear();
		return;
	}
	const common::ImageLimits limits{ static_cast<uint32_t>(targetW), static_cast<uint32_t>(targetH),
					  static_cast<uint64_t>(targetW) * static_cast<uint64_t>(targetH) };
	auto decoded = common::decodeImage(texture_, limits);
	if (!decoded || !shapeOk(decoded->bgr.cols, decoded->bgr.rows)) {
		++texturesRefused_;
		FW_LOG(Proto, warn, "base texture does not decode to {}x{} or a smaller picture of its shape: {}",
		       targetW, targetH, decoded ? "another size" : common::toString(decoded.error()));
		texture_.clear();
		return;
	}
	cv::Mat base = decoded->bgr;
	if (base.cols != targetW || base.rows != targetH) {
		/* A thin link's texture may be smaller, at the frame's aspect ratio (docs/protocol.md): scale it up. */
		cv::Mat full;
		cv::resize(base, full, cv::Size(targetW, targetH), 0, 0, cv::INTER_CUBIC);
		base = full;
	}
	if (params_.cropped()) {
		/* Outside the crop: its border repeated outwards, the one fill SESSION v2 defines. */
		cv::Mat full;
		cv::copyMakeBorder(base, full, params_.cropY, params_.height - params_.cropY - params_.cropHeight,
				   params_.cropX, params_.width - params_.cropX - params_.cropWidth, cv::BORDER_REPLICATE);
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
	/* A finer layer replaces the coarse one from the next frame on; the first also primes the output. */
	if (!recon_)
		frame_ = base.clone();
	recon_ = std::move(*r);
	reconLayer_ = textureLayer_;
	++texturesMapped_;
	(void)now;
}

void ReceiverCore::render(int64_t frame, CoreClock::time_point now)
{
	common::FeatureVector fv;
	const TrackStatus st = track_.featuresAt(frame, fv);
	if (recon_ && st != TrackStatus::Before) {
		const auto t0 = CoreClock::now();
		recon_->render(fv, frame_);
		renderMs_.add(std::chrono::duration<double, std::milli>(CoreClock::now() - t0).count());
		++reconstructed_;
		if (!timings_.empty() && timings_.back().firstFrameAt < 0)
			timings_.back().firstFrameAt = secondsSince(now);
		if (st == TrackStatus::Interpolated)
			++framesInterpolated_;
		else if (st == TrackStatus::Held)
			++framesHeld_;
	} else {
		/* No texture yet: the frame is still shown (grey, or the last one) and counted. */
		++framesNoTexture_;
	}
	/*
	 * A sink is opened at the first frame it gets, and told again of every
	 * new size or rate: it keeps what it recorded (a new numbered file, or
	 * letterboxing), never truncates (frame_sink.h). A session that never
	 * renders (a forged SESSION) never touches them.
	 */
	if (!sinksOpen_ || frame_.size() != sinkSize_ || playout_.fps() != sinkFps_) {
		for (auto &sink : sinks_)
			if (auto err = sink->open(frame_.size(), playout_.fps()); !err.empty())
				FW_LOG(Sink, error, "{}: {}", sink->describe(), err);
		sinkSize_ = frame_.size();
		sinkFps_ = playout_.fps();
		sinksOpen_ = true;
	}
	/* Sinks see one increasing count across sessions: a new sender starts at frame 0 again. */
	for (auto &sink : sinks_)
		if (!sink->write(frame_, static_cast<int64_t>(framesRendered_)))
			++sinkErrors_;
	++framesRendered_;
	/* Displayed now: the sinks have it. */
	if (clock_ && playout_.fps() > 0 && config_.wallMicrosAtStart != 0) {
		const double captured = static_cast<double>(clock_->wallMicros) +
					(static_cast<double>(frame) - clock_->frame) * 1e6 / playout_.fps();
		const double nowUs = static_cast<double>(config_.wallMicrosAtStart) +
				     std::chrono::duration<double, std::micro>(now - start_).count();
		latencyMs_.add((nowUs - captured) / 1000.0);
		latencyWindowMs_.add((nowUs - captured) / 1000.0);
	} else {
		++framesUnmeasured_;
	}
	session_.setRenderedFrame(static_cast<uint32_t>(frame));
	track_.dropBefore(frame);
}

void ReceiverCore::close()
{
	for (auto &sink : sinks_)
		sink->close();
}

void ReceiverCore::publishStats()
{
	const std::string text = statsJson().dump();
	for (auto &sink : sinks_)
		sink->updateStats(text);
}

nlohmann::json ReceiverCore::statsJson() const
{
	const auto &s = session_.stats();
	nlohmann::json j;
	j["sessions"] = sessions_;
	j["fps"] = haveSession_ ? nlohmann::json(playout_.fps()) : nlohmann::json(nullptr);
	j["received"] = proto::trafficJson(s.received);
	j["sent"] = proto::trafficJson(s.sent);
	j["malformed"] = s.malformedTotal;
	j["duplicates"] = s.duplicates;
	j["reordered"] = s.reordered;
	j["stale_session"] = s.staleSession;
	j["unknown_tag"] = s.unknownTag;
	j["keyframes"] = { { "received", s.keyframesReceived }, { "recovered", s.keyframesRecovered },
			   { "repaired", s.keyframesRepaired }, { "lost", s.keyframesLost },
			   { "missing_reference", s.missingReference }, { "late", keyframesLate_ } };
	j["sequence_repair"] = { { "nacked", s.sequenceNacks }, { "abandoned", s.sequenceRepairsAbandoned } };
	j["frames"] = { { "rendered", framesRendered_ }, { "reconstructed", reconstructed_ },
			{ "interpolated", framesInterpolated_ }, { "held", framesHeld_ },
			{ "without_texture", framesNoTexture_ }, { "skipped", playout_.skipped() },
			{ "unshown_at_bye", unshownAtBye_ } };
	j["texture_ms"] = s.textureTime ? nlohmann::json(static_cast<double>(s.textureTime->count()) / 1000.0)
					: nlohmann::json(nullptr);
	/* A progressive texture shows its first layer long before the whole is in. */
	j["texture_first_layer_ms"] = s.firstLayerTime
		? nlohmann::json(static_cast<double>(s.firstLayerTime->count()) / 1000.0)
		: nlohmann::json(nullptr);
	j["texture_layers"] = s.textureLayers;
	/* Textures (layers) the reconstruction was set up with: those that passed the header checks and decoded. */
	j["textures_mapped"] = texturesMapped_;
	j["nacks_sent"] = s.nacksSent;
	j["requests_sent"] = s.requestsSent;
	j["models_received"] = s.modelsReceived;
	j["model_errors"] = s.modelErrors;
	j["unknown_model"] = s.unknownModel;
	j["secure_open_errors"] = openErrors_;
	j["sink_errors"] = sinkErrors_;
	j["jitter_buffer_depth"] = session_.heldDatagrams();
	/* Every refusal of docs/protocol.md's "Threats and what stops them", by name. */
	j["refused"] = { { "wrong_address", s.wrongAddress },
			 { "sessions_over_limits", s.sessionsRefused },
			 { "frames_out_of_window", s.framesOutOfWindow },
			 { "textures_over_limits", texturesRefused_ },
			 { "not_fresh", s.notFresh },
			 { "too_far", s.tooFar },
			 { "too_old", s.tooOld },
			 { "amplification_limited", s.amplificationLimited },
			 { "unexpected", s.unexpected } };
	j["newcomers"] = { { "seen", s.candidates }, { "evicted", s.candidatesEvicted }, { "took_over", s.takeovers },
			   { "paths_validated", s.validations } };
	j["sender_validated"] = session_.senderValidated();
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
		lat["playout_delay_ms"] = playoutDelaySeconds(fps) * 1000.0;
		lat["max_delay_ms"] = params_.maxDelayMs;
		lat["lookahead_ms"] = params_.lookahead / fps * 1000.0;
	}
	j["latency_ms"] = lat;
	nlohmann::json timings = nlohmann::json::array();
	for (const SessionTiming &t : timings_) {
		auto at = [](double v) { return v < 0 ? nlohmann::json(nullptr) : nlohmann::json(v); };
		timings.push_back({ { "session_id", fmt::format("{:08x}", t.id) }, { "heard_s", at(t.heardAt) },
				    { "started_s", at(t.startedAt) }, { "texture_s", at(t.textureAt) },
				    { "first_layer_s", at(t.firstLayerAt) },
				    { "first_frame_s", at(t.firstFrameAt) } });
	}
	j["session_timings"] = timings;
	return j;
}

void ReceiverCore::logStatsLine(CoreClock::time_point now)
{
	const auto &s = session_.stats();
	const double secs = std::chrono::duration<double>(now - lastStatsAt_).count();
	const double fps = secs > 0 ? static_cast<double>(framesRendered_ - lastRendered_) / secs : 0.0;
	const double reconFps = secs > 0 ? static_cast<double>(reconstructed_ - lastReconstructed_) / secs : 0.0;
	const std::string latency = latencyWindowMs_.count()
		? fmt::format("latency p50 {:.0f} ms, p90 {:.0f} ms", latencyWindowMs_.percentile(0.5),
			      latencyWindowMs_.percentile(0.9))
		: std::string("latency unmeasured");
	const uint64_t refused = s.wrongAddress + s.sessionsRefused + s.framesOutOfWindow + texturesRefused_ + s.notFresh;
	FW_LOG(Net, info, "stats: in {}; out {}; keyframes {} (recovered {}, repaired {}, lost {}); frames {:.1f}/s, "
			   "reconstructed {:.1f}/s (held {}, no texture {}); jitter buffer {}; {}; malformed {}; refused {}",
	       proto::formatTrafficRates(s.received, lastIn_, secs), proto::formatTrafficRates(s.sent, lastOut_, secs),
	       s.keyframesReceived, s.keyframesRecovered, s.keyframesRepaired, s.keyframesLost, fps, reconFps, framesHeld_,
	       framesNoTexture_, session_.heldDatagrams(), latency, s.malformedTotal + openErrors_, refused);
	lastIn_ = s.received;
	lastOut_ = s.sent;
	lastRendered_ = framesRendered_;
	lastReconstructed_ = reconstructed_;
	lastStatsAt_ = now;
	latencyWindowMs_.clear();
}

} /* namespace facewire::receiver */
