/* SPDX-License-Identifier: MIT */
/* The sender daemon: frame clock, analysis, keyframes, session and link on one thread. */
#include "facewire/sender/sender_daemon.h"
#include "facewire/sender/shape_model_coder.h"

#include <chrono>
#include <fstream>
#include <optional>

#include <asio.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "facewire/common/atomic_file.h"
#include "facewire/common/image_header.h"
#include "facewire/common/landmarks.h"
#include "facewire/common/log.h"
#include "facewire/common/log_rate_limiter.h"
#include "facewire/common/quantization.h"
#include "facewire/protocol/key_file.h"
#include "facewire/protocol/replay_window.h"
#include "facewire/protocol/path_token.h"
#include "facewire/protocol/secure_channel.h"
#include "facewire/protocol/traffic_report.h"
#include "facewire/protocol/sender_session.h"
#include "facewire/protocol/transport/address.h"
#include "facewire/protocol/transport/link.h"
#include "facewire/sender/camera_source_factory.h"
#include "facewire/sender/dlib_face_analyzer.h"
#include "facewire/sender/file_frame_source.h"
#include "facewire/sender/keyframe_pipeline.h"
#include "facewire/sender/link_budget.h"
#include "facewire/sender/live_frame_source.h"
#include "facewire/sender/texture_encoder.h"

namespace facewire::sender {

namespace {

using Clock = std::chrono::steady_clock;
namespace proto = facewire::protocol;
namespace transport = facewire::protocol::transport;

/* BYE goes this many times, 20 ms apart. */
constexpr unsigned kByeCopies = 3;
/* The longest the end of the input waits for the window to hold them. */
constexpr auto kByeWait = std::chrono::seconds(2);
/* Longest the sender stays after its input to finish the texture's first pass. */
constexpr auto kTextureFinishLimit = std::chrono::seconds(30);

uint64_t wallMicrosNow()
{
	return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
		std::chrono::system_clock::now().time_since_epoch()).count());
}

class SenderDaemon
{
public:
	explicit SenderDaemon(const SenderDaemonConfig &config)
		: config_(config), pipeline_(config.stream.selector, KeyframeMode::Interp),
		  filter_(config.stream.filter), frameTimer_(io_), pollTimer_(io_), statsTimer_(io_),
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
	void onFrameTick();
	proto::SessionTime sendBy(const Keyframe &k) const;
	void sendAll(std::vector<proto::Outgoing> out);
	void schedulePoll();
	void onDatagram(transport::PeerId from, std::span<const uint8_t> bytes);
	void updateDestination();
	void newSessionIdentity();
	void finish(const char *why);
	void finishWhenByeFits();
	std::optional<proto::SessionTime> byeWaitSince_;
	void lingerAfterEnd();
	/* The keyframe as it goes on the wire: the shape model's codes when receivers hold a model. */
	proto::KeyframeRecord keyframeRecord(const Keyframe &k);
	void writeStats();
	void scheduleStats();

	SenderDaemonConfig config_;
	asio::io_context io_;
	Clock::time_point start_ = Clock::now();
	std::unique_ptr<FrameSource> source_;
	/* The source when it is a camera (owned by source_), for its drop count. */
	LiveFrameSource *live_ = nullptr;
	/* Wall-clock time of the camera's timestamp 0, taken at its first frame. */
	std::optional<uint64_t> cameraEpochMicros_;
	uint64_t waits_ = 0;
	std::optional<int64_t> lastAnalysed_, firstAnalysed_;
	int64_t cameraDrops_ = 0;
	common::LogRateLimiter waitLog_{ 1, std::chrono::seconds(5) };
	std::unique_ptr<FaceAnalyzer> analyzer_;
	KeyframePipeline pipeline_;
	std::optional<ShapeModelCoder> shapeCoder_;
	common::LandmarkFilter filter_;
	std::unique_ptr<transport::Link> link_;
	std::optional<proto::SenderSession> session_;
	proto::SenderConfig sessionConfig_;
	std::optional<proto::SecureChannel> secure_;
	proto::ReplayTracker replay_;
	asio::steady_timer frameTimer_;
	asio::steady_timer pollTimer_;
	asio::steady_timer statsTimer_;
	asio::signal_set signals_;
	proto::TrafficCounters lastOut_, lastIn_;
	proto::SenderStats::LinkSplit lastSplit_;
	nlohmann::json linkSplitJson() const;
	std::string formatLinkSplit(const proto::SenderStats::LinkSplit &now, const proto::SenderStats::LinkSplit &before,
				    double seconds) const;
	int64_t lastFrames_ = 0, lastKeyframes_ = 0;
	Clock::time_point lastStatsAt_ = Clock::now();
	common::LogRateLimiter dropLog_;
	common::LogRateLimiter statsErrorLog_;
	int64_t frameIndex_ = 0;
	Clock::time_point nextFrameAt_;
	int64_t facesMissing_ = 0;
	int64_t keyframes_ = 0;
	bool ended_ = false;
	Clock::time_point endedAt_;
	bool finished_ = false;
	int exitCode_ = kSenderExitOk;
	uint64_t sealErrors_ = 0, openErrors_ = 0;
	bool clockSlipped_ = false;
	std::size_t textureBytes_ = 0;
	cv::Size textureSize_;
	int textureQuality_ = 0;
	std::size_t textureLayers_ = 0;
	std::size_t textureFirstLayer_ = 0;
	common::ImageCodec textureFirstCodec_ = common::ImageCodec::Jpeg;
	cv::Rect textureCrop_;
	common::ImageCodec textureCodec_ = common::ImageCodec::Jpeg;
};

