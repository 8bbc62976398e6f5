/* SPDX-License-Identifier: MIT */
/* Sender session: SESSION repeats, redundant keyframes, paced texture, guarded repairs. */
#include "facewire/protocol/sender_session.h"

#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/keyframe_coding.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <tuple>

namespace facewire::protocol {

namespace {

constexpr SessionTime kRateWindow = std::chrono::seconds(1);
/*
 * Texture fragments leave room for this many keyframe datagrams beyond the
 * priority traffic of the last second: it covers a keyframe larger than the
 * ones that leave the window (intra ones, noisier records).
 */
constexpr std::size_t kKeyframeHeadroom = 1;
/*
 * Keyframes wait behind a coarse texture layer at most this long from the
 * session's start: that layer is sized to arrive in about 1.5 s, and one
 * that takes longer (a link slower than configured) must not stall them.
 */
constexpr SessionTime kCoarseFirstLimit = std::chrono::seconds(3);
/* Assumed size of one record until full-sized keyframe datagrams were sent (an intra one is ~150). */
constexpr std::size_t kAssumedRecordSize = 100;
/* The least of the window keyframes keep beside a pass, however thin the link (SenderSession::keyframeShare). */
constexpr double kLeastKeyframeShare = 0.25;
/*
 * What SESSION repeats, HEARTBEATs and clock reports take of a second on a
 * thin link once a receiver answers (about 0.2 kbit/s): the room a texture
 * fragment leaves them beside the keyframes' share.
 */
constexpr std::size_t kControlSlack = 25;
/*
 * Smallest automatic fragment: below this, headers dominate (41 bytes of
 * UDP/IP, v2 header and fragment header each; at 64 bytes they were 39% of
 * a 4 kbit/s texture on the wire).
 */
constexpr uint16_t kMinAutoFragment = 200;

/* Reported loss below which the second redundant record is dropped (a loss every 50 datagrams). */
constexpr double kLowLoss = 0.02;
/* Up to this loss repairs keep chains whole, and periodic intra records may stretch (adaptIntraPeriod). */
constexpr double kRepairedLoss = 0.05;
/* Datagrams a loss sample must cover. */
constexpr uint32_t kMinLossSample = 16;
constexpr std::size_t kMaxUnicastLog = 4096;

} /* namespace */

SenderSession::SenderSession(const SenderConfig &config)
	: config_(config),
	  encoder_(KeyframeEncoderConfig{ kSchemeDlib68Iris2Points, config.intraPeriod, config.redundancy,
					  config.wireVersion == kVersion2 ? config.prediction : PointPrediction::Chain })
{
	stats_.intraPeriod = config.intraPeriod;
}

Result<SessionParams, EncodeError> SenderSession::start(const SessionParams &params, std::vector<uint8_t> texture,
							SessionTime now)
{
	if (config_.redundancy == 0 || config_.redundancy > kMaxRecords)
		return unexpected(EncodeError::BadValue);
	uint16_t fragmentSize = config_.fragmentSize;
	if (fragmentSize == 0) {
		/* Sealing grows each datagram: a sealed fragment stays within the 1200 bytes. */
		const double most = double(kMaxFragmentPayload - std::min<std::size_t>(config_.sealGrowth, 512));
		fragmentSize = static_cast<uint16_t>(most);
		if (limited()) {
			/*
			 * An eighth of a second's budget: a fragment never holds keyframes
			 * back long, and small ones fill the room keyframes leave in the
			 * one-second window more closely (at 16 kbit/s: 207 bytes).
			 */
			const double eighth = bytesPerSecond() / 8 - double(config_.ipHeaderSize + kOverhead + kFragmentHeaderSize);
			/*
			 * The floor, but never more on the wire than the window keeps
			 * from keyframes beside a pass (or half of it), less the control
			 * messages' slack: on a thin link a fragment is a large part of a
			 * second (176 bytes at 4 kbit/s, 51 at 2).
			 */
			const double rest = (config_.keyframeShare < 1 ? 1 - config_.keyframeShare : 0.5) * bytesPerSecond() -
					    double(kControlSlack);
			const double floor = std::clamp<double>(
				rest - double(config_.ipHeaderSize + kOverhead + kFragmentHeaderSize + config_.sealGrowth), 32,
				kMinAutoFragment);
			fragmentSize = static_cast<uint16_t>(std::clamp<double>(eighth, floor, most));
			/*
			 * A layered texture's coarse layer in fragments of its own, as
			 * near that size as divide it evenly: its last one carries
			 * little of the next layer, which would only delay it.
			 */
			if (params.textureLayers > 1 && params.layerEnd[0] > 0) {
				const uint32_t coarse = params.layerEnd[0];
				const uint32_t pieces = (coarse + fragmentSize - 1) / fragmentSize;
				const uint32_t even = (coarse + pieces - 1) / pieces;
				/*
				 * Two pieces or more: each at least half the size it had.
				 * One: only if not below the floor, or a tiny coarse layer
				 * would cut the whole texture small.
				 */
				if (pieces >= 2 || even >= floor)
					fragmentSize = static_cast<uint16_t>(even);
			}
		}
	}
	auto fragmenter = TextureFragmenter::create(std::move(texture), params.textureCodec, fragmentSize);
	if (!fragmenter)
		return unexpected(fragmenter.error());

	if (config_.wireVersion != kVersion && config_.wireVersion != kVersion2)
		return unexpected(EncodeError::BadValue);
	SessionParams p = params;
	fragmenter->describe(p);
	if (config_.wireVersion == kVersion2) {
		/* The receiver's playout must wait for keyframes held this long. */
		const auto delay = std::chrono::ceil<std::chrono::milliseconds>(config_.maxDelay).count();
		if (delay < 0 || delay > kMaxDelayMs)
			return unexpected(EncodeError::BadValue);
		p.maxDelayMs = static_cast<uint16_t>(delay);
	}
	/* Checks every field exactly as a receiver will. */
	auto probe = encodeDatagram(header(MessageType::Session, 0, now), Message{ p });
	if (!probe)
		return unexpected(probe.error());

	params_ = p;
	texture_ = std::move(*fragmenter);
	encoder_.reset();
	encoder_.setRedundancy(config_.redundancy);
	stats_.redundancy = config_.redundancy;
	/* No peer has reported in this session yet. */
	encoder_.setIntraPeriod(config_.intraPeriod);
	stats_.intraPeriod = config_.intraPeriod;
	lowLossSince_ = kNever;
	keyframes_.clear();
	sentGroups_.clear();
	peers_.clear();
	window_.clear();
	windowSum_ = 0;
	priorityWindowSum_ = 0;
	keyframeWindowSum_ = 0;
	keyframesShareBlocked_ = false;
	keyframeRetry_ = SessionTime{ INT64_MIN / 2 };
	keyframeWaiting_ = 0;
	started_ = now;
	keyframeShareRefilled_ = now;
	keyframeTokens_ = keyframeShare() * bytesPerSecond();
	sequence_ = config_.initialSequence;
	datagramsSent_ = 0;
	unicasts_.clear();
	unprovenTokens_[0] = unprovenTokens_[1] = double(kOverhead + kHeartbeatBodySize + config_.ipHeaderSize);
	unprovenRefilled_ = now;
	lastIntra_ = SessionTime{ INT64_MIN / 2 };
	running_ = true;
	lastLong_ = SessionTime{ INT64_MIN / 2 };
	nextSession_ = now;
	lastSent_ = now;
	passIndex_ = 0;
	nextPass_ = kNever;
	model_.reset();
	modelId_ = previousModelId_ = 0;
	previousReady_ = false;
	directory_ = {};
	modelPassIndex_.reset();
	nextModelPass_ = modelPassEnded_ = kNever;
	modelSessionSent_ = false;
	refilled_ = now;
	tokens_ = limited() ? double(kMaxDatagramSize + config_.ipHeaderSize) : 0;
	/* The base frame's keyframe comes right after start(): the headroom holds from the first second. */
	lastKeyframePushed_ = now;
	return p;
}

Result<std::size_t, EncodeError> SenderSession::pushKeyframe(const KeyframeRecord &record, SessionTime now,
							   std::optional<SessionTime> sendBy)
{
	if (!running_)
		return unexpected(EncodeError::BadOrder);
	if (const auto error = encoder_.check(record))
		return unexpected(*error);
	if (!keyframes_.empty() && record.frame <= keyframes_.back().record.frame)
		return unexpected(EncodeError::BadOrder);
	lastFrame_ = record.frame;
	lastKeyframePushed_ = now;
	KeyframeRecord kept = record;
	if (record.frame == params_.baseFrame) {
		/* The repeats carry it intra: the stream must carry the same codes, whatever its coding. */
		kept.low.clear();
		kept.high.clear();
		baseKeyframe_ = KeyframeMessage{ params_.pointCount, { codeIntra(kept) } };
	}
	SessionTime due = now + config_.maxDelay;
	if (sendBy) {
		/* max(): a v1 config's maxDelay is not range-checked, and clamp needs lo <= hi. */
		const SessionTime cap = std::max(now, due + lookaheadTime());
		due = std::clamp(*sendBy, now, cap);
	}
	keyframes_.push_back({ std::move(kept), now, due });
	while (keyframes_.size() > std::max<std::size_t>(config_.keyframeQueue, 1)) {
		keyframes_.erase(keyframes_.begin() + static_cast<std::ptrdiff_t>(thinningVictim()));
		stats_.keyframesDropped++;
	}
	return keyframes_.size();
}

/*
 * The receiver interpolates across a dropped keyframe, so the cheapest to
 * drop is the one nearest (worst point, in coordinate units) to the line
 * between its neighbours at its frame: the one before it queued, or the
 * last one coded. The newest has no neighbour after it yet and stays; so
 * does a first keyframe with nothing before it (it starts the track).
 */
std::size_t SenderSession::thinningVictim() const
{
	/* None to weigh (two queued, nothing coded): the first starts the track and goes first; the newer one waits for it no longer. */
	std::size_t victim = keyframes_.size() - 1;
	double least = std::numeric_limits<double>::infinity();
	for (std::size_t i = 0; i + 1 < keyframes_.size(); i++) {
		const KeyframeRecord *before = i > 0 ? &keyframes_[i - 1].record
						     : encoder_.last() ? &*encoder_.last() : nullptr;
		if (!before)
			continue;
		const KeyframeRecord &at = keyframes_[i].record;
		const KeyframeRecord &after = keyframes_[i + 1].record;
		const double t = double(at.frame - before->frame) / double(after.frame - before->frame);
		double worst = 0;
		for (std::size_t c = 0; c + 1 < at.coords.size(); c += 2) {
			const double dx = before->coords[c] + t * (after.coords[c] - before->coords[c]) - at.coords[c];
			const double dy = before->coords[c + 1] + t * (after.coords[c + 1] - before->coords[c + 1]) -
					  at.coords[c + 1];
			worst = std::max(worst, dx * dx + dy * dy);
		}
		if (worst < least) {
			least = worst;
			victim = i;
		}
	}
	return victim;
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
		if (window_.front().keyframe)
			keyframeWindowSum_ -= window_.front().size;
		window_.pop_front();
	}
	return windowSum_;
}

