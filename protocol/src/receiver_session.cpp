/* SPDX-License-Identifier: MIT */
/* Receiver session: sequence ordering, session switches, keyframe accounting, NACK pacing. */
#include "facewire/protocol/receiver_session.h"

#include <algorithm>

namespace facewire::protocol {

namespace {

/* Keyframe frames awaiting a verdict; older ones are settled first. */
constexpr std::size_t kMaxKnownFrames = 256;
/* Keyframes resolved before the SESSION: a few seconds' worth; older ones are dropped and count as lost. */
constexpr std::size_t kMaxPendingKeyframes = 64;

int32_t distance(uint32_t from, uint32_t to) { return static_cast<int32_t>(to - from); }

} /* namespace */

ReceiverSession::ReceiverSession(const ReceiverConfig &config)
	: config_(config), window_(config.sequenceSpan, config.maxSequenceJump),
	  decoder_(kSchemeDlib68Iris2Points, config.keyframeHistory), texture_(config.limits.maxTextureSize)
{
}

void ReceiverSession::track(uint32_t session, uint32_t sequence, SessionTime now)
{
	tracking_ = true;
	active_ = false;
	streamId_ = session;
	params_ = {};
	started_ = now;
	candidate_.reset();
	window_.reset();
	nextRelease_ = sequence;
	held_.clear();
	decoder_.reset();
	pending_.clear();
	known_.clear();
	firstFrame_.reset();
	wantIntra_ = false;
	texture_ = TextureReassembler(config_.limits.maxTextureSize);
	have_.clear();
	nackCount_.clear();
	nackedAt_.clear();
	anyFragment_ = false;
	highestFragment_ = 0;
	lastFragment_ = now;
	joinedLate_ = sequence != 0;
	/* Speak up at once: the sender needs a HEARTBEAT before it repairs anything. */
	lastHeartbeat_ = SessionTime{ INT64_MIN / 2 };
}

void ReceiverSession::retire(uint32_t session)
{
	if (std::find(retired_.begin(), retired_.end(), session) != retired_.end())
		return;
	retired_.push_back(session);
	while (retired_.size() > config_.retiredSessions)
		retired_.pop_front();
}

std::vector<ReceiverEvent> ReceiverSession::onDatagram(std::span<const uint8_t> bytes, SessionTime now)
{
	std::vector<ReceiverEvent> events;
	auto d = decodeDatagram(bytes, config_.limits);
	if (!d) {
		stats_.malformed[static_cast<uint8_t>(d.error()) & 15]++;
		stats_.malformedTotal++;
		stats_.received.add(MessageType{ 0 }, bytes.size(), config_.ipHeaderSize);
		return events;
	}
	const MessageType type = messageType(d->message);
	stats_.received.add(type, bytes.size(), config_.ipHeaderSize);
	const bool fromSender = type == MessageType::Session || type == MessageType::BaseTexture ||
				type == MessageType::Keyframe || type == MessageType::Bye ||
				(type == MessageType::Heartbeat && std::get<Heartbeat>(d->message).role == PeerRole::Sender);
	if (!fromSender) {
		stats_.unexpected++;
		return events;
	}

	const uint32_t session = d->header.session;
	const uint32_t sequence = d->header.sequence;
	if (std::find(retired_.begin(), retired_.end(), session) != retired_.end()) {
		stats_.staleSession++;
		return events;
	}
	if (!tracking_) {
		track(session, sequence, now);
	} else if (session != streamId_) {
		/* A SESSION of a new id is a new sender; data alone is, once ours fell silent. */
		const bool silent = now - lastAccepted_ > config_.sessionTimeout;
		if (type != MessageType::Session && !silent) {
			stats_.otherSession++;
			candidate_ = session;
			return events;
		}
		if (active_)
			retire(streamId_);
		flushHeld(now, events, true);
		track(session, sequence, now);
	}

	SequenceVerdict v = window_.accept(sequence);
	if (v == SequenceVerdict::TooFar && now - lastAccepted_ > config_.sessionTimeout) {
		/* A long outage: start counting afresh rather than refuse the sender forever. */
		flushHeld(now, events, true);
		window_.reset();
		nextRelease_ = sequence;
		v = window_.accept(sequence);
	}
	switch (v) {
	case SequenceVerdict::Duplicate: stats_.duplicates++; return events;
	case SequenceVerdict::TooOld: stats_.tooOld++; return events;
	case SequenceVerdict::TooFar: stats_.tooFar++; return events;
	case SequenceVerdict::Late: stats_.reordered++; break;
	case SequenceVerdict::Ahead: break;
	}
	lastAccepted_ = now;
	stats_.sequenceLost = window_.lost();

	const int32_t ahead = distance(nextRelease_, sequence);
	if (ahead < 0) {
		/* Its gap was given up on: deliver it now, out of order. */
		release(*d, now, events);
		return events;
	}
	if (ahead == 0) {
		nextRelease_++;
		release(*d, now, events);
		drain(now, events);
		return events;
	}
	if (config_.reorderHold.count() == 0 || held_.size() >= config_.reorderCapacity) {
		/* No waiting (or no room): give up on the gap before it. */
		flushHeld(now, events, true);
		if (distance(nextRelease_, sequence) >= 0)
			nextRelease_ = sequence + 1;
		release(*d, now, events);
		return events;
	}
	auto pos = std::find_if(held_.begin(), held_.end(), [&](const Held &h) {
		return distance(nextRelease_, h.sequence) > ahead;
	});
	held_.insert(pos, Held{ sequence, now, std::move(*d) });
	return events;
}

/* Held datagrams that are next in sequence. */
void ReceiverSession::drain(SessionTime now, std::vector<ReceiverEvent> &events)
{
	while (!held_.empty() && held_.front().sequence == nextRelease_) {
		Held h = std::move(held_.front());
		held_.erase(held_.begin());
		nextRelease_++;
		release(h.datagram, now, events);
	}
}

/* Gives up on gaps: everything held (all) or what has waited reorderHold, in order. */
void ReceiverSession::flushHeld(SessionTime now, std::vector<ReceiverEvent> &events, bool all)
{
	while (!held_.empty()) {
		auto oldest = std::min_element(held_.begin(), held_.end(),
					       [](const Held &a, const Held &b) { return a.arrived < b.arrived; });
		if (!all && oldest->arrived + config_.reorderHold > now)
			return;
		/* Skip the gap up to the item that waited longest. */
		const uint32_t upTo = oldest->sequence;
		while (!held_.empty() && distance(held_.front().sequence, upTo) >= 0) {
			Held h = std::move(held_.front());
			held_.erase(held_.begin());
			nextRelease_ = h.sequence + 1;
			release(h.datagram, now, events);
		}
		drain(now, events);
	}
}

void ReceiverSession::release(Datagram &d, SessionTime now, std::vector<ReceiverEvent> &events)
{
	if (auto *s = std::get_if<SessionParams>(&d.message)) {
		if (active_) {
			/* Repeats are identical; a changed SESSION under the same id is refused. */
			if (!(*s == params_))
				stats_.textureErrors++;
			return;
		}
		if (!texture_.begin(*s)) {
			stats_.textureErrors++;
			return;
		}
		active_ = true;
		params_ = *s;
		stats_.sessionsStarted++;
		have_.assign(s->fragmentCount, false);
		nackCount_.assign(s->fragmentCount, 0);
		nackedAt_.assign(s->fragmentCount, SessionTime{ INT64_MIN / 2 });
		lastFragment_ = now;
		events.push_back(SessionStarted{ streamId_, params_ });
		if (!pending_.empty())
			events.push_back(KeyframesReceived{ std::move(pending_) });
		pending_.clear();
		return;
	}
	if (auto *f = std::get_if<TextureFragment>(&d.message)) {
		onFragment(*f, now, events);
		return;
	}
	if (auto *k = std::get_if<KeyframeMessage>(&d.message)) {
		onKeyframe(*k, events);
		return;
	}
	if (auto *b = std::get_if<Bye>(&d.message)) {
		events.push_back(SessionEnded{ *b });
		retire(streamId_);
		tracking_ = false;
		active_ = false;
		held_.clear();
		return;
	}
	/* A sender's HEARTBEAT: liveness (already counted), and maybe its capture clock. */
	if (auto *h = std::get_if<Heartbeat>(&d.message); h && h->clockTime != 0)
		events.push_back(ClockReport{ h->clockFrame, h->clockTime });
}

void ReceiverSession::onFragment(const TextureFragment &f, SessionTime now, std::vector<ReceiverEvent> &events)
{
	if (!active_) {
		stats_.noSession++;
		return;
	}
	if (texture_.complete())
		return;
	auto r = texture_.add(f);
	if (!r) {
		stats_.textureErrors++;
		/* A bad CRC dropped every fragment: all of them are missing again. */
		if (r.error() == DecodeError::BadChecksum)
			std::fill(have_.begin(), have_.end(), false);
		return;
	}
	have_[f.index] = true;
	anyFragment_ = true;
	highestFragment_ = std::max<uint32_t>(highestFragment_, f.index);
	lastFragment_ = now;
	if (*r == ReassemblyStatus::Complete) {
		stats_.textureTime = now - started_;
		auto bytes = texture_.bytes();
		events.push_back(TextureComplete{ { bytes.begin(), bytes.end() }, now - started_ });
	}
}

void ReceiverSession::onKeyframe(const KeyframeMessage &m, std::vector<ReceiverEvent> &events)
{
	/* Every frame a record names (its own and its reference) was a keyframe the sender sent. */
	const uint32_t oldest = m.records.back().frame;
	if (!firstFrame_)
		firstFrame_ = oldest;
	for (const CodedKeyframe &c : m.records) {
		if (c.frame >= *firstFrame_ && !decoder_.find(c.frame))
			known_.try_emplace(c.frame, false);
		if (c.coding == KeyframeCoding::Predictive && c.reference >= *firstFrame_ && !decoder_.find(c.reference))
			known_.try_emplace(c.reference, false);
	}

	auto r = decoder_.decode(m);
	if (!r) {
		if (r.error() == DecodeError::MissingReference) {
			stats_.missingReference++;
			wantIntra_ = true;
		} else {
			stats_.textureErrors++;
		}
	} else {
		for (const KeyframeRecord &k : *r) {
			stats_.keyframesReceived++;
			if (k.frame != m.records.front().frame)
				stats_.keyframesRecovered++;
			auto it = known_.find(k.frame);
			if (it != known_.end())
				it->second = true;
		}
		if (!r->empty()) {
			if (active_) {
				events.push_back(KeyframesReceived{ std::move(*r) });
			} else {
				pending_.insert(pending_.end(), r->begin(), r->end());
				if (pending_.size() > kMaxPendingKeyframes) {
					const auto excess = pending_.size() - kMaxPendingKeyframes;
					stats_.keyframesLost += excess;
					pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(excess));
				}
			}
		}
	}