int SenderDaemon::setUp()
{
	/* The flags check these too; a config built in code must not get past them (a NaN duration is UB). */
	const double repeat = config_.textureRepeatSeconds;
	if (!std::isfinite(repeat) || !(repeat == 0 || (repeat >= 1 && repeat <= 3600)) || config_.maxDelayMs < -1 ||
	    config_.maxDelayMs > 1000 || !std::isfinite(config_.maxKbps) || config_.maxKbps < 0 ||
	    config_.wireVersion < 0 || config_.wireVersion > 2) {
		FW_LOG(Net, error, "bad configuration: texture repeat {} s (0 or 1 to 3600), max delay {} ms (0 to 1000, -1: auto), "
				   "max kbit/s {}, wire version {} (1 or 2)", repeat, config_.maxDelayMs, config_.maxKbps,
		       config_.wireVersion);
		return kSenderExitUsage;
	}
	const bool secure = !config_.keyFile.empty() || !config_.keyEnv.empty();
	if (secure && config_.wireVersion == 2) {
		FW_LOG(Net, error, "--wire-version 2 with a key: the secure mode speaks wire version 1 "
				   "(sealing v2's short headers is not specified yet)");
		return kSenderExitUsage;
	}
	if (isCameraSpec(config_.input)) {
		auto camera = config_.openCamera ? config_.openCamera(config_.input, config_.camera)
						 : openCameraSource(config_.input, config_.camera);
		if (!camera) {
			FW_LOG(Capture, error, "{}", camera.error());
			return kSenderExitInput;
		}
		/* Opened first, to fail fast; it starts delivering once the rest is set up (below). */
		source_ = std::move(*camera);
	} else {
		auto source = openFileSource(config_.input);
		if (!source) {
			FW_LOG(Capture, error, "{}", source.error());
			return kSenderExitInput;
		}
		source_ = std::move(*source);
	}

	DlibAnalyzerConfig acfg;
	acfg.modelPath = config_.stream.modelPath;
	acfg.detectScale = config_.stream.detectScale;
	auto analyzer = createDlibAnalyzer(acfg);
	if (!analyzer) {
		FW_LOG(Analysis, error, "{}", analyzer.error());
		return kSenderExitInput;
	}
	analyzer_ = std::move(*analyzer);

	if (!config_.keyFile.empty() || !config_.keyEnv.empty()) {
		auto key = !config_.keyFile.empty() ? proto::loadKeyFile(config_.keyFile)
						    : proto::loadKeyFromEnv(config_.keyEnv.c_str());
		if (!key) {
			FW_LOG(Net, error, "key: {}", key.error());
			return kSenderExitKey;
		}
		secure_.emplace(std::move(*key), proto::SecureRole::Sender);
	}

	auto dest = transport::parseAddress(config_.dest);
	if (!dest) {
		FW_LOG(Net, error, "--dest {}: {}", config_.dest, dest.error().message);
		return kSenderExitNetwork;
	}
	auto link = transport::openSenderLink(io_, *dest);
	if (!link) {
		FW_LOG(Net, error, "--dest {}: {}", config_.dest, link.error().message);
		return kSenderExitNetwork;
	}
	link_ = std::move(*link);
	link_->setReceiveHandler([this](transport::PeerId from, std::span<const uint8_t> bytes) { onDatagram(from, bytes); });

	newSessionIdentity();
	/* What one member of a group reports must not lower what the others get. */
	sessionConfig_.groupDestination = dest->kind == transport::TransportKind::UdpMulticast;
	sessionConfig_.redundancy = config_.redundancy;
	sessionConfig_.adaptiveRedundancy = config_.adaptiveRedundancy;
	/* UDP and TCP carry checksums of their own, so v2 goes without its CRC. */
	sessionConfig_.wireVersion = static_cast<uint8_t>(config_.wireVersion != 0 ? config_.wireVersion
										 : secure_ ? proto::kVersion : proto::kVersion2);
	sessionConfig_.wireCrc = false;
	sessionConfig_.prediction = config_.stream.pointPrediction;
	/*
	 * The one knob: what --max-kbps leaves to choose (docs/operations.md,
	 * "One knob"). A v1 SESSION cannot tell receivers of a hold, so v1
	 * holds only when asked to.
	 */
	const LinkBudget budget = linkBudget(config_.maxKbps);
	const int autoDelay = sessionConfig_.wireVersion == proto::kVersion2 ? budget.maxDelayMs : 0;
	sessionConfig_.maxDelay = std::chrono::milliseconds(config_.maxDelayMs >= 0 ? config_.maxDelayMs : autoDelay);
	sessionConfig_.keyframeShare = budget.keyframeShare;
	sessionConfig_.keyframeQueue = budget.keyframeQueue;
	/*
	 * A unicast receiver that answers asks for SESSION when it needs it:
	 * once one has, the repeats can be sparse. A multicast group may hold
	 * receivers without a way back, who only have the repeats.
	 */
	if (dest->kind != transport::TransportKind::UdpMulticast)
		sessionConfig_.sessionRepeatHandshaken = std::chrono::seconds(30);
	sessionConfig_.textureRepeat = std::chrono::duration_cast<proto::SessionTime>(
		std::chrono::duration<double>(config_.textureRepeatSeconds));
	sessionConfig_.maxKbps = config_.maxKbps;
	sessionConfig_.ipHeaderSize = dest->isV6() ? transport::kUdpIpv6Overhead : transport::kUdpIpv4Overhead;
	/*
	 * Sealing adds 12 bytes: keep every sealed fragment within the 1200-byte
	 * datagram. On a rated link the session sizes them from the rate (a
	 * 1228-byte fragment would never fit a window under 9.8 kbit/s).
	 */
	if (secure_) {
		sessionConfig_.fragmentSize = config_.maxKbps > 0 ? 0 : static_cast<uint16_t>(proto::kMaxSecureFragmentPayload);
		/* The rate and the 3x budgets count sealed bytes, as they go on the wire. */
		sessionConfig_.sealGrowth = proto::kSealGrowthSender;
		sessionConfig_.sessionSealGrowth = proto::kSealGrowthSession;
	}
	session_.emplace(sessionConfig_);
	if (isCameraSpec(config_.input)) {
		/*
		 * A camera does not wait for analysis: its frames go through a
		 * latest-frame-wins mailbox, the oldest dropped when analysis falls
		 * behind. The short wait keeps this thread answering the network.
		 */
		LiveFrameSource::Options lo;
		lo.readTimeout = std::chrono::milliseconds(100);
		auto live = std::make_unique<LiveFrameSource>(std::move(source_), lo);
		live_ = live.get();
		source_ = std::move(live);
		FW_LOG(Capture, info, "{}: {}x{} at {:.2f} fps", source_->describe(), source_->size().width,
		       source_->size().height, source_->fps());
	}
	FW_LOG(Net, info, "session {:08x} to {} ({}{})", sessionConfig_.sessionId, dest->toString(),
	       secure_ ? "encrypted" : "plain",
	       config_.maxKbps > 0
		       ? fmt::format(", {} kbit/s, keyframes share datagrams for up to {} ms", config_.maxKbps,
				     std::chrono::duration_cast<std::chrono::milliseconds>(sessionConfig_.maxDelay).count())
		       : std::string());
	const common::SelectorConfig &sel = config_.stream.selector;
	FW_LOG(Analysis, info, "keyframes: {} point, {} selector, N = {}{}, {} px steps, {} px slack",
	       operatingPointName(config_.operatingPoint), selectorKindName(sel.kind), sel.lookahead,
	       sel.kind == common::SelectorKind::ErrorBounded
		       ? fmt::format(", bound {}{}", sel.errorUnit == common::ThresholdMode::Pixels ? sel.maxError : sel.maxError * 100,
				     sel.errorUnit == common::ThresholdMode::Pixels ? " px" : "% of the eyes' distance")
		       : std::string(),
	       config_.stream.quantStep, config_.stream.coordTolerance);
	return kSenderExitOk;
}