/* Keyframes and control messages: only the hard one-second limit applies. */
bool SenderSession::priorityFits(std::size_t size, SessionTime now)
{
	if (!limited())
		return true;
	return double(windowBytes(now) + size + stopReserve_) <= bytesPerSecond();
}

bool SenderSession::passWaiting() const
{
	if (passIndex_ || modelPassIndex_)
		return true;
	for (const auto &[id, p] : peers_)
		if (!p.repairQueue.empty() || !p.modelRepairQueue.empty())
			return true;
	return false;
}

/*
 * The stream's keyframes: the hard limit, and beside a pass their share of
 * the link, so that the pass is not starved by a keyframe stream as fast as
 * the link (the backlog waits, goes in one datagram, and is thinned). The
 * share is a bucket filled at keyframeShare() of the rate, one second deep;
 * a datagram needs its size in it, or a full bucket if it is bigger (it then
 * leaves a debt the next ones wait for): a keyframe larger than the share
 * still goes, as often as the share allows.
 */
bool SenderSession::shareApplies() const
{
	return limited() && keyframeShare() < 1 && passWaiting();
}

/* The bucket fills with time whether or not anything tries it (found measuring: a debt never repaid while the window was full). */
double SenderSession::keyframeTokensAt(SessionTime now) const
{
	const double rate = keyframeShare() * bytesPerSecond();
	const double dt = std::chrono::duration<double>(now - keyframeShareRefilled_).count();
	return dt > 0 ? std::min(rate, keyframeTokens_ + dt * rate) : keyframeTokens_;
}

void SenderSession::refillKeyframeShare(SessionTime now)
{
	keyframeTokens_ = keyframeTokensAt(now);
	keyframeShareRefilled_ = std::max(keyframeShareRefilled_, now);
}

bool SenderSession::keyframeFits(std::size_t size, SessionTime now)
{
	if (!shareApplies())
		return priorityFits(size, now);
	refillKeyframeShare(now);
	const bool share = keyframeTokens_ >= std::min(double(size), keyframeShare() * bytesPerSecond());
	if (!priorityFits(size, now))
		return false;
	if (share)
		return true;
	if (!keyframesShareBlocked_)
		stats_.keyframesShareLimited++;
	keyframesShareBlocked_ = true;
	return false;
}

/* The most a keyframe datagram can ever be given at once: the window, or beside a pass the share's full bucket. */
double SenderSession::bestRoom() const
{
	if (!limited())
		return std::numeric_limits<double>::infinity();
	return shareApplies() ? keyframeShare() * bytesPerSecond() : bytesPerSecond();
}

/* When the share's bucket holds `size` (or is full, for a bigger datagram); now when it does or no share applies. */
SessionTime SenderSession::keyframeShareReady(std::size_t size, SessionTime now) const
{
	if (!shareApplies())
		return now;
	const double rate = keyframeShare() * bytesPerSecond();
	const double need = std::min(double(size), rate) - keyframeTokensAt(now);
	if (need <= 0)
		return now;
	return now + std::chrono::duration_cast<SessionTime>(std::chrono::duration<double>(need / rate)) +
	       std::chrono::milliseconds(1);
}

/*
 * keyframeShare, but never so much that the rest of the window cannot hold
 * one texture fragment and the control messages' slack: the automatic
 * fragment is sized to fit, a larger one set by hand lowers the share (a
 * quarter at the least).
 */
double SenderSession::keyframeShare() const
{
	if (!limited() || config_.keyframeShare >= 1)
		return 1;
	const double fragment = double(params_.fragmentSize + kOverhead + kFragmentHeaderSize + config_.sealGrowth +
				       config_.ipHeaderSize);
	const double control = double(kControlSlack);
	/* A fragment the window can never hold (a fragment size set by hand): the share would only hold keyframes back. */
	if (fragment + control > bytesPerSecond())
		return 1;
	const double room = 1 - (fragment + control) / bytesPerSecond();
	return std::clamp(std::min(config_.keyframeShare, room), kLeastKeyframeShare, 1.0);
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
	/* The headroom is for the next keyframe: none while none come (the face lost, the input over). */
	const bool flowing = now - lastKeyframePushed_ < kRateWindow;
	double reserve = double(priorityWindowSum_) / std::max(seen, 0.05) +
			 (flowing ? double(kKeyframeHeadroom) * keyframe : 0.0);
	/* Keyframes keep to their share beside a pass: the reserve need not hold more of them. */
	if (keyframeShare() < 1)
		reserve = std::min(reserve, double(priorityWindowSum_ - keyframeWindowSum_) / std::max(seen, 0.05) +
						    keyframeShare() * bytesPerSecond());
	/*
	 * A keyframe datagram that waits for room only (its share allows it):
	 * the texture does not take that room first, or small fragments keep
	 * filling every gap a larger datagram would need.
	 */
	const std::size_t waiting = keyframeWaiting_ && !keyframes_.empty() && keyframeShareReady(keyframeWaiting_, now) <= now ? keyframeWaiting_ : 0;
	return tokens_ >= double(size) && double(total + size + waiting) <= bytesPerSecond() &&
	       texture + double(size) + reserve <= bytesPerSecond();
}

void SenderSession::charge(std::size_t size, bool priority, bool keyframe, SessionTime now)
{
	if (!limited())
		return;
	refill(now);
	tokens_ -= double(size);
	(void)windowBytes(now);
	window_.push_back({ now, size, priority, keyframe });
	windowSum_ += size;
	if (priority)
		priorityWindowSum_ += size;
	if (keyframe)
		keyframeWindowSum_ += size;
	stats_.maxWindowBytes = std::max(stats_.maxWindowBytes, windowSum_);
}

/* ---- output ------------------------------------------------------------- */

DatagramHeader SenderSession::header(MessageType type, uint32_t sequence, SessionTime now) const
{
	if (config_.wireVersion != kVersion2)
		return { 0, config_.sessionId, sequence, kVersion };
	uint8_t flags = config_.wireCrc ? kFlagCrc : 0;
	/*
	 * Long at first too: a receiver that missed the SESSION tracks the
	 * stream from any long datagram and keeps what comes before its SESSION,
	 * but drops short ones it cannot name. So until the destination answers
	 * (it has the session), or for the first seconds to a group.
	 */
	const bool established = now - started_ >= config_.longHeaderStart &&
				 (config_.groupDestination || !destination_ || destinationAnswers());
	if (type == MessageType::Session || type == MessageType::Heartbeat || type == MessageType::Bye ||
	    !established || now - lastLong_ >= config_.longHeaderInterval)
		flags |= kFlagLong;
	return { flags, config_.sessionId, sequence, kVersion2 };
}