	/* Frames older than every record of this datagram can no longer come by redundancy. */
	while (!known_.empty() && (known_.begin()->first < oldest || known_.size() > kMaxKnownFrames)) {
		if (!known_.begin()->second && !decoder_.find(known_.begin()->first))
			stats_.keyframesLost++;
		known_.erase(known_.begin());
	}
}

/* ---- return path -------------------------------------------------------- */

std::optional<Outgoing> ReceiverSession::encode(uint32_t session, const Message &m)
{
	auto bytes = encodeDatagram({ 0, session, sequence_ }, m);
	if (!bytes)
		return std::nullopt;
	return Outgoing{ std::move(*bytes), std::nullopt, messageType(m) };
}

void ReceiverSession::send(ReceiverPoll &out, uint32_t session, const Message &m)
{
	auto o = encode(session, m);
	if (!o)
		return;
	sequence_++;
	stats_.sent.add(o->type, o->bytes.size(), config_.ipHeaderSize);
	out.send.push_back(std::move(*o));
}

/* Missing fragments worth asking for now, as ranges; exhausted when none has NACKs left. */
std::optional<Nack> ReceiverSession::dueNack(SessionTime now, bool &exhausted)
{
	exhausted = true;
	/*
	 * A receiver that saw the stream from its start waits for the pass; one
	 * that joined late asks at once for everything it lacks (the sender
	 * leaves out what its running pass is still going to send).
	 */
	const bool lateAndEmpty = joinedLate_ && !anyFragment_;
	if (!anyFragment_ && !lateAndEmpty && now - lastFragment_ < config_.textureStall) {
		exhausted = false;
		return std::nullopt;
	}
	const bool stalled = lateAndEmpty || now - lastFragment_ >= config_.textureStall;
	const uint32_t limit = stalled ? params_.fragmentCount : highestFragment_;
	Nack n;
	n.fragmentCount = params_.fragmentCount;
	for (uint32_t i = 0; i < params_.fragmentCount; i++) {
		if (have_[i])
			continue;
		if (nackCount_[i] < config_.maxNackRetries)
			exhausted = false;
		if (i >= limit || nackCount_[i] >= config_.maxNackRetries ||
		    now - nackedAt_[i] < config_.nackRetryInterval)
			continue;
		if (!n.ranges.empty() && n.ranges.back().first + n.ranges.back().length == i) {
			n.ranges.back().length++;
		} else {
			if (n.ranges.size() == kMaxNackRanges)
				break;
			n.ranges.push_back({ static_cast<uint16_t>(i), 1 });
		}
		nackCount_[i]++;
		nackedAt_[i] = now;
	}
	if (n.ranges.empty())
		return std::nullopt;
	return n;
}