/* A session's secrets, all from the CSPRNG: its id, where its sequence starts, its handshake key. */
void SenderDaemon::newSessionIdentity()
{
	sessionConfig_.sessionId = proto::SecureChannel::randomSessionId();
	sessionConfig_.initialSequence = proto::SecureChannel::randomSessionId();
	sessionConfig_.tokenKey = proto::randomTokenKey();
}

void SenderDaemon::sendAll(std::vector<proto::Outgoing> out)
{
	for (auto &o : out) {
		std::optional<transport::PeerId> to;
		if (o.to)
			to = transport::PeerId{ static_cast<uint32_t>(*o.to) };
		if (secure_) {
			auto sealed = secure_->seal(o.bytes);
			if (!sealed) {
				++sealErrors_;
				continue;
			}
			link_->send(*sealed, to);
		} else {
			link_->send(o.bytes, to);
		}
	}
}

void SenderDaemon::schedulePoll()
{
	if (!session_ || finished_)
		return;
	const proto::SessionTime wake = session_->nextWakeup();
	if (wake == proto::kNever)
		return;
	pollTimer_.expires_at(start_ + wake);
	pollTimer_.async_wait([this](const std::error_code &ec) {
		if (ec || finished_)
			return;
		/* A TCP reconnect makes a new destination before it says anything. */
		updateDestination();
		sendAll(session_->poll(now()));
		schedulePoll();
	});
}

void SenderDaemon::updateDestination()
{
	if (const auto dest = link_->destinationPeer())
		session_->setDestination(dest->value);
	else
		session_->setDestination(std::nullopt);
}

void SenderDaemon::onDatagram(transport::PeerId from, std::span<const uint8_t> bytes)
{
	if (!session_ || finished_)
		return;
	const proto::SenderStats before = session_->stats();
	updateDestination();
	if (secure_) {
		auto opened = secure_->open(bytes, replay_);
		if (!opened) {
			/* Forged, replayed or plain datagrams never reach the session. */
			++openErrors_;
			uint64_t held = 0;
			if (dropLog_.allow(Clock::now(), held))
				FW_LOG(Net, warn, "dropped a {}-byte datagram: {}{}", bytes.size(), proto::toString(opened.error()),
				       held ? fmt::format(" ({} more dropped since the last such line)", held) : "");
			return;
		}
		session_->onDatagram(from.value, *opened, now());
	} else {
		session_->onDatagram(from.value, bytes, now());
	}
	const proto::SenderStats &after = session_->stats();
	const char *why = after.malformed != before.malformed       ? "malformed"
			  : after.wrongSession != before.wrongSession ? "not for this session"
			  : after.unexpected != before.unexpected     ? "a message type senders do not take"
			  : after.refused != before.refused           ? "a request from a peer that has not proved it sees the stream"
								      : nullptr;
	uint64_t held = 0;
	if (why && dropLog_.allow(Clock::now(), held))
		FW_LOG(Net, warn, "dropped a datagram from a receiver: {}{}", why,
		       held ? fmt::format(" ({} more dropped since the last such line)", held) : "");
	sendAll(session_->poll(now()));
	schedulePoll();
}