SenderSession::SendVerdict SenderSession::trySend(std::vector<Outgoing> &out, const Message &message,
						  std::optional<PeerId> to, Lane lane, SessionTime now)
{
	if (lane != Lane::Unpaced && exhausted())
		return SendVerdict::Exhausted;
	const MessageType type = messageType(message);
	const DatagramHeader h = header(type, sequence_, now);
	auto bytes = encodeDatagram(h, message, &directory_);
	if (!bytes)
		return SendVerdict::EncodeFailed;
	lastTriedSize_ = bytes->size();
	const std::size_t sealed = bytes->size() + (type == MessageType::Session ? config_.sessionSealGrowth : config_.sealGrowth);
	const std::size_t wire = sealed + config_.ipHeaderSize;
	if ((lane == Lane::Priority && !priorityFits(wire, now)) || (lane == Lane::Keyframe && !keyframeFits(wire, now)) ||
	    (lane == Lane::Texture && !textureFits(wire, now)))
		return SendVerdict::RateLimited;
	/* The stream destination is configured, not claimed: only return traffic needs a proven address. */
	Peer *p = nullptr;
	if (to) {
		auto it = peers_.find(*to);
		if (it == peers_.end())
			return SendVerdict::Amplification;
		p = &it->second;
		if (!p->budget.allows(sealed)) {
			stats_.amplificationLimited++;
			return SendVerdict::Amplification;
		}
		if (limited() && !p->budget.validated()) {
			/*
			 * Strangers share a small slice of a thin link, however many
			 * they are; the configured destination has a slice of its own
			 * (a forger of its address can spend only that one).
			 */
			const double rate = config_.unprovenShare * bytesPerSecond();
			const double depth = std::max(double(kOverhead + kHeartbeatBodySize + config_.ipHeaderSize), rate);
			const double dt = std::max(std::chrono::duration<double>(now - unprovenRefilled_).count(), 0.0);
			for (double &t : unprovenTokens_)
				t = std::min(depth, t + dt * rate);
			unprovenRefilled_ = std::max(unprovenRefilled_, now);
			double &tokens = unprovenTokens_[destination_ == *to ? 1 : 0];
			if (tokens < double(wire)) {
				stats_.unprovenLimited++;
				return SendVerdict::UnprovenShare;
			}
			tokens -= double(wire);
		}
		p->budget.onSent(sealed);
		/* A few seconds of them is all a report can reach back to (reports come every second or so). */
		if (unicasts_.size() >= kMaxUnicastLog)
			unicasts_.pop_front();
		unicasts_.push_back({ datagramsSent_, *to });
	}
	sequence_++;
	datagramsSent_++;
	lastSent_ = now;
	if (!h.shortForm())
		lastLong_ = now;
	charge(wire, type != MessageType::BaseTexture, lane == Lane::Keyframe, now);
	if (lane == Lane::Keyframe && shareApplies())
		keyframeTokens_ -= double(wire);
	switch (type) {
	case MessageType::Keyframe:
		(to ? stats_.split.repairs : stats_.split.keyframes) += wire;
		break;
	case MessageType::BaseTexture:
		(to ? stats_.split.repairs : stats_.split.texture) += wire;
		break;
	case MessageType::ShapeModel:
		(to ? stats_.split.repairs : stats_.split.model) += wire;
		break;
	default:
		stats_.split.control += wire;
		break;
	}
	stats_.sent.add(type, bytes->size(), config_.ipHeaderSize);
	out.push_back(Outgoing{ std::move(*bytes), to, type });
	return SendVerdict::Sent;
}

bool SenderSession::coarseLayerPending(SessionTime now) const
{
	if (!limited() || params_.textureLayers < 2 || stats_.texturePasses > 0 || now - started_ >= kCoarseFirstLimit)
		return false;
	return !passIndex_ || *passIndex_ <= coarseLastFragment();
}

uint32_t SenderSession::coarseLastFragment() const
{
	return params_.textureLayers < 2 ? 0 : (params_.layerEnd[0] - 1) / params_.fragmentSize;
}

std::vector<Outgoing> SenderSession::poll(SessionTime now)
{
	std::vector<Outgoing> out;
	if (!running_)
		return out;
	lastPoll_ = std::max(lastPoll_, now);
	expirePeers(now);
	/* The rate's wake-ups count from this poll: one that found the link full is not asked again at once. */
	refill(now);

	/*
	 * A receiver shows nothing before a texture: on a rated link the coarse
	 * layer of a layered one goes first, keyframes after the session's
	 * first (the base frame's, which maps it) waiting behind it, and no
	 * SESSION repeat to a destination that answers (it holds the SESSION).
	 */
	const bool coarseFirst = coarseLayerPending(now);
	if (now >= nextSession_ && coarseFirst && destinationHoldsSession())
		nextSession_ = now + config_.sessionRepeat;

	/*
	 * A keyframe datagram that waits for room goes before a SESSION repeat
	 * (which then slips by up to a second): on a link whose window a repeat
	 * and that datagram cannot share, the repeat falling due each time the
	 * last one left would keep it out for good, and the texture behind it.
	 */
	if (keyframeWaiting_ > 0 && lastSession_ > SessionTime{ INT64_MIN / 2 } && !coarseFirst &&
	    keyframesDue(now))
		sendHeldKeyframes(out, now, Lane::Keyframe);

	/* SESSION first: nothing else means anything to a receiver without it. */
	const uint32_t sessionSequence = sequence_;
	if (now >= nextSession_ && trySend(out, Message{ params_ }, std::nullopt, Lane::Priority, now) == SendVerdict::Sent) {
		lastSession_ = now;
		if (modelId_ != 0 && !modelSessionSent_) {
			modelSessionSent_ = true;
			modelSessionSequence_ = sessionSequence;
		}
		/* Known destination: only its answering counts (a stranger's handshake says nothing of it). */
		const bool answered = destination_ ? destinationAnswers() : stats_.handshakenPeers > 0;
		lastSessionWireBytes_ = out.back().bytes.size() + config_.ipHeaderSize + config_.sessionSealGrowth;
		nextSession_ = now + sessionRepeatGap(answered ? config_.sessionRepeatHandshaken : config_.sessionRepeat,
						      lastSessionWireBytes_);
	}

	/* Behind a coarse layer only the session's first record goes (the base frame's, which maps it), alone and at once. */
	if (coarseFirst && stats_.keyframesSent == 0 && !keyframes_.empty())
		sendHeldKeyframes(out, now, Lane::Keyframe, 1);
	else if (keyframesDue(now) && !coarseFirst)
		sendHeldKeyframes(out, now, Lane::Keyframe);

	/* Keyframes a peer lost: behind the stream's new ones, ahead of everything else. */
	sendSequenceRepairs(out, now);

	/*
	 * Challenge replies: our token for the peer's address, and its own
	 * challenge back. Small (one HEARTBEAT for one), within its 3x budget.
	 */
	for (const PeerId id : challengeOrder(now)) {
		Peer &p = peers_.at(id);
		/* The destination has the SESSION and waits for the coarse layer more than for its handshake. */
		if (coarseFirst && destination_ == id && p.reportsSession)
			continue;
		Heartbeat h = heartbeat();
		h.challenge = pathToken(config_.tokenKey, id, config_.sessionId);
		h.response = p.challenge;
		const SendVerdict v = trySend(out, Message{ h }, id, Lane::Priority, now);
		/* The link is full: the rest wait their turn, in order. */
		if (v == SendVerdict::RateLimited)
			break;
		/*
		 * Its share is spent: it waits, keeping its place. The destination
		 * comes first and has a share of its own; behind it every peer is a
		 * stranger drawing on the one share, so the rest wait too.
		 */
		if (v == SendVerdict::UnprovenShare) {
			if (destination_ == id)
				continue;
			break;
		}
		/* Sent, or over its own budget: either way this challenge is answered or forfeit. */
		p.wantChallengeReply = false;
		p.lastChallengeReply = now;
		if (v == SendVerdict::Sent)
			stats_.challengesSent++;
	}

	for (auto &[id, p] : peers_) {
		if (!p.wantSession || now - p.lastSessionReply < config_.minSessionGap)
			continue;
		const uint32_t replySequence = sequence_;
		if (trySend(out, Message{ params_ }, id, Lane::Priority, now) != SendVerdict::Sent)
			break;
		if (modelId_ != 0 && !modelSessionSent_) {
			modelSessionSent_ = true;
			modelSessionSequence_ = replySequence;
		}
		p.wantSession = false;
		p.lastSessionReply = now;
		/* A receiver that asks for SESSION joined late: it needs the base frame's points too. */
		if (baseKeyframe_)
			(void)sendBaseKeyframe(out, id, now);
		/* ... and the capture clock, rather than wait up to clockReportInterval for it. */
		if (clockTime_ != 0)
			(void)trySend(out, Message{ heartbeat() }, id, Lane::Priority, now);
	}

	/*
	 * Whoever asks for texture fragments joined late or lost some: the
	 * texture is useless without the base frame's points, and with the
	 * repeats skipped (the destination answers) no pass brings them. Once
	 * a second per peer at most.
	 */
	for (auto &[id, p] : peers_) {
		if (!p.wantBase || !baseKeyframe_ || now - p.lastBaseSent < std::chrono::seconds(1))
			continue;
		if (sendBaseKeyframe(out, id, now) != SendVerdict::Sent)
			break;
		p.wantBase = false;
		p.baseSent = true;
		p.lastBaseSent = now;
	}

	/* Repairs before the stream pass: somebody is waiting for them. */
	bool blocked = false;
	for (auto &[id, p] : peers_) {
		while (!p.repairQueue.empty()) {
			const uint16_t index = p.repairQueue.front();
			/* The destination's pass has yet to reach it: that sends it anyway (a thin link's receiver asks early). */
			if (passIndex_ && index >= *passIndex_ && destination_ == id) {
				p.repairQueue.pop_front();
				p.queued[index] = false;
				continue;
			}
			const bool coarse = coarseLayerPending(now) && index <= coarseLastFragment();
			if (trySend(out, Message{ texture_->fragment(index) }, id, coarse ? Lane::Priority : Lane::Texture, now) !=
			    SendVerdict::Sent) {
				blocked = true;
				break;
			}
			p.repairQueue.pop_front();
			p.queued[index] = false;
			stats_.repairsSent++;
		}
		if (blocked)
			break;
	}

	if (!passIndex_ && now >= nextPass_ && stats_.texturePasses > 0 && destinationAnswers()) {
		/* A repeat nobody needs: the destination would have asked. Look again after another interval. */
		stats_.textureRepeatsSkipped++;
		nextPass_ = config_.textureRepeat.count() > 0 ? now + config_.textureRepeat : kNever;
	}
	if (!passIndex_ && now >= nextPass_) {
		passIndex_ = 0;
		/*
		 * A texture is useless without the feature vector it was taken at:
		 * each repeated pass carries the base frame's keyframe again (intra),
		 * for receivers that joined after it went by.
		 */
		if (baseKeyframe_ && stats_.texturePasses > 0)
			(void)sendBaseKeyframe(out, std::nullopt, now);
	}
	while (!blocked && passIndex_) {
		/* The coarse layer's fragments with the keyframes' priority: only the hard one-second limit. */
		const Lane lane = coarseLayerPending(now) ? Lane::Priority : Lane::Texture;
		if (trySend(out, Message{ texture_->fragment(*passIndex_) }, std::nullopt, lane, now) != SendVerdict::Sent) {
			blocked = true;
			break;
		}
		if (++*passIndex_ == texture_->fragmentCount()) {
			passIndex_.reset();
			stats_.texturePasses++;
			nextPass_ = config_.textureRepeat.count() > 0 ? now + config_.textureRepeat : kNever;
		}
	}
	if (model_)
		sendModel(out, blocked, now);

	const bool silent = config_.heartbeatInterval.count() > 0 && now - lastSent_ >= config_.heartbeatInterval;
	/* The clock report is for latency figures: it waits for a coarse layer too. */
	const bool clockDue = clockTime_ != 0 && config_.clockReportInterval.count() > 0 &&
			      (now - lastClockReport_ >= clockInterval() ||
			       (clockSlipped_ && now - lastClockReport_ >= slipInterval())) &&
			      !coarseLayerPending(now);
	if ((silent || clockDue) && trySend(out, Message{ heartbeat() }, std::nullopt, Lane::Priority, now) == SendVerdict::Sent &&
	    clockTime_ != 0) {
		lastClockReport_ = now;
		clockSlipped_ = false;
	}
	return out;
}

