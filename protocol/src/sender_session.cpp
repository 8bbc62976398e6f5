/* SPDX-License-Identifier: MIT */
/* Sender session: SESSION repeats, redundant keyframes, paced texture, guarded repairs. */
#include "facewire/protocol/sender_session.h"

#include "facewire/protocol/keyframe_coding.h"

#include <algorithm>
#include <cmath>

namespace facewire::protocol {

namespace {

constexpr SessionTime kRateWindow = std::chrono::seconds(1);
/*
 * Texture fragments leave room for this many keyframe datagrams beyond the
 * priority traffic of the last second: it covers a keyframe larger than the
 * ones that leave the window (intra ones, noisier records).
 */
constexpr std::size_t kKeyframeHeadroom = 1;
/* Assumed size of one record until full-sized keyframe datagrams were sent (an intra one is ~150). */
constexpr std::size_t kAssumedRecordSize = 100;
/* Smallest automatic fragment: below this, headers dominate. */
constexpr uint16_t kMinAutoFragment = 64;

/* Reported loss below which the second redundant record is dropped (a loss every 50 datagrams). */
constexpr double kLowLoss = 0.02;

} /* namespace */

SenderSession::SenderSession(const SenderConfig &config)
	: config_(config),
	  encoder_(KeyframeEncoderConfig{ kSchemeDlib68Iris2Points, config.intraPeriod, config.redundancy })
{
}

Result<SessionParams, EncodeError> SenderSession::start(const SessionParams &params, std::vector<uint8_t> texture,
							SessionTime now)
{
	if (config_.redundancy == 0 || config_.redundancy > kMaxRecords)
		return unexpected(EncodeError::BadValue);
	uint16_t fragmentSize = config_.fragmentSize;
	if (fragmentSize == 0) {
		fragmentSize = kMaxFragmentPayload;
		if (limited()) {
			/*
			 * An eighth of a second's budget: a fragment never holds keyframes
			 * back long, and small ones fill the room keyframes leave in the
			 * one-second window more closely (at 16 kbit/s: 207 bytes).
			 */
			const double eighth = bytesPerSecond() / 8 - double(config_.ipHeaderSize + kOverhead + kFragmentHeaderSize);
			fragmentSize = static_cast<uint16_t>(std::clamp<double>(eighth, kMinAutoFragment, kMaxFragmentPayload));
		}
	}
	auto fragmenter = TextureFragmenter::create(std::move(texture), params.textureCodec, fragmentSize);
	if (!fragmenter)
		return unexpected(fragmenter.error());

	SessionParams p = params;
	fragmenter->describe(p);
	/* Checks every field exactly as a receiver will. */
	auto probe = encodeDatagram({ 0, config_.sessionId, 0 }, Message{ p });
	if (!probe)
		return unexpected(probe.error());

	params_ = p;
	texture_ = std::move(*fragmenter);
	encoder_.reset();
	encoder_.setRedundancy(config_.redundancy);
	stats_.redundancy = config_.redundancy;
	lowLossSince_ = kNever;
	keyframes_.clear();
	peers_.clear();
	window_.clear();
	windowSum_ = 0;
	priorityWindowSum_ = 0;
	started_ = now;
	sequence_ = 0;
	running_ = true;
	nextSession_ = now;
	lastSent_ = now;
	passIndex_ = 0;
	nextPass_ = kNever;
	refilled_ = now;
	tokens_ = limited() ? double(kMaxDatagramSize + config_.ipHeaderSize) : 0;
	return p;
}

Result<std::size_t, EncodeError> SenderSession::pushKeyframe(const KeyframeRecord &record, SessionTime now)
{
	if (!running_)
		return unexpected(EncodeError::BadOrder);
	auto m = encoder_.encode(record);
	if (!m)
		return unexpected(m.error());
	lastFrame_ = record.frame;
	if (record.frame == params_.baseFrame)
		baseKeyframe_ = KeyframeMessage{ params_.pointCount, { codeIntra(record) } };
	keyframes_.push_back({ std::move(*m), now });
	/* The newest datagram repeats redundancy - 1 of the dropped ones. */
	while (keyframes_.size() > std::max<std::size_t>(config_.keyframeQueue, 1)) {
		keyframes_.pop_front();
		stats_.keyframesDropped++;
	}
	return keyframes_.size();
}

/* ---- pacing ------------------------------------------------------------- */

void SenderSession::refill(SessionTime now)
{
	if (!limited())
		return;
	const double depth = std::max(double(kMaxDatagramSize + config_.ipHeaderSize), bytesPerSecond() / 10);
	const double dt = std::chrono::duration<double>(now - refilled_).count();
	if (dt > 0)
		tokens_ = std::min(depth, tokens_ + dt * bytesPerSecond());
	refilled_ = std::max(refilled_, now);
}

std::size_t SenderSession::windowBytes(SessionTime now)
{
	while (!window_.empty() && window_.front().sent + kRateWindow <= now) {
		windowSum_ -= window_.front().size;
		if (window_.front().priority)
			priorityWindowSum_ -= window_.front().size;
		window_.pop_front();
	}
	return windowSum_;
}

/* Keyframes and control messages: only the hard one-second limit applies. */
bool SenderSession::priorityFits(std::size_t size, SessionTime now)
{
	if (!limited())
		return true;
	return double(windowBytes(now) + size) <= bytesPerSecond();
}

/*
 * Texture: tokens in the bucket, and room left for the next second's keyframes.
 * A fragment sent now stays in the window for a whole second, and every
 * keyframe pushed in that second must still fit beside it. The priority bytes
 * of the last second are the estimate of the next one's, so texture in the
 * window, plus that, plus the headroom must stay within the budget: texture
 * only ever gets what keyframes and control messages leave.
 */
bool SenderSession::textureFits(std::size_t size, SessionTime now)
{
	if (!limited())
		return true;
	refill(now);
	/*
	 * Headroom for one keyframe beyond the estimate: a typical one (the
	 * mean so far), not the largest intra one; a keyframe that finds no
	 * room waits a few milliseconds in the queue, inside the receiver's
	 * jitter allowance. Before the first, a guess.
	 */
	const double assumed = double(kOverhead + kKeyframeBodyFixedSize + config_.redundancy * kAssumedRecordSize);
	const double keyframe = (keyframesSized_ ? meanKeyframeSize_ : assumed) + double(config_.ipHeaderSize);
	const std::size_t total = windowBytes(now);
	const double texture = double(total - priorityWindowSum_);
	/*
	 * In the first second the window holds only part of a second of
	 * keyframes: scale it up, or texture fills the young window and the
	 * keyframes of the rest of that second find it full.
	 */
	const double seen = std::chrono::duration<double>(std::min(kRateWindow, now - started_)).count();
	const double reserve = double(priorityWindowSum_) / std::max(seen, 0.05) + double(kKeyframeHeadroom) * keyframe;
	return tokens_ >= double(size) && double(total + size) <= bytesPerSecond() &&
	       texture + double(size) + reserve <= bytesPerSecond();
}

void SenderSession::charge(std::size_t size, bool priority, SessionTime now)
{
	if (!limited())
		return;
	refill(now);
	tokens_ -= double(size);
	(void)windowBytes(now);
	window_.push_back({ now, size, priority });
	windowSum_ += size;
	if (priority)
		priorityWindowSum_ += size;
	stats_.maxWindowBytes = std::max(stats_.maxWindowBytes, windowSum_);
}

/* ---- output ------------------------------------------------------------- */

std::optional<Outgoing> SenderSession::encode(const Message &message, std::optional<PeerId> to)
{
	auto bytes = encodeDatagram({ 0, config_.sessionId, sequence_ }, message);
	if (!bytes)
		return std::nullopt;
	return Outgoing{ std::move(*bytes), to, messageType(message) };
}

void SenderSession::emit(std::vector<Outgoing> &out, Outgoing o, SessionTime now)
{
	sequence_++;
	lastSent_ = now;
	charge(o.bytes.size() + config_.ipHeaderSize, o.type != MessageType::BaseTexture, now);
	stats_.sent.add(o.type, o.bytes.size(), config_.ipHeaderSize);
	out.push_back(std::move(o));
}

std::vector<Outgoing> SenderSession::poll(SessionTime now)
{
	std::vector<Outgoing> out;
	if (!running_)
		return out;
	expirePeers(now);
	const std::size_t hdr = config_.ipHeaderSize;

	/* SESSION first: nothing else means anything to a receiver without it. */
	if (now >= nextSession_) {
		auto o = encode(Message{ params_ }, std::nullopt);
		if (o && priorityFits(o->bytes.size() + hdr, now)) {
			emit(out, std::move(*o), now);
			lastSession_ = now;
			nextSession_ = now + (stats_.handshakenPeers > 0 ? config_.sessionRepeatHandshaken : config_.sessionRepeat);
		}
	}

	while (!keyframes_.empty()) {
		auto o = encode(Message{ keyframes_.front().message }, std::nullopt);
		if (!o) {
			keyframes_.pop_front();
			continue;
		}
		if (!priorityFits(o->bytes.size() + hdr, now))
			break;
		lastKeyframeSize_ = std::max(lastKeyframeSize_, o->bytes.size());
		keyframesSized_++;
		meanKeyframeSize_ += (double(o->bytes.size()) - meanKeyframeSize_) / double(std::min<uint64_t>(keyframesSized_, 64));
		stats_.maxKeyframeDelay = std::max(stats_.maxKeyframeDelay, now - keyframes_.front().pushed);
		stats_.keyframesSent++;
		keyframes_.pop_front();
		emit(out, std::move(*o), now);
	}

	for (auto &[id, p] : peers_) {
		if (!p.wantSession || now - p.lastSessionReply < config_.minSessionGap)
			continue;
		auto o = encode(Message{ params_ }, id);
		if (!o || !priorityFits(o->bytes.size() + hdr, now))
			break;
		p.wantSession = false;
		p.lastSessionReply = now;
		emit(out, std::move(*o), now);
		/* A receiver that asks for SESSION joined late: it needs the base frame's points too. */
		if (baseKeyframe_)
			if (auto k = encode(Message{ *baseKeyframe_ }, id); k && priorityFits(k->bytes.size() + hdr, now))
				emit(out, std::move(*k), now);
		/* ... and the capture clock, rather than wait up to clockReportInterval for it. */
		if (clockTime_ != 0)
			if (auto c = encode(Message{ heartbeat() }, id); c && priorityFits(c->bytes.size() + hdr, now))
				emit(out, std::move(*c), now);
	}

	/* Repairs before the stream pass: somebody is waiting for them. */
	bool blocked = false;
	for (auto &[id, p] : peers_) {
		while (!p.repairQueue.empty()) {
			const uint16_t index = p.repairQueue.front();
			auto o = encode(Message{ texture_->fragment(index) }, id);
			if (!o || !textureFits(o->bytes.size() + hdr, now)) {
				blocked = true;
				break;
			}
			p.repairQueue.pop_front();
			p.queued[index] = false;
			stats_.repairsSent++;
			emit(out, std::move(*o), now);
		}
		if (blocked)
			break;
	}

	if (!passIndex_ && now >= nextPass_) {
		passIndex_ = 0;
		/*
		 * A texture is useless without the feature vector it was taken at:
		 * each repeated pass carries the base frame's keyframe again (intra),
		 * for receivers that joined after it went by.
		 */
		if (baseKeyframe_ && stats_.texturePasses > 0)
			if (auto k = encode(Message{ *baseKeyframe_ }, std::nullopt); k && priorityFits(k->bytes.size() + hdr, now))
				emit(out, std::move(*k), now);
	}
	while (!blocked && passIndex_) {
		auto o = encode(Message{ texture_->fragment(*passIndex_) }, std::nullopt);
		if (!o || !textureFits(o->bytes.size() + hdr, now))
			break;
		emit(out, std::move(*o), now);
		if (++*passIndex_ == texture_->fragmentCount()) {
			passIndex_.reset();
			stats_.texturePasses++;
			nextPass_ = config_.textureRepeat.count() > 0 ? now + config_.textureRepeat : kNever;
		}
	}

	const bool silent = config_.heartbeatInterval.count() > 0 && now - lastSent_ >= config_.heartbeatInterval;
	const bool clockDue = clockTime_ != 0 && config_.clockReportInterval.count() > 0 &&
			      (now - lastClockReport_ >= config_.clockReportInterval ||
			       (clockSlipped_ && now - lastClockReport_ >= config_.clockSlipInterval));
	if (silent || clockDue) {
		auto o = encode(Message{ heartbeat() }, std::nullopt);
		if (o && priorityFits(o->bytes.size() + hdr, now)) {
			emit(out, std::move(*o), now);
			if (clockTime_ != 0) {
				lastClockReport_ = now;
				clockSlipped_ = false;
			}
		}
	}
	return out;
}

std::vector<Outgoing> SenderSession::stop(SessionTime now, ByeReason reason)
{
	std::vector<Outgoing> out;
	if (!running_)
		return out;
	/* BYE is not paced: it is tiny and the last thing sent. */
	auto o = encode(Message{ Bye{ lastFrame_, reason } }, std::nullopt);
	if (o)
		emit(out, std::move(*o), now);
	running_ = false;
	keyframes_.clear();
	peers_.clear();
	return out;
}

SessionTime SenderSession::nextWakeup() const
{
	if (!running_)
		return kNever;
	SessionTime t = nextSession_;
	if (config_.heartbeatInterval.count() > 0)
		t = std::min(t, lastSent_ + config_.heartbeatInterval);
	if (clockTime_ != 0 && config_.clockReportInterval.count() > 0)
		t = std::min(t, lastClockReport_ + (clockSlipped_ ? config_.clockSlipInterval : config_.clockReportInterval));
	t = std::min(t, nextPass_);
	bool pending = !keyframes_.empty() || passIndex_.has_value();
	for (const auto &[id, p] : peers_)
		pending = pending || !p.repairQueue.empty() || p.wantSession;
	if (pending) {
		/* Blocked by the rate: when tokens have come back or the window moved on. */
		SessionTime when = refilled_ + std::chrono::milliseconds(5);
		if (!window_.empty())
			when = std::min(when, window_.front().sent + kRateWindow);
		if (!limited())
			when = refilled_;
		t = std::min(t, when);
	}
	return t;
}

/* ---- peers -------------------------------------------------------------- */

void SenderSession::onLossReport(Peer &p, const Heartbeat &h, SessionTime now)
{
	/* A restarted receiver counts from 0 again: take its numbers as the new baseline. */
	if (p.reported && h.datagrams >= p.lastDatagrams) {
		const uint32_t got = h.datagrams - p.lastDatagrams;
		/* The lost count can shrink when a late datagram fills a gap. */
		const uint32_t lost = h.lost > p.lastLost ? h.lost - p.lastLost : 0;
		if (got + lost > 0) {
			const double sample = static_cast<double>(lost) / static_cast<double>(got + lost);
			p.loss = p.measured ? 0.7 * p.loss + 0.3 * sample : sample;
			p.measured = true;
		}
	}
	p.reported = true;
	p.hasTexture = (h.state & kStateTextureComplete) != 0;
	p.lastDatagrams = h.datagrams;
	p.lastLost = h.lost;
	adaptRedundancy(now);
}

void SenderSession::adaptRedundancy(SessionTime now)
{
	if (!config_.adaptiveRedundancy)
		return;
	bool any = false, anyTexture = false;
	double worst = 0;
	for (const auto &[id, peer] : peers_)
		if (peer.handshaken && peer.measured) {
			any = true;
			anyTexture = anyTexture || peer.hasTexture;
			worst = std::max(worst, peer.loss);
		}
	stats_.reportedLoss = worst;
	const unsigned most = config_.redundancy;
	/*
	 * Start-up on a clean link: while no receiver has the texture it shows
	 * nothing, and the keyframes it gets now only come out late, once the
	 * texture is in. One record each leaves the texture the most room; a
	 * loss then costs a hold until an intra keyframe, in that backlog.
	 */
	if (any && !anyTexture && worst < kLowLoss) {
		if (encoder_.redundancy() != 1) {
			encoder_.setRedundancy(1);
			stats_.redundancyChanges++;
		}
		lowLossSince_ = kNever;
		stats_.redundancy = 1;
		return;
	}
	/*
	 * Never below 2: with one record a single loss breaks the predictive
	 * chain until an intra keyframe comes, a visible hold; two records make
	 * single losses free for a fraction of the cost of three.
	 */
	const unsigned target = !any || worst >= kLowLoss ? most : std::min(2u, most);
	const unsigned current = encoder_.redundancy();
	if (target >= current) {
		lowLossSince_ = kNever;
		if (target > current) {
			encoder_.setRedundancy(target);
			stats_.redundancyChanges++;
		}
	} else {
		if (lowLossSince_ == kNever)
			lowLossSince_ = now;
		if (now - lowLossSince_ >= config_.redundancyHold) {
			encoder_.setRedundancy(target);
			stats_.redundancyChanges++;
			lowLossSince_ = kNever;
		}
	}
	stats_.redundancy = encoder_.redundancy();
}

/* A sender HEARTBEAT: liveness, and the capture clock once there is one. */
Heartbeat SenderSession::heartbeat() const
{
	Heartbeat h;
	h.role = PeerRole::Sender;
	h.lastFrame = lastFrame_;
	h.datagrams = sequence_;
	h.clockFrame = clockFrame_;
	h.clockTime = clockTime_;
	return h;
}

void SenderSession::setCaptureClock(uint32_t frame, uint64_t wallMicros, bool slipped)
{
	clockFrame_ = frame;
	clockTime_ = wallMicros;
	clockSlipped_ = clockSlipped_ || slipped;
}

SenderSession::Peer *SenderSession::peer(PeerId id, SessionTime now)
{
	auto it = peers_.find(id);
	if (it == peers_.end()) {
		if (peers_.size() >= config_.maxPeers) {
			/* Make room by the stalest peer that has not proved anything. */
			auto victim = peers_.end();
			for (auto i = peers_.begin(); i != peers_.end(); ++i)
				if (!i->second.handshaken && (victim == peers_.end() || i->second.lastSeen < victim->second.lastSeen))
					victim = i;
			if (victim == peers_.end())
				return nullptr;
			peers_.erase(victim);
		}
		it = peers_.emplace(id, Peer{}).first;
		it->second.handshaken = config_.authenticatedLink;
		it->second.repairsSince = now;
		it->second.repairs.assign(texture_->fragmentCount(), 0);
		it->second.queued.assign(texture_->fragmentCount(), false);
	}
	it->second.lastSeen = now;
	return &it->second;
}

void SenderSession::expirePeers(SessionTime now)
{
	std::size_t handshaken = 0;
	bool forgot = false;
	for (auto it = peers_.begin(); it != peers_.end();) {
		if (now - it->second.lastSeen > config_.peerTimeout) {
			forgot = forgot || it->second.reported;
			it = peers_.erase(it);
			continue;
		}
		handshaken += it->second.handshaken;
		++it;
	}
	stats_.peers = peers_.size();
	stats_.handshakenPeers = handshaken;
	/* Nobody reports any more: back to full redundancy. */
	if (forgot)
		adaptRedundancy(now);
}

void SenderSession::queueRepair(Peer &p, uint16_t index, SessionTime now)
{
	if (index >= p.repairs.size() || p.queued[index])
		return;
	/* A handshaken peer sees the stream: the running pass brings it this fragment anyway. */
	if (passIndex_ && index >= *passIndex_) {
		stats_.repairsInPass++;
		return;
	}
	if (now - p.repairsSince >= config_.repairWindow) {
		std::fill(p.repairs.begin(), p.repairs.end(), 0);
		p.repairsSince = now;
	}
	if (p.repairs[index] >= config_.maxRepairsPerFragment) {
		stats_.repairsCapped++;
		return;
	}
	p.repairs[index]++;
	p.queued[index] = true;
	p.repairQueue.push_back(index);
}

void SenderSession::onDatagram(PeerId from, std::span<const uint8_t> bytes, SessionTime now)
{
	auto d = decodeDatagram(bytes);
	if (!d) {
		stats_.malformed++;
		stats_.received.add(MessageType{ 0 }, bytes.size(), config_.ipHeaderSize);
		return;
	}
	const MessageType type = messageType(d->message);
	stats_.received.add(type, bytes.size(), config_.ipHeaderSize);
	if (!running_ || d->header.session != config_.sessionId) {
		stats_.wrongSession++;
		return;
	}
	if (type != MessageType::Heartbeat && type != MessageType::Nack && type != MessageType::Request) {
		stats_.unexpected++;
		return;
	}

	Peer *p = peer(from, now);
	if (!p) {
		stats_.refused++;
		return;
	}

	if (auto *h = std::get_if<Heartbeat>(&d->message)) {
		if (h->role != PeerRole::Receiver) {
			stats_.unexpected++;
			return;
		}
		/* Only a peer that sees the stream knows a sequence number we sent lately. */
		const uint32_t behind = sequence_ - h->echoSequence;
		if (sequence_ != 0 && behind >= 1 && behind <= config_.handshakeEchoWindow)
			p->handshaken = true;
		/* Loss reports count only from peers that proved they see the stream. */
		if (p->handshaken)
			onLossReport(*p, *h, now);
		return;
	}

	if (auto *q = std::get_if<Request>(&d->message)) {
		if (!p->handshaken) {
			/*
			 * No reply to an unproven address. A SESSION request only
			 * brings the stream's next repeat forward, to the stream's own
			 * destination, at most once per minSessionGap.
			 */
			stats_.refused++;
			if (q->what & kRequestSession)
				nextSession_ = std::min(nextSession_, std::max(now, lastSession_ + config_.minSessionGap));
			return;
		}
		if (q->what & kRequestSession)
			p->wantSession = true;
		if (q->what & kRequestTexture)
			for (uint16_t i = 0; i < texture_->fragmentCount(); i++)
				queueRepair(*p, i, now);
		if (q->what & kRequestIntra)
			encoder_.forceIntra();
		return;
	}

	const Nack &n = std::get<Nack>(d->message);
	if (!p->handshaken) {
		stats_.refused++;
		return;
	}
	if (n.fragmentCount != texture_->fragmentCount()) {
		stats_.wrongSession++;
		return;
	}
	for (const NackRange &r : n.ranges)
		for (uint32_t i = r.first; i < uint32_t{ r.first } + r.length; i++)
			queueRepair(*p, static_cast<uint16_t>(i), now);
}

} /* namespace facewire::protocol */