void SenderDaemon::onFrameTick()
{
	if (ended_)
		return;
	Frame frame;
	const bool done = config_.maxFrames > 0 && frameIndex_ >= config_.maxFrames;
	const ReadStatus st = done ? ReadStatus::End : source_->read(frame);
	if (st == ReadStatus::Waiting) {
		/* A camera away (unplugged) or late: the session stays up (SESSION, heartbeats), we wait. */
		++waits_;
		uint64_t held = 0;
		if (waitLog_.allow(Clock::now(), held))
			FW_LOG(Capture, warn, "{}: {}; the session stays up meanwhile", source_->describe(), source_->lastError());
		asio::post(io_, [this] { onFrameTick(); });
		return;
	}
	if (st != ReadStatus::Ok) {
		if (st == ReadStatus::Error)
			FW_LOG(Capture, warn, "{}: {}", source_->describe(), source_->lastError());
		if (live_) {
			/* Done with the camera: release it, and stop counting what it delivers. */
			cameraDrops_ = live_->droppedFrames();
			live_ = nullptr;
			source_.reset();
		}
		std::vector<Keyframe> keys;
		pipeline_.finish(keys);
		for (const auto &k : keys)
			if (session_->running())
				(void)session_->pushKeyframe(keyframeRecord(k), now());
		keyframes_ += static_cast<int64_t>(keys.size());
		sendAll(session_->poll(now()));
		ended_ = true;
		endedAt_ = Clock::now();
		lingerAfterEnd();
		schedulePoll();
		return;
	}

	/*
	 * A camera numbers its frames on its own clock (dropped ones leave
	 * gaps) and stamps them; a clip's frames are numbered as read.
	 */
	const int64_t f = live_ ? frame.index : frameIndex_;
	++frameIndex_;
	if (live_) {
		const uint64_t stamp = static_cast<uint64_t>(std::llround(frame.timestampSec * 1e6));
		if (!cameraEpochMicros_)
			cameraEpochMicros_ = wallMicrosNow() - stamp;
		session_->setCaptureClock(static_cast<uint32_t>(f), *cameraEpochMicros_ + stamp);
	} else {
		/*
		 * A clip is read on its own clock, as a camera delivers: the frame's
		 * capture time is when it was due, even if reading it came late.
		 * Receivers time their display against it.
		 */
		const auto readAt = Clock::now();
		const auto capturedAt = config_.realtime ? std::min(nextFrameAt_, readAt) : readAt;
		session_->setCaptureClock(static_cast<uint32_t>(f),
					  wallMicrosNow() - static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
								    readAt - capturedAt).count()),
					  clockSlipped_);
		clockSlipped_ = false;
	}
	AnalysisResult r = analyzer_->analyze(frame.bgr);
	common::FeatureVector smoothed = r.points;
	/* The filter's time step: a camera's dropped frames make it longer. */
	const double step = lastAnalysed_ && f > *lastAnalysed_ ? static_cast<double>(f - *lastAnalysed_) : 1.0;
	lastAnalysed_ = f;
	if (!firstAnalysed_)
		firstAnalysed_ = f;
	if (r.faceFound) {
		smoothed = config_.stream.smooth ? filter_.filter(r.points, static_cast<float>(step / source_->fps())) : r.points;
	} else {
		filter_.reset();
		++facesMissing_;
	}

	/* The sequence (and the secure mode's nonce) never wraps: a new session takes over first. */
	if (session_->running() && session_->exhausted()) {
		FW_LOG(Proto, info, "session {:08x} sent {} datagrams: starting a new session", sessionConfig_.sessionId,
		       sessionConfig_.maxDatagrams);
		sendAll(session_->stop(now(), proto::ByeReason::Restart));
		newSessionIdentity();
		session_.emplace(sessionConfig_);
		/* The new session counts from zero: the stats line's intervals too. */
		lastOut_ = {};
		lastIn_ = {};
		lastSplit_ = {};
	}

	if (r.faceFound && !session_->running()) {
		/* The first face frame is the base texture (and the first keyframe). */
		/* On a thin link the texture must arrive in seconds, not minutes: it gets a budget. */
		const bool v2 = sessionConfig_.wireVersion == proto::kVersion2;
		/* Only where two layers come of it (encodeLayeredTexture's rule); else the one-layer budget, sooner in. */
		const bool progressive = v2 && config_.progressiveTexture &&
					 (config_.textureBytes > 0 ||
					  progressiveTextureBudget(config_.maxKbps) >= 3 * textureBudget(config_.maxKbps, 2.0));
		/*
		 * Progressive: the coarse layer takes what 2 s of half the link
		 * carry (500 B at 4 kbit/s: with the SESSION and the base keyframe,
		 * two one-second windows of the link, so it is in after about 1 s),
		 * up to 400 B where nothing fits that (coarseLayerMost); the whole
		 * texture up to 16 s.
		 */
		const std::size_t budget = config_.textureBytes > 0 ? config_.textureBytes
					 : progressive		    ? progressiveTextureBudget(config_.maxKbps)
								    : textureBudget(config_.maxKbps);
		const std::size_t coarse = !progressive || budget == 0 ? 0
					 : config_.maxKbps > 0	     ? textureBudget(config_.maxKbps, 2.0)
								     : budget / 6;
		TextureEncoderConfig tc;
		tc.format = config_.textureFormat == TextureFormat::Auto && budget == 0 ? TextureFormat::Jpeg
											 : config_.textureFormat;
		tc.quality = config_.stream.textureQuality;
		tc.budgetBytes = budget;
		/* "Best" is judged on the face, what the receiver warps; the rest is background. */
		const cv::Rect face = cv::Rect(common::landmarkBox(r.points, 0.1f)) & cv::Rect({}, frame.bgr.size());
		if (!face.empty())
			tc.scoreRegion = face;
		LayeredTextureConfig lc;
		lc.texture = tc;
		lc.coarseBytes = coarse;
		lc.coarseBytesMost = config_.textureBytes > 0 ? 0 : coarseLayerMost(config_.maxKbps);
		/* Thin links spend their texture bytes on the head, not on the room behind it. */
		const double margin = config_.textureCropOff ? -1.0 : config_.textureCrop >= 0 ? config_.textureCrop
							 : budget > 0 ? 0.5 : -1.0;
		if (v2 && margin >= 0) {
			const cv::Rect crop = textureCrop(common::landmarkBox(r.points), frame.bgr.size(), margin);
			if (!crop.empty())
				lc.crop = crop;
		}
		const auto encodeStart = Clock::now();
		LayeredTexture tex = encodeLayeredTexture(frame.bgr, lc);
		const TextureImage &finest = tex.layers.back();
		if (finest.size != frame.bgr.size() || finest.quality != config_.stream.textureQuality || budget > 0)
			FW_LOG(Proto, info, "base texture within {} bytes: {} {}x{} at quality {} over {}x{}+{}+{}, {} layer(s) "
			       "({} B of {} first) in {:.0f} ms",
			       budget, common::toString(tex.codec), finest.size.width, finest.size.height, finest.quality,
			       tex.crop.width, tex.crop.height, tex.crop.x, tex.crop.y, tex.layers.size(),
			       tex.layers.front().bytes.size(), common::toString(tex.layers.front().codec),
			       std::chrono::duration<double, std::milli>(Clock::now() - encodeStart).count());
		proto::SessionParams params = sessionParams(config_.stream, frame.bgr.size(), source_->fps(), f);
		/* A receiver refuses a texture that is not the format its SESSION names. */
		params.textureCodec = wireCodec(tex.codec);
		tex.describe(params);
		std::vector<uint8_t> textureBytes = tex.bytes();
		textureBytes_ = textureBytes.size();
		textureSize_ = finest.size;
		textureQuality_ = finest.quality;
		textureCodec_ = tex.codec;
		textureLayers_ = tex.layers.size();
		textureFirstLayer_ = tex.layers.front().bytes.size();
		textureFirstCodec_ = tex.layers.front().codec;
		textureCrop_ = tex.cropped ? tex.crop : cv::Rect();
		auto started = session_->start(params, std::move(textureBytes), now());
		if (!started) {
			FW_LOG(Proto, error, "cannot start the session: {}", proto::toString(started.error()));
			exitCode_ = kSenderExitFailed;
			finish("session error");
			return;
		}
		FW_LOG(Proto, info, "base texture: frame {}, {} bytes in {} fragments", f, started->textureSize,
		       started->fragmentCount);
		/* A model is the speaker's own, so each session learns one afresh. */
		if (config_.shapeModel && sessionConfig_.wireVersion == proto::kVersion2)
			shapeCoder_.emplace(ShapeModelCoderConfig{}, started->quantStep);
		else
			shapeCoder_.reset();
	}

	std::vector<Keyframe> keys;
	const common::FeatureVector &sent = config_.stream.smoothSelectionOnly ? r.points : smoothed;
	pipeline_.push(f, r.faceFound, sent, smoothed, keys);
	for (const auto &k : keys) {
		if (!session_->running())
			continue;
		auto pushed = session_->pushKeyframe(keyframeRecord(k), now(), sendBy(k));
		if (!pushed)
			FW_LOG(Proto, warn, "keyframe {}: {}", k.frame, proto::toString(pushed.error()));
		++keyframes_;
	}
	if (session_->running())
		sendAll(session_->poll(now()));
	schedulePoll();

	if (live_) {
		/* The camera sets the pace: the next read waits for its next frame. */
		asio::post(io_, [this] { onFrameTick(); });
		return;
	}
	/* On the clip's own clock: a late frame is read at once, never bunched later. */
	nextFrameAt_ += std::chrono::microseconds(static_cast<int64_t>(1e6 / source_->fps()));
	if (!config_.realtime || nextFrameAt_ < Clock::now()) {
		/* More than 100 ms behind: the clip's clock moves on (receivers hear of it, for their latency). */
		const auto floor = Clock::now() - std::chrono::milliseconds(100);
		clockSlipped_ = clockSlipped_ || nextFrameAt_ < floor;
		nextFrameAt_ = std::max(nextFrameAt_, floor);
	}
	frameTimer_.expires_at(config_.realtime ? nextFrameAt_ : Clock::now());
	frameTimer_.async_wait([this](const std::error_code &ec) {
		if (!ec)
			onFrameTick();
	});
}