/* Held long enough (at once without maxDelay), or enough held that the next would not fit beside their redundancy. */
bool SenderSession::keyframesDue(SessionTime now) const
{
	if (keyframes_.empty())
		return false;
	return now >= heldDue() || keyframes_.size() >= holdLimit();
}

SessionTime SenderSession::heldDue() const
{
	SessionTime due = kNever;
	for (const auto &k : keyframes_)
		due = std::min(due, k.due);
	return due;
}

/* The lookahead's frames at the session's frame rate: what a receiver's playout delay holds beyond maxDelay. */
SessionTime SenderSession::lookaheadTime() const
{
	if (params_.frameRateNum == 0 || params_.frameRateDen == 0)
		return SessionTime{ 0 };
	return std::chrono::duration_cast<SessionTime>(std::chrono::duration<double>(
		double(params_.lookahead) * params_.frameRateDen / params_.frameRateNum));
}

/*
 * The held keyframes in one datagram, newest first, then the new records of
 * the datagrams before it while they fit (records and size): what one lost
 * datagram held arrives with the next.
 */
void SenderSession::sendHeldKeyframes(std::vector<Outgoing> &out, SessionTime now, Lane lane, std::size_t most)
{
	/*
	 * Refused by the window, or by the share beside a pass, even one record
	 * alone: nothing changes that until an entry leaves the window or the
	 * pass ends (more records held only make the datagram bigger), so do
	 * not code them all again at every poll till then.
	 */
	if (lane == Lane::Keyframe && now < keyframeRetry_ && passWaiting() == keyframeRetryPass_)
		return;
	while (!keyframes_.empty() && most > 0) {
		/*
		 * Coded now, oldest first, each predicted from the one before it:
		 * states[i] is the encoder after the oldest i + 1, kept when those
		 * go. A record dropped before it went is then never a reference.
		 */
		KeyframeEncoder encoder = encoder_;
		std::vector<KeyframeEncoder> states;
		std::vector<CodedKeyframe> coded;
		for (std::size_t i = 0; i < std::min<std::size_t>({ keyframes_.size(), kMaxRecords, most }); i++) {
			auto m = encoder.encode(keyframes_[i].record);
			if (!m)
				break;
			coded.push_back(m->records.front());
			states.push_back(encoder);
		}
		if (coded.empty()) {
			/* pushKeyframe checked it: only a change of state since (none is known) can get here. */
			keyframes_.pop_front();
			continue;
		}
		std::vector<CodedKeyframe> redundant;
		const std::size_t groups = encoder_.redundancy() > 0 ? encoder_.redundancy() - 1 : 0;
		for (std::size_t g = 0; g < std::min(groups, sentGroups_.size()); g++)
			for (const CodedKeyframe &r : sentGroups_[g])
				if (coded.size() + redundant.size() < kMaxRecords)
					redundant.push_back(r);
		std::size_t take = coded.size();
		SendVerdict v = SendVerdict::EncodeFailed;
		const uint32_t keyframeSequence = sequence_;
		std::vector<CodedKeyframe> group;
		/*
		 * The oldest `take` held, newest first, and the redundancy. Too big
		 * for a datagram, or for what the rate has room for now: fewer of
		 * the redundancy first, then fewer held (a full backlog may be more
		 * than a thin link's whole window).
		 */
		while (take > 0) {
			group.assign(std::make_reverse_iterator(coded.begin() + static_cast<std::ptrdiff_t>(take)),
				     coded.rend());
			KeyframeMessage m{ params_.pointCount, group };
			m.records.insert(m.records.end(), redundant.begin(), redundant.end());
			lastTriedSize_ = 0;
			v = trySend(out, Message{ m }, std::nullopt, lane, now);
			if (v != SendVerdict::EncodeFailed && v != SendVerdict::RateLimited)
				break;
			/* One that fits once the window and the share's bucket have room waits for it: fewer, fuller datagrams. */
			if (v == SendVerdict::RateLimited && lane == Lane::Keyframe &&
			    double(lastTriedSize_ + config_.sealGrowth + config_.ipHeaderSize) <= bestRoom())
				break;
			if (!redundant.empty())
				redundant.pop_back();
			else if (take > 1 || v == SendVerdict::EncodeFailed)
				take--;
			else
				break;
		}
		if (v == SendVerdict::EncodeFailed) {
			/* Not even one alone: the record cannot go (it never could in v1 either). */
			keyframes_.pop_front();
			continue;
		}
		if (v == SendVerdict::RateLimited && limited() && lane != Lane::Unpaced &&
		    double(lastTriedSize_ + config_.sealGrowth + config_.ipHeaderSize) > bytesPerSecond()) {
			/* One record alone is more than the whole window (a link under ~1.7 kbit/s): it never can go. */
			keyframes_.pop_front();
			stats_.keyframesDropped++;
			keyframeRetry_ = SessionTime{ INT64_MIN / 2 };
			keyframeWaiting_ = 0;
			continue;
		}
		if (v != SendVerdict::Sent) {
			if (v == SendVerdict::RateLimited && lane == Lane::Keyframe) {
				/* When both the window and the share's bucket hold the datagram last tried. */
				const std::size_t tried = lastTriedSize_ + config_.sealGrowth + config_.ipHeaderSize;
				keyframeRetry_ = std::max(windowReady(tried, now), keyframeShareReady(tried, now));
				keyframeWaiting_ = tried;
				keyframeRetryPass_ = passWaiting();
			}
			return;
		}
		keyframesShareBlocked_ = false;
		keyframeRetry_ = SessionTime{ INT64_MIN / 2 };
		keyframeWaiting_ = 0;
		encoder_ = std::move(states[take - 1]);
		const std::size_t size = out.back().bytes.size();
		countParts(out.back().bytes, group);
		lastKeyframeSize_ = std::max(lastKeyframeSize_, size);
		keyframesSized_++;
		meanKeyframeSize_ += (double(size) - meanKeyframeSize_) / double(std::min<uint64_t>(keyframesSized_, 64));
		rememberKeyframes(keyframeSequence, group);
		sentGroups_.push_front(std::move(group));
		while (sentGroups_.size() > kMaxRecords)
			sentGroups_.pop_back();
		most -= std::min(most, take);
		for (std::size_t i = 0; i < take; i++) {
			stats_.maxKeyframeDelay = std::max(stats_.maxKeyframeDelay, now - keyframes_.front().pushed);
			stats_.keyframesSent++;
			keyframes_.pop_front();
		}
	}
}