ReceiverPoll ReceiverSession::poll(SessionTime now)
{
	ReceiverPoll out;
	flushHeld(now, out.events, false);
	if (!config_.returnPath || !tracking_)
		return out;

	if (now - lastHeartbeat_ >= config_.heartbeatInterval) {
		Heartbeat h;
		h.role = PeerRole::Receiver;
		h.state = (active_ ? kStateHasSession : 0) | (texture_.complete() ? kStateTextureComplete : 0);
		h.fragmentsHeld = texture_.receivedCount();
		h.lastFrame = rendered_;
		h.echoSequence = window_.newest();
		h.datagrams = static_cast<uint32_t>(stats_.received.total().datagrams);
		h.lost = static_cast<uint32_t>(window_.lost());
		send(out, streamId_, Message{ h });
		lastHeartbeat_ = now;
	}

	if (now - lastSessionRequest_ >= config_.sessionRequestInterval) {
		/* Ours lacks its SESSION, or a restarted sender's may have been lost. */
		std::optional<uint32_t> target;
		if (!active_)
			target = streamId_;
		else if (candidate_)
			target = *candidate_;
		if (target) {
			send(out, *target, Message{ Request{ kRequestSession } });
			stats_.requestsSent++;
			lastSessionRequest_ = now;
			candidate_.reset();
		}
	}
	if (!active_)
		return out;

	if (wantIntra_ && now - lastIntraRequest_ >= config_.intraRequestInterval) {
		send(out, streamId_, Message{ Request{ kRequestIntra } });
		stats_.requestsSent++;
		lastIntraRequest_ = now;
		wantIntra_ = false;
	}

	if (!texture_.complete() && now - std::max(lastNack_, lastNackCheck_) >= config_.nackInterval) {
		/* Looked now, whether or not anything was due: the next look is nackInterval away. */
		lastNackCheck_ = now;
		bool exhausted = false;
		if (auto n = dueNack(now, exhausted)) {
			send(out, streamId_, Message{ std::move(*n) });
			stats_.nacksSent++;
			lastNack_ = now;
		} else if (exhausted && now - lastTextureRequest_ >= config_.textureRequestInterval) {
			send(out, streamId_, Message{ Request{ kRequestTexture } });
			stats_.requestsSent++;
			lastTextureRequest_ = now;
			std::fill(nackCount_.begin(), nackCount_.end(), 0);
		}
	}
	return out;
}

SessionTime ReceiverSession::nextWakeup() const
{
	SessionTime t = kNever;
	for (const Held &h : held_)
		t = std::min(t, h.arrived + config_.reorderHold);
	if (!config_.returnPath || !tracking_)
		return t;
	t = std::min(t, lastHeartbeat_ + config_.heartbeatInterval);
	if (!active_ || candidate_)
		t = std::min(t, lastSessionRequest_ + config_.sessionRequestInterval);
	if (active_ && wantIntra_)
		t = std::min(t, lastIntraRequest_ + config_.intraRequestInterval);
	if (active_ && !texture_.complete())
		t = std::min(t, std::max(lastNack_, lastNackCheck_) + config_.nackInterval);
	return t;
}

} /* namespace facewire::protocol */