/*
 * When receivers first need keyframe k (keyframeSlackFrames): until then it
 * may wait for others to share its datagram, beside --max-delay-ms, which
 * their playout adds. The analysis time it was decided after is in every
 * keyframe's transit alike, and the receivers' jitter margin covers what varies.
 */
proto::SessionTime SenderDaemon::sendBy(const Keyframe &k) const
{
	const double fps = source_ && source_->fps() > 0 ? source_->fps() : 30.0;
	const int64_t frames = config_.lookaheadHold ? keyframeSlackFrames(k, config_.stream.selector.lookahead) : 0;
	const double slack = static_cast<double>(frames) / fps;
	return now() + sessionConfig_.maxDelay +
	       std::chrono::duration_cast<proto::SessionTime>(std::chrono::duration<double>(slack));
}

/*
 * After the input: a receiver without the base texture can show nothing, so
 * on a thin link the first texture pass is finished first (up to
 * kTextureFinishLimit), then repairs are answered for --linger, then BYE.
 */
proto::KeyframeRecord SenderDaemon::keyframeRecord(const Keyframe &k)
{
	const uint32_t frame = static_cast<uint32_t>(k.frame);
	if (!shapeCoder_) {
		auto q = common::quantiseWithin(k.points, config_.stream.quantStep, config_.stream.coordTolerance);
		proto::KeyframeRecord r{ frame, std::move(q.coords) };
		if (config_.stream.coordTolerance > 0.0f) {
			r.low = std::move(q.low);
			r.high = std::move(q.high);
		}
		return r;
	}
	const proto::SessionTime t = now();
	if (auto m = shapeCoder_->observe(k.points)) {
		const std::size_t size = m->object.size();
		auto set = session_->setModel(m->id, std::move(m->object), m->priors, t);
		if (set)
			FW_LOG(Proto, info, "shape model {}: learned from {} keyframes, {} bytes in {} fragments", m->id,
			       m->trainingFrames, size, *set);
		else
			FW_LOG(Proto, warn, "shape model {}: the session cannot send it: {}", m->id, proto::toString(set.error()));
	}
	/* The newest model the receivers hold; the one before it while the newest is on its way. */
	const uint8_t current = shapeCoder_->currentId();
	const uint8_t previous = current <= 1 ? (current == 1 && shapeCoder_->stats().modelsLearned > 1 ? 255 : 0)
					      : static_cast<uint8_t>(current - 1);
	const uint8_t id = session_->modelReady(current, t) ? current : session_->modelReady(previous, t) ? previous : 0;
	return shapeCoder_->code(frame, k.points, id);
}