/* The base frame's intra record again, for late joiners: all of it counts as redundancy. */
SenderSession::SendVerdict SenderSession::sendBaseKeyframe(std::vector<Outgoing> &out, std::optional<PeerId> to,
							    SessionTime now)
{
	const SendVerdict v = trySend(out, Message{ *baseKeyframe_ }, to, Lane::Priority, now);
	if (v == SendVerdict::Sent)
		countParts(out.back().bytes, {});
	return v;
}

void SenderSession::countParts(std::span<const uint8_t> sent, std::vector<CodedKeyframe> fresh)
{
	auto d = decodeDatagram(sent, {}, &directory_);
	if (!d)
		return;
	const std::size_t overhead = datagramOverhead(d->header);
	const std::size_t fixed = d->header.version == kVersion2 ? kKeyframeV2BodyFixedSize : kKeyframeBodyFixedSize;
	std::size_t alone = overhead + fixed;
	if (!fresh.empty()) {
		auto bytes = encodeDatagram(d->header, Message{ KeyframeMessage{ params_.pointCount, std::move(fresh) } },
					    &directory_);
		if (!bytes)
			return;
		alone = bytes->size();
	}
	if (alone > sent.size() || alone < overhead + fixed)
		return;
	SenderStats::KeyframeParts &k = stats_.keyframeParts;
	k.header += overhead;
	k.fixed += fixed;
	k.newRecords += alone - overhead - fixed;
	k.redundant += sent.size() - alone;
}

/* ---- sequence repair (docs/protocol.md 11.15) ---------------------------- */

void SenderSession::rememberKeyframes(uint32_t sequence, std::vector<CodedKeyframe> records)
{
	if (config_.repairHistory == 0 || config_.wireVersion != kVersion2)
		return;
	sentKeyframes_.push_back({ sequence, std::move(records), {} });
	while (sentKeyframes_.size() > config_.repairHistory)
		sentKeyframes_.pop_front();
}

void SenderSession::queueSequenceRepair(PeerId id, Peer &p, SentKeyframes &kept)
{
	const uint32_t sequence = kept.sequence;
	/* What left the history meanwhile would wait in the queue for nothing: the queue stays within the history. */
	std::erase_if(p.sequenceRepairQueue, [&](uint32_t s) { return s != sequence && !keptKeyframes(s); });
	if (std::find(p.sequenceRepairQueue.begin(), p.sequenceRepairQueue.end(), sequence) != p.sequenceRepairQueue.end())
		return;
	uint8_t &times = kept.repairs[id];
	if (times >= config_.maxSequenceRepairs) {
		stats_.sequenceRepairsCapped++;
		return;
	}
	times++;
	p.sequenceRepairQueue.push_back(sequence);
}

const SenderSession::SentKeyframes *SenderSession::keptKeyframes(uint32_t sequence) const
{
	auto it = std::find_if(sentKeyframes_.begin(), sentKeyframes_.end(),
			       [&](const SentKeyframes &k) { return k.sequence == sequence; });
	return it == sentKeyframes_.end() ? nullptr : &*it;
}

/*
 * Each peer's asked-for records in as few datagrams as fit, newest first as
 * every KEYFRAME is (the receiver resolves the oldest first, so a repaired
 * reference serves the record after it in the same datagram). A queue entry
 * leaves once its records went: nothing goes twice for one request (a
 * review found that a thin link's rate limit, stopping a datagram's records
 * midway, had them sent again and again).
 */
void SenderSession::sendSequenceRepairs(std::vector<Outgoing> &out, SessionTime now)
{
	for (auto &entry : peers_) {
		/* Named, not a structured binding: the lambda below captures it (clang before 16 cannot). */
		const PeerId id = entry.first;
		Peer &p = entry.second;
		while (!p.sequenceRepairQueue.empty()) {
			/* The records of the first `entries` queued datagrams (of the front one, those not sent yet). */
			auto recordsOf = [&](std::size_t entries) {
				std::vector<CodedKeyframe> records;
				for (std::size_t e = 0; e < entries; e++)
					if (const SentKeyframes *k = keptKeyframes(p.sequenceRepairQueue[e])) {
						/* Of the front entry, the oldest `done` went one by one already. */
						std::vector<CodedKeyframe> its = k->records;
						std::sort(its.begin(), its.end(),
							  [](const CodedKeyframe &a, const CodedKeyframe &b) { return a.frame < b.frame; });
						const std::size_t skip = e == 0 ? std::min<std::size_t>(p.sequenceRepairDone, its.size()) : 0;
						records.insert(records.end(), its.begin() + static_cast<std::ptrdiff_t>(skip), its.end());
					}
				std::sort(records.begin(), records.end(),
					  [](const CodedKeyframe &a, const CodedKeyframe &b) { return a.frame > b.frame; });
				records.erase(std::unique(records.begin(), records.end(),
							  [](const CodedKeyframe &a, const CodedKeyframe &b) { return a.frame == b.frame; }),
					      records.end());
				return records;
			};
			std::size_t entries = 0;
			for (std::size_t n = 1; n <= std::min<std::size_t>(p.sequenceRepairQueue.size(), kMaxRecords) &&
						recordsOf(n).size() <= kMaxRecords;
			     n++)
				entries = n;
			entries = std::max<std::size_t>(entries, 1);
			std::vector<CodedKeyframe> records = recordsOf(entries);
			SendVerdict v = SendVerdict::EncodeFailed;
			/* Fewer datagrams' records when they do not encode together, or do not fit the link's room now. */
			while (!records.empty()) {
				v = trySend(out, Message{ KeyframeMessage{ params_.pointCount, records } }, id, Lane::Priority, now);
				if ((v != SendVerdict::EncodeFailed && v != SendVerdict::RateLimited) || entries == 1)
					break;
				records = recordsOf(--entries);
			}
			if (v == SendVerdict::Sent) {
				countParts(out.back().bytes, {});
				stats_.sequenceRepairs++;
				stats_.sequenceRepairRecords += records.size();
			} else if (v == SendVerdict::EncodeFailed && !records.empty()) {
				/*
				 * One datagram's records that do not go together (intra ones),
				 * or one coded with priors since replaced: one at a time, the
				 * front entry remembering how far it got; what never encodes
				 * is gone.
				 */
				const KeyframeMessage one{ params_.pointCount, { records.back() } };
				const SendVerdict single = trySend(out, Message{ one }, id, Lane::Priority, now);
				if (single != SendVerdict::Sent && single != SendVerdict::EncodeFailed)
					return;
				if (single == SendVerdict::Sent) {
					countParts(out.back().bytes, {});
					stats_.sequenceRepairs++;
					stats_.sequenceRepairRecords++;
				}
				p.sequenceRepairDone++;
				if (records.size() > 1)
					continue;
			} else if (!records.empty()) {
				/* The link is full, or the peer's budget: everything waits, in order. */
				return;
			}
			p.sequenceRepairQueue.erase(p.sequenceRepairQueue.begin(),
						    p.sequenceRepairQueue.begin() + static_cast<std::ptrdiff_t>(entries));
			p.sequenceRepairDone = 0;
		}
	}
}

/* The window's bytes fall as entries expire: the first moment `size` more fits beside what is left. */
SessionTime SenderSession::windowReady(std::size_t size, SessionTime now)
{
	if (!limited())
		return now;
	std::size_t sum = windowBytes(now) + stopReserve_;
	SessionTime at = now;
	for (const auto &w : window_) {
		if (double(sum + size) <= bytesPerSecond())
			break;
		sum -= w.size;
		at = w.sent + kRateWindow;
	}
	return at;
}

SessionTime SenderSession::byeReady(unsigned copies, SessionTime now)
{
	return windowReady(byeSize(copies), now);
}

std::vector<Outgoing> SenderSession::stop(SessionTime now, ByeReason reason, unsigned copies)
{
	std::vector<Outgoing> out;
	if (!running_)
		return out;
	/*
	 * Keyframes still held go now, before the BYE that names the last of
	 * them: on a rated link as many as the window allows.
	 */
	stopReserve_ = byeSize(copies);
	sendHeldKeyframes(out, now, limited() ? Lane::Priority : Lane::Unpaced);
	stopReserve_ = 0;
	/* BYE is not paced (byeReady says when it fits): it is tiny and the last thing sent. */
	if (trySend(out, Message{ Bye{ lastFrame_, reason } }, std::nullopt, Lane::Unpaced, now) == SendVerdict::Sent)
		for (unsigned c = 1; c < copies; c++)
			charge(out.back().bytes.size() + config_.sealGrowth + config_.ipHeaderSize, true, false, now);
	running_ = false;
	/* What the window had no room for ends here. */
	stats_.keyframesDropped += keyframes_.size();
	keyframes_.clear();
	sentGroups_.clear();
	peers_.clear();
	return out;
}