void SenderDaemon::lingerAfterEnd()
{
	const bool passDone = !session_->running() || session_->stats().texturePasses > 0;
	if (!passDone && Clock::now() - endedAt_ < kTextureFinishLimit) {
		frameTimer_.expires_after(std::chrono::milliseconds(100));
		frameTimer_.async_wait([this](const std::error_code &ec) {
			if (!ec)
				lingerAfterEnd();
		});
		return;
	}
	if (!passDone)
		FW_LOG(Proto, warn, "the base texture's first pass did not finish within {} s of the input's end",
		       std::chrono::duration_cast<std::chrono::seconds>(kTextureFinishLimit).count());
	frameTimer_.expires_after(std::chrono::milliseconds(static_cast<int64_t>(config_.lingerSeconds * 1000)));
	frameTimer_.async_wait([this](const std::error_code &ec) {
		if (!ec)
			finishWhenByeFits();
	});
}

/*
 * The end of the input can wait for the rate: the BYEs keep to --max-kbps
 * too. At most kByeWait: a link too thin for SESSION repeats and BYEs in one
 * second would never have room.
 */
void SenderDaemon::finishWhenByeFits()
{
	const proto::SessionTime t = now();
	if (!byeWaitSince_)
		byeWaitSince_ = t;
	const proto::SessionTime at = session_->running() ? session_->byeReady(kByeCopies, t) : t;
	if (at <= t || at - *byeWaitSince_ > kByeWait) {
		finish("end of input");
		return;
	}
	frameTimer_.expires_after(std::chrono::duration_cast<std::chrono::microseconds>(at - t) + std::chrono::milliseconds(1));
	frameTimer_.async_wait([this](const std::error_code &ec) {
		if (!ec)
			finishWhenByeFits();
	});
}

void SenderDaemon::finish(const char *why)
{
	if (finished_)
		return;
	FW_LOG(Net, info, "stopping ({}): {} frames, {} keyframes, {} without a face", why, frameIndex_, keyframes_,
	       facesMissing_);
	if (session_ && session_->running()) {
		/* BYE three times, 20 ms apart: a lost BYE only delays a receiver's exit. */
		auto last = session_->stop(now(), proto::ByeReason::Normal, kByeCopies);
		/* Keyframes still held go before it, once. */
		std::vector<proto::Outgoing> bye;
		for (auto &o : last)
			if (o.type == proto::MessageType::Bye)
				bye.push_back(o);
		sendAll(std::move(last));
		for (unsigned i = 1; i < kByeCopies; ++i) {
			auto t = std::make_shared<asio::steady_timer>(io_, std::chrono::milliseconds(20 * i));
			t->async_wait([this, t, bye](const std::error_code &) { sendAll(bye); });
		}
	}
	finished_ = true;
	frameTimer_.cancel();
	pollTimer_.cancel();
	statsTimer_.cancel();
	signals_.cancel();
	auto t = std::make_shared<asio::steady_timer>(io_, std::chrono::milliseconds(80));
	t->async_wait([this, t](const std::error_code &) {
		link_->close();
	});
}

/* Where the link went over the interval: --max-kbps's split, UDP/IP headers included. */
std::string SenderDaemon::formatLinkSplit(const proto::SenderStats::LinkSplit &now,
					  const proto::SenderStats::LinkSplit &before, double seconds) const
{
	const auto kbps = [seconds](uint64_t a, uint64_t b) { return seconds > 0 ? double(a - b) * 8 / 1000 / seconds : 0.0; };
	const auto &s = session_->stats();
	return fmt::format("{:.2f} of {} kbit/s: keyframes {:.2f}, texture {:.2f}, model {:.2f}, repairs {:.2f}, control {:.2f}; "
			   "busiest second so far {:.2f}; keyframes waited for their share {} times, {} dropped",
			   kbps(now.total(), before.total()), config_.maxKbps, kbps(now.keyframes, before.keyframes),
			   kbps(now.texture, before.texture), kbps(now.model, before.model),
			   kbps(now.repairs, before.repairs), kbps(now.control, before.control),
			   double(s.maxWindowBytes) * 8 / 1000, s.keyframesShareLimited, s.keyframesDropped);
}

nlohmann::json SenderDaemon::linkSplitJson() const
{
	const auto &s = session_->stats();
	const auto &l = s.split;
	return { { "max_kbps", config_.maxKbps },
		 { "busiest_second_kbps", double(s.maxWindowBytes) * 8 / 1000 },
		 { "max_delay_ms", std::chrono::duration_cast<std::chrono::milliseconds>(sessionConfig_.maxDelay).count() },
		 { "keyframe_share", session_->keyframeShare() },
		 { "keyframes_share_limited", s.keyframesShareLimited },
		 { "bytes", { { "keyframes", l.keyframes }, { "texture", l.texture }, { "model", l.model },
			      { "repairs", l.repairs }, { "control", l.control }, { "total", l.total() } } } };
}

void SenderDaemon::writeStats()
{
	if (config_.statsJson.empty() || !session_)
		return;
	const auto &s = session_->stats();
	nlohmann::json j;
	j["session_id"] = fmt::format("{:08x}", sessionConfig_.sessionId);
	/* When it was written, on the daemon's own clock: snapshots of a long call are compared by it. */
	j["elapsed_s"] = std::chrono::duration<double>(Clock::now() - start_).count();
	j["frames"] = frameIndex_;
	j["last_frame"] = lastAnalysed_ ? nlohmann::json(*lastAnalysed_) : nlohmann::json(nullptr);
	/* A camera's frames that analysis was too slow for (the newest one always wins). */
	j["frames_dropped"] = live_ ? live_->droppedFrames() : cameraDrops_;
	j["first_frame"] = firstAnalysed_ ? nlohmann::json(*firstAnalysed_) : nlohmann::json(nullptr);
	j["source_waits"] = waits_;
	j["faces_missing"] = facesMissing_;
	j["keyframes"] = keyframes_;
	j["sent"] = proto::trafficJson(s.sent);
	j["received"] = proto::trafficJson(s.received);
	j["repairs_in_pass"] = s.repairsInPass;
	j["requests_in_pass"] = s.requestsInPass;
	j["redundancy"] = { { "now", s.redundancy }, { "most", config_.redundancy }, { "changes", s.redundancyChanges },
			    { "reported_loss", s.reportedLoss } };
	j["intra_period"] = s.intraPeriod;
	j["operating_point"] = operatingPointName(config_.operatingPoint);
	j["max_kbps"] = config_.maxKbps;
	j["max_window_bytes"] = s.maxWindowBytes;
	j["link_split"] = linkSplitJson();
	j["texture"] = { { "bytes", textureBytes_ }, { "width", textureSize_.width }, { "height", textureSize_.height },
			 { "quality", textureQuality_ }, { "format", common::toString(textureCodec_) },
			 { "layers", textureLayers_ }, { "first_layer_bytes", textureFirstLayer_ },
			 { "first_layer_format", common::toString(textureFirstCodec_) },
			 { "crop", textureCrop_.empty() ? nlohmann::json(nullptr)
							: nlohmann::json{ textureCrop_.x, textureCrop_.y, textureCrop_.width,
									  textureCrop_.height } } };
	j["malformed"] = s.malformed;
	j["refused"] = s.refused;
	/* docs/protocol.md, "Threats and what stops them": the handshake and the 3x budget at work. */
	j["handshake"] = { { "handshakes", s.handshakes }, { "challenges_sent", s.challengesSent },
			   { "amplification_limited", s.amplificationLimited },
			   { "intra_requests_ignored", s.intraRequestsIgnored }, { "peers", s.peers },
			   { "handshaken_peers", s.handshakenPeers } };
	j["repairs_sent"] = s.repairsSent;
	j["repairs_capped"] = s.repairsCapped;
	j["sequence_repairs"] = { { "datagrams", s.sequenceRepairs }, { "records", s.sequenceRepairRecords },
				  { "capped", s.sequenceRepairsCapped }, { "unknown", s.sequenceRepairsUnknown } };
	j["keyframes_dropped"] = s.keyframesDropped;
	j["texture_passes"] = s.texturePasses;
	j["texture_repeats_skipped"] = s.textureRepeatsSkipped;
	j["max_keyframe_delay_ms"] = static_cast<double>(s.maxKeyframeDelay.count()) / 1000.0;
	j["wire_version"] = sessionConfig_.wireVersion;
	if (shapeCoder_) {
		const ShapeModelCoderStats &m = shapeCoder_->stats();
		j["shape_model"] = { { "models_learned", m.modelsLearned }, { "learn_failures", m.learnFailures },
				     { "model_records", m.modelRecords }, { "residual_records", m.residualRecords },
				     { "residual_points", m.residualPoints }, { "fit_failures", m.fitFailures },
				     { "current_id", shapeCoder_->currentId() }, { "models_set", s.modelsSet },
				     { "model_passes", s.modelPasses }, { "model_repairs_sent", s.modelRepairsSent } };
	}
	const auto &kp = s.keyframeParts;
	const uint64_t kd = s.sent.byType[static_cast<int>(proto::MessageType::Keyframe)].datagrams;
	j["keyframe_parts"] = { { "datagrams", kd }, { "udp_ip", kd * sessionConfig_.ipHeaderSize },
				{ "header", kp.header }, { "fixed", kp.fixed }, { "new_records", kp.newRecords },
				{ "redundant_records", kp.redundant } };
	j["secure_open_errors"] = openErrors_;
	j["link"] = { { "datagrams_sent", link_->counters().datagramsSent },
		      { "wire_bytes_sent", link_->counters().wireBytesSent },
		      { "send_errors", link_->counters().sendErrors } };
	if (!common::writeFileAtomically(config_.statsJson, j.dump(2) + "\n")) {
		uint64_t held = 0;
		if (statsErrorLog_.allow(Clock::now(), held))
			FW_LOG(Net, warn, "--stats-json {}: cannot write it", config_.statsJson);
	}
}