SessionTime SenderSession::nextWakeup() const
{
	if (!running_)
		return kNever;
	/* Blocked by the rate: when tokens have come back or the window moved on. */
	SessionTime rateWake = refilled_ + std::chrono::milliseconds(5);
	/* The oldest entry still in the window at the last poll (older ones are gone, whether popped yet or not). */
	for (const auto &w : window_)
		if (w.sent + kRateWindow > lastPoll_) {
			rateWake = std::min(rateWake, w.sent + kRateWindow);
			break;
		}
	/*
	 * A SESSION or HEARTBEAT already due that the last poll did not send
	 * was held back by the rate: it waits for the rate's wake-up, not "now"
	 * (found with the coarse layer: a clock report behind it spun the
	 * sender for the second the window stayed full).
	 */
	const auto due = [&](SessionTime at) { return limited() && at <= lastPoll_ ? std::max(at, rateWake) : at; };
	SessionTime t = due(nextSession_);
	if (config_.heartbeatInterval.count() > 0)
		t = std::min(t, due(lastSent_ + config_.heartbeatInterval));
	/* A clock report held behind a coarse layer waits with the pass, on the rate's wake-ups. */
	if (clockTime_ != 0 && config_.clockReportInterval.count() > 0 && !coarseLayerPending(lastPoll_))
		t = std::min(t, due(lastClockReport_ + (clockSlipped_ ? slipInterval() : clockInterval())));
	/* Between passes only: during one (nextPass_ is then the past) the rate wakes it. */
	if (!passIndex_)
		t = std::min(t, nextPass_);
	/*
	 * Keyframes held for company wake the sender when their time is up;
	 * once it is (the last poll found them due), they wait only for the rate.
	 */
	bool holding = false;
	if (!keyframes_.empty() && keyframes_.size() < holdLimit()) {
		const SessionTime due = heldDue();
		holding = due > lastPoll_;
		if (holding)
			t = std::min(t, due);
	}
	bool pending = (!keyframes_.empty() && !holding) || passIndex_.has_value() || modelPassIndex_.has_value();
	/*
	 * A model pass not due yet wakes us when it is; a due one that did not
	 * start waits for the rate (pending) or, during the texture's pass, for
	 * that pass's own wake-ups. (Found in review: "now" while it waited
	 * behind the texture, a tight loop for the whole texture pass.)
	 */
	if (model_ && !modelPassIndex_) {
		if (nextModelPass_ > lastPoll_)
			t = std::min(t, nextModelPass_);
		else if (!passIndex_)
			pending = true;
	}
	for (const auto &[id, p] : peers_) {
		pending = pending || !p.repairQueue.empty() || !p.modelRepairQueue.empty() || p.wantSession ||
			  !p.sequenceRepairQueue.empty();
		/* Its gap, or the rate or its share if that is what held it back. */
		if (p.wantChallengeReply) {
			SessionTime w = p.lastChallengeReply + replyGap(p);
			if (limited()) {
				w = std::max(w, rateWake);
				if (!p.budget.validated())
					w = std::max(w, shareReady(destination_ == id ? 1 : 0));
			}
			t = std::min(t, w);
		}
	}
	if (pending)
		t = std::min(t, limited() ? rateWake : refilled_);
	return t;
}

/* ---- peers -------------------------------------------------------------- */

void SenderSession::onLossReport(PeerId id, Peer &p, const Heartbeat &h, SessionTime now)
{
	p.hasTexture = (h.state & kStateTextureComplete) != 0;
	/* The newest datagram it had seen, as a send index; a peer cannot claim one not sent yet. */
	const uint64_t echoed = std::min<uint64_t>(uint32_t(h.echoSequence - config_.initialSequence) + uint64_t(1),
						   datagramsSent_);
	/* A restarted receiver counts from 0 again: take its numbers as the new baseline. */
	if (p.reported && h.datagrams >= p.lastDatagrams) {
		const uint32_t got = h.datagrams - p.lastDatagrams;
		/* The lost count can shrink when a late datagram fills a gap. */
		uint32_t lost = h.lost > p.lastLost ? h.lost - p.lastLost : 0;
		/* Datagrams we sent to other peers took sequence numbers this one never sees. */
		const uint64_t others = unicastsBetween(p.echoedAtReport, echoed, id);
		lost = static_cast<uint32_t>(lost > others ? lost - others : 0);
		/*
		 * A sample needs enough datagrams to mean something: heartbeats
		 * come faster during a handshake, and two datagrams without a loss
		 * say nothing about a 10% link. Until then the baseline stays.
		 */
		if (got + lost < kMinLossSample) {
			adaptRedundancy(now);
			return;
		}
		const double sample = static_cast<double>(lost) / static_cast<double>(got + lost);
		p.loss = p.measured ? 0.7 * p.loss + 0.3 * sample : sample;
		p.measured = true;
	}
	p.reported = true;
	p.lastDatagrams = h.datagrams;
	p.lastLost = h.lost;
	p.echoedAtReport = echoed;
	adaptRedundancy(now);
}

bool SenderSession::destinationHoldsSession() const
{
	if (config_.groupDestination || !destination_)
		return false;
	const auto it = peers_.find(*destination_);
	return it != peers_.end() && (it->second.handshaken || it->second.reportsSession);
}

bool SenderSession::destinationAnswers() const
{
	if (config_.groupDestination || !destination_)
		return false;
	const auto it = peers_.find(*destination_);
	return it != peers_.end() && it->second.handshaken;
}

SessionTime SenderSession::clockInterval() const
{
	return destinationAnswers() ? std::max(config_.clockReportInterval, config_.clockReportIntervalAnswered)
				    : config_.clockReportInterval;
}

/*
 * A source that keeps slipping (a machine that cannot keep up) would send
 * a report every clockSlipInterval for as long as it does: an answering
 * destination gets them at most three per clockInterval.
 */
SessionTime SenderSession::slipInterval() const
{
	return destinationAnswers() ? std::max(config_.clockSlipInterval, clockInterval() / 3) : config_.clockSlipInterval;
}

/*
 * Who gets a challenge reply first when the link (or the strangers' share
 * of it) has room for only a few: the configured destination, proven
 * peers, then the strangers first come, first served (a stranger asks
 * again after a reply, so this goes round them all). Peer ids are
 * addresses: any order by id would let the strangers that happen to have
 * lower ports starve the rest for as long as they keep asking, and an
 * order by fewest replies would let fresh ports starve a member whose
 * reply was lost.
 */
std::vector<PeerId> SenderSession::challengeOrder(SessionTime now) const
{
	std::vector<PeerId> order;
	for (const auto &[id, p] : peers_)
		if (p.wantChallengeReply && now - p.lastChallengeReply >= replyGap(p))
			order.push_back(id);
	std::sort(order.begin(), order.end(), [this](PeerId a, PeerId b) {
		const Peer &pa = peers_.at(a), &pb = peers_.at(b);
		return std::tuple(destination_ != a, !pa.handshaken, pa.challengedSince, a) <
		       std::tuple(destination_ != b, !pb.handshaken, pb.challengedSince, b);
	});
	return order;
}

/* A proven address asks again only when its receiver restarted: once a second is plenty. */
SessionTime SenderSession::replyGap(const Peer &p) const
{
	return p.handshaken ? std::max<SessionTime>(config_.challengeReplyGap, std::chrono::seconds(1))
			    : config_.challengeReplyGap;
}

/* When bucket (0 strangers, 1 the destination) next holds one challenge reply. */
SessionTime SenderSession::shareReady(int bucket) const
{
	const double rate = config_.unprovenShare * bytesPerSecond();
	if (rate <= 0)
		return kNever;
	const double need = double(kOverhead + kHeartbeatBodySize + config_.sealGrowth + config_.ipHeaderSize);
	const double missing = need - unprovenTokens_[bucket];
	if (missing <= 0)
		return unprovenRefilled_;
	return unprovenRefilled_ + SessionTime(static_cast<int64_t>(std::ceil(missing / rate * 1e6)));
}

uint64_t SenderSession::unicastsBetween(uint64_t from, uint64_t to, PeerId except) const
{
	if (to <= from)
		return 0;
	const auto first = std::lower_bound(unicasts_.begin(), unicasts_.end(), from,
					    [](const Unicast &u, uint64_t i) { return u.index < i; });
	uint64_t n = 0;
	for (auto it = first; it != unicasts_.end() && it->index < to; ++it)
		n += it->to != except;
	return n;
}

/*
 * On a rated link SESSION repeats, periodic or asked for, take at most
 * sessionRepeatShare of it: at 2 kbit/s a 100-byte SESSION a second would
 * be two fifths of the link and keep the texture out.
 */
SessionTime SenderSession::sessionRepeatGap(SessionTime configured, std::size_t wireBytes) const
{
	if (!limited() || !(config_.sessionRepeatShare > 0))
		return configured;
	const double seconds = double(wireBytes) / (config_.sessionRepeatShare * bytesPerSecond());
	return std::max(configured, SessionTime(static_cast<int64_t>(std::ceil(seconds * 1e6))));
}

/*
 * Unproven askers (anyone can forge a REQUEST SESSION, and a late joiner's
 * short one names only a 16-bit tag) may bring the next repeat forward but
 * not make repeats come more often than the link's share allows.
 */
void SenderSession::bringSessionForward(SessionTime now)
{
	const SessionTime gap = sessionRepeatGap(config_.unprovenSessionGap, lastSessionWireBytes_);
	nextSession_ = std::min(nextSession_, std::max(now, lastSession_ + gap));
}

/*
 * Periodic intra records are for receivers that cannot ask for one: while
 * every handshaken one that reports repairs by sequence (and asks for an
 * intra record when that fails) and none reports 5% loss or more, they
 * come intraPeriodRepaired apart. With more loss, chains break faster than
 * the one intra record a second that REQUESTs get. A unicast destination
 * must be one of them: others' reports (anyone can handshake in plain
 * mode) never stretch what a silent destination gets.
 */
void SenderSession::adaptIntraPeriod()
{
	bool anyReported = false;
	bool allRepair = config_.repairHistory > 0 && config_.wireVersion == kVersion2 && !config_.groupDestination &&
			 config_.intraPeriodRepaired != 0;
	for (const auto &[id, peer] : peers_) {
		if (peer.handshaken && peer.reported) {
			anyReported = true;
			allRepair = allRepair && peer.repairsSequences;
		}
		if (peer.handshaken && peer.measured && peer.loss >= kRepairedLoss)
			allRepair = false;
	}
	if (destination_) {
		const auto it = peers_.find(*destination_);
		allRepair = allRepair && it != peers_.end() && it->second.handshaken && it->second.reported &&
			    it->second.repairsSequences;
	}
	const unsigned period = anyReported && allRepair ? std::max(config_.intraPeriod, config_.intraPeriodRepaired)
							 : config_.intraPeriod;
	if (config_.intraPeriod == 0)
		encoder_.setIntraPeriod(0);
	else
		encoder_.setIntraPeriod(period);
	stats_.intraPeriod = encoder_.intraPeriod();
}