void SenderDaemon::scheduleStats()
{
	if (config_.statsIntervalSeconds <= 0)
		return;
	statsTimer_.expires_after(std::chrono::milliseconds(static_cast<int64_t>(config_.statsIntervalSeconds * 1000)));
	statsTimer_.async_wait([this](const std::error_code &ec) {
		if (ec || finished_ || !session_)
			return;
		const auto &s = session_->stats();
		const auto t = Clock::now();
		const double secs = std::chrono::duration<double>(t - lastStatsAt_).count();
		FW_LOG(Net, info, "stats: out {}; in {}; frames {:.1f}/s, keyframes {} (+{}), {} without a face; "
				   "repairs {} (capped {}); keyframes dropped by the rate limit {}; peers {} ({} handshaken){}",
		       proto::formatTrafficRates(s.sent, lastOut_, secs), proto::formatTrafficRates(s.received, lastIn_, secs),
		       secs > 0 ? static_cast<double>(frameIndex_ - lastFrames_) / secs : 0.0, keyframes_,
		       keyframes_ - lastKeyframes_, facesMissing_, s.repairsSent, s.repairsCapped, s.keyframesDropped,
		       s.peers, s.handshakenPeers,
		       live_ ? fmt::format("; camera frames dropped {}", live_->droppedFrames()) : std::string());
		if (config_.maxKbps > 0)
			FW_LOG(Net, info, "link: {}", formatLinkSplit(s.split, lastSplit_, secs));
		lastSplit_ = s.split;
		lastOut_ = s.sent;
		lastIn_ = s.received;
		lastFrames_ = frameIndex_;
		lastKeyframes_ = keyframes_;
		lastStatsAt_ = t;
		/* The file too, for whoever watches a long call (it is also written at the end). */
		writeStats();
		scheduleStats();
	});
}

int SenderDaemon::run()
{
	if (int rc = setUp(); rc != kSenderExitOk)
		return rc;
	signals_.async_wait([this](const std::error_code &ec, int sig) {
		if (!ec)
			finish(sig == SIGINT ? "SIGINT" : "SIGTERM");
	});
	/* TCP connects in the background: the first frame (and the texture) waits for it, up to 5 s. */
	auto waitLink = std::make_shared<std::function<void(int)>>();
	*waitLink = [this, waitLink](int triesLeft) {
		if (finished_)
			return;
		if (link_->connected() || triesLeft == 0) {
			if (!link_->connected())
				FW_LOG(Net, warn, "{}: not connected yet, sending anyway", config_.dest);
			nextFrameAt_ = Clock::now();
			onFrameTick();
			return;
		}
		frameTimer_.expires_after(std::chrono::milliseconds(20));
		frameTimer_.async_wait([waitLink, triesLeft](const std::error_code &ec) {
			if (!ec)
				(*waitLink)(triesLeft - 1);
		});
	};
	asio::post(io_, [waitLink] { (*waitLink)(250); });
	scheduleStats();
	io_.run();
	*waitLink = nullptr;
	writeStats();
	return exitCode_;
}

} /* namespace */

int runSenderDaemon(const SenderDaemonConfig &config)
{
	SenderDaemon daemon(config);
	return daemon.run();
}

} /* namespace facewire::sender */