void SenderSession::adaptRedundancy(SessionTime now)
{
	adaptIntraPeriod();
	if (!config_.adaptiveRedundancy)
		return;
	bool any = false, anyTexture = false, anyReported = false;
	bool allRepair = config_.repairHistory > 0 && config_.wireVersion == kVersion2;
	double worst = 0;
	for (const auto &[id, peer] : peers_) {
		/* Whoever reported at all counts here: one not measured yet must not be left out of the choice of 1. */
		if (peer.handshaken && peer.reported) {
			anyReported = true;
			allRepair = allRepair && peer.repairsSequences;
		}
		if (peer.handshaken && peer.measured) {
			any = true;
			anyTexture = anyTexture || peer.hasTexture;
			worst = std::max(worst, peer.loss);
		}
	}
	stats_.reportedLoss = worst;
	const unsigned most = config_.redundancy;
	/*
	 * Start-up on a clean link: while no receiver has the texture it shows
	 * nothing, and the keyframes it gets now only come out late, once the
	 * texture is in. One record each leaves the texture the most room; a
	 * loss then costs a hold until an intra keyframe, in that backlog.
	 */
	if (config_.groupDestination) {
		/*
		 * Members that cannot report are invisible: nobody's report may
		 * lower what they get. Reports can only ask for more than the most.
		 */
		if (encoder_.redundancy() != most) {
			encoder_.setRedundancy(most);
			stats_.redundancyChanges++;
		}
		stats_.redundancy = most;
		return;
	}
	/*
	 * Before the first loss sample (a second or two), and so on a short
	 * call most of it: receivers that repair lose nothing at one record, so
	 * start there rather than at the most; the first sample at 2% or more
	 * brings the copies back at once.
	 */
	const bool repairsFromTheStart = anyReported && allRepair && !any;
	if ((any && !anyTexture && worst < kLowLoss) || repairsFromTheStart) {
		if (encoder_.redundancy() != 1) {
			encoder_.setRedundancy(1);
			stats_.redundancyChanges++;
		}
		lowLossSince_ = kNever;
		stats_.redundancy = 1;
		return;
	}
	/*
	 * Below 2 only where every reporting peer repairs by NACK: with one
	 * record a loss breaks the predictive chain, until an intra keyframe
	 * comes (a visible hold of up to a second) or, repaired, for a round
	 * trip more than the copy in the next datagram would have taken. Two
	 * records make single losses free for a fraction of the cost of three.
	 */
	const unsigned low = allRepair ? 1u : 2u;
	const unsigned target = !any || worst >= kLowLoss ? most : std::min(low, most);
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

/* Whether `echo` is one of the last handshakeEchoWindow sequence numbers this session sent. */
bool SenderSession::echoValid(uint32_t echo) const
{
	const uint64_t behind = uint32_t(sequence_ - echo);
	return behind >= 1 && behind <= std::min<uint64_t>(config_.handshakeEchoWindow, datagramsSent_);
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
	/*
	 * A handshaken peer sees the stream: the running pass brings it this
	 * fragment anyway. This also keeps what a REQUEST texture relies on
	 * (holdsThePass): during the first pass no peer gets a fragment the
	 * pass has not sent.
	 */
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

void SenderSession::queueModelRepair(Peer &p, uint16_t index, SessionTime now)
{
	if (!model_ || index >= model_->fragmentCount())
		return;
	if (p.modelRepairs.size() != model_->fragmentCount()) {
		p.modelRepairs.assign(model_->fragmentCount(), 0);
		p.modelQueued.assign(model_->fragmentCount(), false);
		p.modelRepairQueue.clear();
	}
	if (p.modelQueued[index])
		return;
	if (modelPassIndex_ && index >= *modelPassIndex_) {
		stats_.repairsInPass++;
		return;
	}
	if (now - p.repairsSince >= config_.repairWindow) {
		std::fill(p.repairs.begin(), p.repairs.end(), 0);
		std::fill(p.modelRepairs.begin(), p.modelRepairs.end(), 0);
		p.repairsSince = now;
	}
	if (p.modelRepairs[index] >= config_.maxRepairsPerFragment) {
		stats_.repairsCapped++;
		return;
	}
	p.modelRepairs[index]++;
	p.modelQueued[index] = true;
	p.modelRepairQueue.push_back(index);
}

Result<std::size_t, EncodeError> SenderSession::setModel(uint8_t id, std::vector<uint8_t> object,
							 const ModelRecordPriors &priors, SessionTime now)
{
	const uint8_t expected = modelId_ == 0 ? 0 : (modelId_ == 255 ? 1 : static_cast<uint8_t>(modelId_ + 1));
	if (!running_ || config_.wireVersion != kVersion2 || id == 0 || (expected != 0 && id != expected) ||
	    object.empty() || object.size() > kMaxModelSize || priors.coefficients.empty())
		return unexpected(EncodeError::BadValue);
	const uint32_t crc = crc32c(object);
	const uint16_t size = static_cast<uint16_t>(object.size());
	auto fragments = TextureFragmenter::create(std::move(object), TextureCodec::Jpeg,
						   modelFragmentSize(params_.fragmentSize));
	if (!fragments)
		return unexpected(fragments.error());
	SessionParams p = params_;
	p.modelId = id;
	p.modelSize = size;
	p.modelFragments = fragments->fragmentCount();
	p.modelCrc = crc;
	if (!encodeDatagram(header(MessageType::Session, 0, now), Message{ p }))
		return unexpected(EncodeError::BadValue);

	previousReady_ = modelReady(modelId_, now);
	previousModelId_ = modelId_;
	/* The tag of the model two before is free again: at most the current and the previous are live. */
	for (uint8_t t = 0; t < kModelTags; t++)
		if (t != ModelDirectory::tagOf(previousModelId_) || previousModelId_ == 0)
			directory_.byTag[t].reset();
	directory_.byTag[ModelDirectory::tagOf(id)] = priors;
	modelId_ = id;
	model_ = std::move(*fragments);
	params_ = p;
	modelSessionSent_ = false;
	nextSession_ = now;
	modelPassIndex_.reset();
	nextModelPass_ = now;
	modelPassEnded_ = kNever;
	for (auto &[pid, peer] : peers_) {
		peer.heldModel = 0;
		peer.modelRepairs.assign(model_->fragmentCount(), 0);
		peer.modelQueued.assign(model_->fragmentCount(), false);
		peer.modelRepairQueue.clear();
	}
	stats_.modelsSet++;
	return std::size_t{ model_->fragmentCount() };
}

bool SenderSession::modelReady(uint8_t id, SessionTime now) const
{
	if (id == 0)
		return false;
	if (id == previousModelId_ && id != modelId_)
		return previousReady_;
	if (id != modelId_ || !model_)
		return false;
	std::size_t handshaken = 0;
	for (const auto &[pid, p] : peers_) {
		if (!p.handshaken)
			continue;
		handshaken++;
		if (p.heldModel != id)
			return false;
	}
	if (handshaken > 0)
		return true;
	return modelPassEnded_ != kNever && now - modelPassEnded_ >= config_.modelHold;
}

static ShapeModelFragment modelFragment(uint8_t id, const TextureFragment &f)
{
	return ShapeModelFragment{ id, f.index, f.count, f.data };
}

void SenderSession::sendModel(std::vector<Outgoing> &out, bool &blocked, SessionTime now)
{
	for (auto &[id, p] : peers_) {
		while (!blocked && !p.modelRepairQueue.empty()) {
			const uint16_t index = p.modelRepairQueue.front();
			if (trySend(out, Message{ modelFragment(modelId_, model_->fragment(index)) }, id, Lane::Texture, now) !=
			    SendVerdict::Sent) {
				blocked = true;
				break;
			}
			p.modelRepairQueue.pop_front();
			p.modelQueued[index] = false;
			stats_.modelRepairsSent++;
		}
	}
	/* The texture's pass first: a model is no use to a receiver without a picture. */
	if (blocked || passIndex_)
		return;
	if (!modelPassIndex_ && now >= nextModelPass_) {
		if (stats_.modelPasses > 0 && destinationAnswers()) {
			nextModelPass_ = config_.textureRepeat.count() > 0 ? now + config_.textureRepeat : kNever;
			return;
		}
		modelPassIndex_ = 0;
	}
	while (modelPassIndex_) {
		if (trySend(out, Message{ modelFragment(modelId_, model_->fragment(*modelPassIndex_)) }, std::nullopt,
			    Lane::Texture, now) != SendVerdict::Sent) {
			blocked = true;
			return;
		}
		if (++*modelPassIndex_ == model_->fragmentCount()) {
			modelPassIndex_.reset();
			stats_.modelPasses++;
			if (modelPassEnded_ == kNever)
				modelPassEnded_ = now;
			nextModelPass_ = config_.textureRepeat.count() > 0 ? now + config_.textureRepeat : kNever;
		}
	}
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
	/*
	 * A 16-bit tag does not name our session: the one short datagram we
	 * take is a late joiner's REQUEST SESSION, which is treated as an
	 * unproven one (bringSessionForward: the stream's next repeat, to the
	 * stream's destination, no sooner than the unproven gap allows).
	 */
	if (running_ && d->header.shortForm() && d->header.session == (config_.sessionId & kShortFieldMask) &&
	    type == MessageType::Request && (std::get<Request>(d->message).what & kRequestSession)) {
		stats_.refused++;
		bringSessionForward(now);
		return;
	}
	if (!running_ || d->header.shortForm() || d->header.session != config_.sessionId) {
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
	p->budget.onReceived(bytes.size());

	if (auto *h = std::get_if<Heartbeat>(&d->message)) {
		if (h->role != PeerRole::Receiver) {
			stats_.unexpected++;
			return;
		}
		/*
		 * A handshake takes both: an echo of a sequence number we sent
		 * lately (the peer sees the stream) and our token for its address
		 * (it receives at that address). The token goes to a peer that
		 * sees the stream and asks, within its 3x budget.
		 */
		if (!p->handshaken && echoValid(h->echoSequence)) {
			if (h->response == pathToken(config_.tokenKey, from, config_.sessionId)) {
				p->handshaken = true;
				p->budget.validate();
				stats_.handshakes++;
			} else {
				if (!p->wantChallengeReply)
					p->challengedSince = now;
				p->wantChallengeReply = true;
				p->challenge = h->challenge;
			}
		} else if (p->handshaken && h->challenge != 0 && h->challenge != p->challenge) {
			/* A handshaken peer validating our path again (a receiver restarted at the same address). */
			if (!p->wantChallengeReply)
				p->challengedSince = now;
			p->wantChallengeReply = true;
			p->baseSent = false;
			p->challenge = h->challenge;
		}
		/*
		 * Whether it holds the SESSION, from one that sees the stream: only
		 * to spare a thin link the repeat while the coarse layer goes.
		 */
		if (echoValid(h->echoSequence))
			p->reportsSession = (h->state & kStateHasSession) != 0;
		/* Loss reports count only from peers that proved themselves. */
		if (p->handshaken) {
			p->repairsSequences = (h->state & kStateSequenceRepair) != 0;
			/*
			 * Only with its token: the count lets a REQUEST skip its resend,
			 * and a forger of the peer's address (plain mode) must not be able
			 * to deny it repairs. Receivers send the token in every HEARTBEAT.
			 */
			if (h->response == pathToken(config_.tokenKey, from, config_.sessionId))
				p->fragmentsHeld = h->fragmentsHeld;
			onLossReport(from, *p, *h, now);
		}
		/*
		 * Its model bit speaks of the model its SESSION names: of ours only
		 * once it has seen our first SESSION that names it.
		 */
		if (p->handshaken && modelId_ != 0 && modelSessionSent_ &&
		    static_cast<int32_t>(h->echoSequence - modelSessionSequence_) >= 0)
			p->heldModel = (h->state & kStateHasModel) ? modelId_ : 0;
		return;
	}

	if (auto *q = std::get_if<Request>(&d->message)) {
		if (!p->handshaken) {
			/*
			 * No reply to an unproven address. A SESSION request only
			 * brings the stream's next repeat forward, to the stream's own
			 * destination (bringSessionForward).
			 */
			stats_.refused++;
			if (q->what & kRequestSession)
				bringSessionForward(now);
			return;
		}
		if (q->what & kRequestSession)
			p->wantSession = true;
		if (q->what & kRequestTexture) {
			/*
			 * During the first pass everything a peer holds came from it
			 * (a repair is only of what the pass sent), so one that holds as
			 * many fragments as the pass has sent holds them all: on a thin
			 * link its REQUEST means the pass was slow, and the pass brings
			 * the rest. Resending what it holds would only take the pass's
			 * room. A count too low (an old HEARTBEAT) resends, as before.
			 */
			const bool holdsThePass = passIndex_ && stats_.texturePasses == 0 && p->fragmentsHeld >= *passIndex_;
			if (holdsThePass)
				stats_.requestsInPass++;
			for (uint16_t i = 0; i < texture_->fragmentCount() && !holdsThePass; i++)
				queueRepair(*p, i, now);
			p->wantBase = true;
		}
		if ((q->what & kRequestModel) && model_)
			for (uint16_t i = 0; i < model_->fragmentCount(); i++)
				queueModelRepair(*p, i, now);
		if (q->what & kRequestIntra) {
			/* However many receivers ask, at most one intra record per gap. */
			if (now - lastIntra_ >= config_.intraRequestGap) {
				encoder_.forceIntra();
				lastIntra_ = now;
			} else {
				stats_.intraRequestsIgnored++;
			}
		}
		return;
	}

	const Nack &n = std::get<Nack>(d->message);
	if (!p->handshaken) {
		stats_.refused++;
		return;
	}
	if (n.object == kNackModel && model_ && n.fragmentCount == model_->fragmentCount()) {
		for (const NackRange &r : n.ranges)
			for (uint32_t i = r.first; i < uint32_t{ r.first } + r.length; i++)
				queueModelRepair(*p, static_cast<uint16_t>(i), now);
		return;
	}
	if (n.object == kNackSequence && config_.repairHistory > 0 && config_.wireVersion == kVersion2) {
		/* The base's low 16 bits, taken as the nearest number at or before what we sent last. */
		const uint32_t base = extend16(n.fragmentCount, sequence_ - 0x8000u);
		/*
		 * The kept datagrams that fall in a range, oldest first: the work is
		 * the history times the ranges, not the 2^16 numbers a NACK can name
		 * (a review measured 1.5 ms a NACK walking them).
		 */
		uint64_t named = 0, kept = 0;
		for (const NackRange &r : n.ranges)
			named += r.length;
		for (SentKeyframes &k : sentKeyframes_) {
			const uint32_t offset = k.sequence - base;
			if (offset > 0xffff)
				continue;
			const bool in = std::any_of(n.ranges.begin(), n.ranges.end(), [&](const NackRange &r) {
				return offset >= r.first && offset < uint32_t{ r.first } + r.length;
			});
			if (in) {
				kept++;
				queueSequenceRepair(from, *p, k);
			}
		}
		/* Not KEYFRAME datagrams (texture, SESSION, heartbeats, others' repairs), or too old to keep. */
		stats_.sequenceRepairsUnknown += named - kept;
		return;
	}
	/* Model NACKs of another model, and sequence NACKs to a sender that keeps none, name nothing this sender repairs. */
	if (n.object != kNackTexture || n.fragmentCount != texture_->fragmentCount()) {
		stats_.wrongSession++;
		return;
	}
	for (const NackRange &r : n.ranges)
		for (uint32_t i = r.first; i < uint32_t{ r.first } + r.length; i++)
			queueRepair(*p, static_cast<uint16_t>(i), now);
	/* The first NACK of a receiver at this address (new, or restarted: it validated our path again). */
	if (!p->baseSent)
		p->wantBase = true;
}

} /* namespace facewire::protocol */
