/* SPDX-License-Identifier: MIT */
/* Receiver session: sequence ordering, session switches, keyframe accounting, NACK pacing. */
#include "facewire/protocol/receiver_session.h"

#include <algorithm>

#include "facewire/protocol/shape_model_object.h"

namespace facewire::protocol {

namespace {

/* HEARTBEATs that carry a new token at the handshake pace: all of them lost is rare (0.1% at 10% loss). */
constexpr unsigned kTokenRepeats = 3;
/* The current model and the previous one: records in flight across an update still resolve (docs/wire-v2.md 5a). */
constexpr std::size_t kHeldModels = 2;
/* Keyframe frames awaiting a verdict; older ones are settled first. */
constexpr std::size_t kMaxKnownFrames = 256;
/* Keyframes resolved before the SESSION: a few seconds' worth; older ones are dropped and count as lost. */
constexpr std::size_t kMaxPendingKeyframes = 64;
/* Sequence numbers NACKed at once; a longer gap (an outage) is left to the intra request. */
constexpr std::size_t kMaxLostSequences = 64;
/* KEYFRAMEs waiting for a repaired reference. */
constexpr std::size_t kMaxAwaiting = 16;
/* Frames remembered as delivered: well beyond what a repair (64 datagrams back) can reach. */
constexpr std::size_t kMaxDelivered = 1024;

int32_t distance(uint32_t from, uint32_t to) { return static_cast<int32_t>(to - from); }

} /* namespace */

ReceiverSession::ReceiverSession(const ReceiverConfig &config)
	: config_(config), window_(config.sequenceSpan, config.maxSequenceJump),
	  decoder_(kSchemeDlib68Iris2Points, config.keyframeHistory), texture_(config.limits.maxTextureSize)
{
}

void ReceiverSession::track(uint32_t session, PeerId peer, uint32_t sequence, SessionTime now)
{
	tracking_ = true;
	tagQuery_.reset();
	active_ = false;
	streamId_ = session;
	senderPeer_ = peer;
	budget_ = AmplificationBudget{};
	challenge_ = pathToken(config_.challengeKey, peer, session);
	senderToken_ = 0;
	tokenSent_ = false;
	tokenRepeats_ = 0;
	wantSessionReply_ = false;
	params_ = {};
	started_ = now;
	lastAccepted_ = now;
	window_.reset();
	nextRelease_ = sequence;
	held_.clear();
	decoder_.reset();
	pending_.clear();
	known_.clear();
	newestNamed_.reset();
	delivered_.clear();
	lostSequences_.clear();
	awaiting_.clear();
	firstFrame_.reset();
	anchorFrame_.reset();
	anchorFromBase_ = false;
	wantIntra_ = false;
	texture_ = TextureReassembler(config_.limits.maxTextureSize);
	textureRepair_.clear();
	textureRepair_.last = now;
	joinedLate_ = true;
	v2_ = false;
	v2Flags_ = kFlagLong;
	/* A new session's models are its own: nothing of the last one's may resolve its records. */
	clearModels();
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

std::vector<ReceiverEvent> ReceiverSession::onDatagram(PeerId from, std::span<const uint8_t> bytes, SessionTime now)
{
	std::vector<ReceiverEvent> events;
	auto d = decodeDatagram(bytes, config_.limits, &directory_);
	if (!d) {
		stats_.malformed[static_cast<uint8_t>(d.error()) & 15]++;
		stats_.malformedTotal++;
		/*
		 * A MODEL record of a tag we hold no priors for cannot even be
		 * read. From the live sender's address while its SESSION names a
		 * model we lack, that is the model to ask for (at most every
		 * modelRequestInterval, within its budget: a forger gains nothing).
		 */
		if (d.error() == DecodeError::UnknownModel) {
			stats_.unknownModel++;
			if (tracking_ && from == senderPeer_ && modelWanted())
				wantModel_ = true;
		}
		stats_.received.add(MessageType{ 0 }, bytes.size(), config_.ipHeaderSize);
		verdict_ = DatagramVerdict::Malformed;
		return events;
	}
	const MessageType type = messageType(d->message);
	stats_.received.add(type, bytes.size(), config_.ipHeaderSize);
	const bool fromSender = type == MessageType::Session || type == MessageType::BaseTexture ||
				type == MessageType::Keyframe || type == MessageType::Bye || type == MessageType::ShapeModel ||
				(type == MessageType::Heartbeat && std::get<Heartbeat>(d->message).role == PeerRole::Sender);
	if (!fromSender) {
		stats_.unexpected++;
		verdict_ = DatagramVerdict::Unexpected;
		return events;
	}

	if (d->header.shortForm()) {
		/*
		 * Only the stream we track may speak in 16-bit tags, from its
		 * sender's address; anything else waits for its next long header
		 * (docs/protocol.md 11.4), which names the whole session id.
		 */
		if (!tracking_ || from != senderPeer_ || d->header.session != (streamId_ & kShortFieldMask)) {
			stats_.unknownTag++;
			verdict_ = DatagramVerdict::Refused;
			/*
			 * Nothing tracked yet (a late joiner): ask that address for its
			 * SESSION in a short REQUEST, which can only bring the stream's
			 * next SESSION repeat forward (docs/protocol.md 11.4).
			 */
			if (!tracking_ && config_.returnPath) {
				if (!tagQuery_ || tagQuery_->peer != from || tagQuery_->tag != d->header.session)
					tagQuery_ = TagQuery{ from, static_cast<uint16_t>(d->header.session) };
				tagQuery_->lastSeen = now;
				tagQuery_->budget.onReceived(bytes.size());
			}
			return events;
		}
		d->header.session = streamId_;
		const uint32_t expected = window_.anchored() ? window_.newest() + 1 : nextRelease_;
		d->header.sequence = extend16(static_cast<uint16_t>(d->header.sequence), expected);
	}
	const uint32_t session = d->header.session;
	const uint32_t sequence = d->header.sequence;
	if (std::find(retired_.begin(), retired_.end(), session) != retired_.end()) {
		stats_.staleSession++;
		verdict_ = DatagramVerdict::Stale;
		return events;
	}
	if (!tracking_ && !config_.requireFresh) {
		/* Nothing to protect yet: the first sender heard is followed (and must still prove its path). */
		track(session, from, sequence, now);
		/* Seen from its SESSION on: the texture pass is likely just starting. */
		joinedLate_ = type != MessageType::Session;
	} else if (!tracking_ || session != streamId_ || from != senderPeer_) {
		/*
		 * Another session, or ours from another address: never acted on
		 * while ours is live. Watched, challenged, and let in only once it
		 * proved itself and ours fell silent (docs/protocol.md, "Threats").
		 */
		if (tracking_ && session == streamId_)
			stats_.wrongAddress++;
		verdict_ = DatagramVerdict::Candidate;
		onCandidate(from, *d, bytes.size(), now);
		maybeTakeOver(now, events);
		return events;
	}
	budget_.onReceived(bytes.size());
	verdict_ = DatagramVerdict::Accepted;

	SequenceVerdict v = window_.accept(sequence);
	if (v == SequenceVerdict::TooFar && now - lastAccepted_ > config_.sessionTimeout) {
		/* A long outage: start counting afresh rather than refuse the sender forever. */
		flushHeld(now, events, true);
		window_.reset();
		nextRelease_ = sequence;
		v = window_.accept(sequence);
	}
	switch (v) {
	case SequenceVerdict::Duplicate: stats_.duplicates++; verdict_ = DatagramVerdict::Refused; return events;
	case SequenceVerdict::TooOld: stats_.tooOld++; verdict_ = DatagramVerdict::Refused; return events;
	case SequenceVerdict::TooFar: stats_.tooFar++; verdict_ = DatagramVerdict::Refused; return events;
	case SequenceVerdict::Late: stats_.reordered++; break;
	case SequenceVerdict::Ahead: break;
	}
	lastAccepted_ = now;
	stats_.sequenceLost = window_.lost();

	const int32_t ahead = distance(nextRelease_, sequence);
	if (ahead < 0) {
		/* Its gap was given up on: deliver it now, out of order (and ask for it no more). */
		std::erase_if(lostSequences_, [&](const LostSequence &l) { return l.sequence == sequence; });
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
		if (distance(nextRelease_, sequence) >= 0) {
			gaveUp(nextRelease_, sequence, now);
			nextRelease_ = sequence + 1;
		}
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
			gaveUp(nextRelease_, h.sequence, now);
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
			if (*s == params_)
				return;
			/*
			 * Repeats are identical, but for a model update: the sender
			 * names its next model (docs/wire-v2.md 5a). Any other change
			 * under the same id is refused.
			 */
			SessionParams update = params_;
			update.modelId = s->modelId;
			update.modelSize = s->modelSize;
			update.modelFragments = s->modelFragments;
			update.modelCrc = s->modelCrc;
			if (v2_ && d.header.version == kVersion2 && update == *s) {
				params_ = update;
				beginModel(now);
			} else {
				stats_.textureErrors++;
			}
			return;
		}
		if (!sessionWithinLimits(*s)) {
			stats_.sessionsRefused++;
			verdict_ = DatagramVerdict::Refused;
			return;
		}
		if (!texture_.begin(*s)) {
			stats_.textureErrors++;
			return;
		}
		active_ = true;
		params_ = *s;
		v2_ = d.header.version == kVersion2;
		/* What goes back in v2 mirrors the sender's CRC choice: it knows whether the transport checks. */
		v2Flags_ = kFlagLong | (d.header.flags & kFlagCrc);
		if (anchorFrame_ && *anchorFrame_ == s->baseFrame)
			anchorFromBase_ = true;
		stats_.sessionsStarted++;
		textureRepair_.begin(s->fragmentCount, now);
		deliveredLayer_ = -1;
		beginModel(now);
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
	if (auto *f = std::get_if<ShapeModelFragment>(&d.message)) {
		onModelFragment(*f, now, events);
		return;
	}
	if (auto *k = std::get_if<KeyframeMessage>(&d.message)) {
		if (!frameWithinWindow(k->records.front().frame, now)) {
			stats_.framesOutOfWindow++;
			verdict_ = DatagramVerdict::Refused;
			return;
		}
		onKeyframe(*k, now, events);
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
	if (auto *h = std::get_if<Heartbeat>(&d.message))
		onSenderHeartbeat(*h, now, events);
}

/* A sender's HEARTBEAT: liveness (already counted), our challenge echoed, its token, maybe its clock. */
void ReceiverSession::onSenderHeartbeat(const Heartbeat &h, SessionTime now, std::vector<ReceiverEvent> &events)
{
	(void)now;
	if (h.response == challenge_ && !budget_.validated()) {
		budget_.validate();
		stats_.validations++;
	}
	if (h.challenge != 0 && h.challenge != senderToken_) {
		/* Echo it at once: until then the sender repairs nothing for us. */
		senderToken_ = h.challenge;
		tokenSent_ = false;
		tokenRepeats_ = kTokenRepeats;
		lastHeartbeat_ = SessionTime{ INT64_MIN / 2 };
		/* A request refused before the handshake is worth asking again right behind it. */
		if (!active_ || wantSessionReply_)
			lastSessionRequest_ = SessionTime{ INT64_MIN / 2 };
	}
	if (h.clockTime != 0)
		events.push_back(ClockReport{ h.clockFrame, h.clockTime });
}

bool ReceiverSession::sessionWithinLimits(const SessionParams &s) const
{
	const uint64_t pixels = uint64_t{ s.width } * s.height;
	const double fps = s.frameRateDen ? double(s.frameRateNum) / double(s.frameRateDen) : 0.0;
	return pixels <= config_.maxPixels && fps >= config_.minFps && fps <= config_.maxFps;
}

/*
 * Frame numbers run at the stream's rate: a keyframe may not name a frame
 * further ahead of the first one than the time since then (plus a lead)
 * allows, or one datagram could make playout render millions of frames.
 */
bool ReceiverSession::frameWithinWindow(uint32_t frame, SessionTime now) const
{
	if (!anchorFrame_ || anchorFromBase_ || frame <= *anchorFrame_)
		return true;
	/* Against the stream's clock since one fixed anchor: datagram by datagram it cannot be walked ahead. */
	const double fps = active_ && params_.frameRateDen
		? double(params_.frameRateNum) / double(params_.frameRateDen) : config_.maxFps;
	const double seconds = std::chrono::duration<double>(now - anchorAt_ + config_.frameLead).count();
	return double(frame - *anchorFrame_) <= seconds * std::min(fps, config_.maxFps);
}

bool ReceiverSession::clockFresh(const Heartbeat &h, SessionTime now) const
{
	if (config_.wallClockAtZero == 0 || h.clockTime == 0)
		return false;
	const double wallNow = double(config_.wallClockAtZero) + double(std::chrono::duration_cast<std::chrono::microseconds>(now).count());
	const double skew = double(std::chrono::duration_cast<std::chrono::microseconds>(config_.maxClockSkew).count());
	return std::abs(wallNow - double(h.clockTime)) <= skew;
}

/* ---- newcomers ----------------------------------------------------------- */

void ReceiverSession::onUnreadable(PeerId from, uint32_t session, std::size_t size, SessionTime now)
{
	if (std::find(retired_.begin(), retired_.end(), session) != retired_.end()) {
		stats_.staleSession++;
		return;
	}
	Candidate &c = candidate(from, session, 0, now);
	c.lastSeen = now;
	c.budget.onReceived(size);
	c.wantSession = true;
}

/* The newcomer (session, from), watched from now on; a full table makes room by the stalest unproven one. */
ReceiverSession::Candidate &ReceiverSession::candidate(PeerId from, uint32_t session, uint32_t sequence, SessionTime now)
{
	auto it = std::find_if(candidates_.begin(), candidates_.end(),
			       [&](const Candidate &c) { return c.session == session && c.peer == from; });
	if (it == candidates_.end()) {
		if (candidates_.size() >= std::max<std::size_t>(config_.maxCandidates, 1)) {
			/* The stalest unproven one goes first: a flood of forgeries cannot push out a proven sender. */
			auto victim = candidates_.end();
			for (auto c = candidates_.begin(); c != candidates_.end(); ++c)
				if (!proven(*c) && (victim == candidates_.end() || c->lastSeen < victim->lastSeen))
					victim = c;
			if (victim == candidates_.end())
				victim = std::min_element(candidates_.begin(), candidates_.end(),
							  [](const Candidate &a, const Candidate &b) { return a.lastSeen < b.lastSeen; });
			candidates_.erase(victim);
			stats_.candidatesEvicted++;
		}
		Candidate c;
		c.session = session;
		c.peer = from;
		c.firstSeen = now;
		c.challenge = pathToken(config_.challengeKey, from, session);
		c.newestSequence = sequence;
		candidates_.push_back(std::move(c));
		stats_.candidates++;
		it = candidates_.end() - 1;
	}
	return *it;
}

void ReceiverSession::onCandidate(PeerId from, Datagram &d, std::size_t size, SessionTime now)
{
	Candidate &c = candidate(from, d.header.session, d.header.sequence, now);
	auto it = candidates_.begin() + (&c - candidates_.data());
	c.wantSession = false;
	c.lastSeen = now;
	c.budget.onReceived(size);
	if (!c.anySequence || distance(c.newestSequence, d.header.sequence) > 0)
		c.newestSequence = d.header.sequence;
	c.anySequence = true;
	if (std::holds_alternative<SessionParams>(d.message)) {
		c.sessionMessage = std::move(d);
		return;
	}
	if (std::holds_alternative<Bye>(d.message)) {
		candidates_.erase(it);
		return;
	}
	if (auto *h = std::get_if<Heartbeat>(&d.message)) {
		if (h->response == c.challenge && !c.budget.validated()) {
			c.budget.validate();
			stats_.validations++;
		}
		if (h->challenge != 0 && h->challenge != c.token) {
			c.token = h->challenge;
			c.tokenSent = false;
			c.tokenRepeats = kTokenRepeats;
			c.lastHeartbeat = SessionTime{ INT64_MIN / 2 };
		}
		if (h->clockTime != 0) {
			if (clockFresh(*h, now))
				c.fresh = true;
			else
				stats_.notFresh++;
		}
	}
}

/*
 * With a way back, proof is our challenge echoed (the address receives,
 * and now: the challenge is new each run). Without one, plain mode has
 * nothing to prove with; the secure mode takes a clock report within the
 * skew (a recording is old).
 */
bool ReceiverSession::proven(const Candidate &c) const
{
	if (config_.returnPath)
		return c.budget.validated();
	return !config_.requireFresh || c.fresh;
}

void ReceiverSession::maybeTakeOver(SessionTime now, std::vector<ReceiverEvent> &events)
{
	std::erase_if(candidates_, [&](const Candidate &c) { return now - c.lastSeen > config_.sessionTimeout; });
	/*
	 * The live session gives way when it fell silent, or, with a way back,
	 * when it never proved its address within validationGrace while a
	 * newcomer did (an unproven first sender must not hold the receiver).
	 */
	const bool unproven = config_.returnPath && !budget_.validated() && now - started_ >= config_.validationGrace;
	if (tracking_ && now - lastAccepted_ < config_.takeoverSilence && !unproven)
		return;
	auto best = candidates_.end();
	for (auto c = candidates_.begin(); c != candidates_.end(); ++c)
		if (c->anySequence && proven(*c) && now - c->lastSeen <= config_.candidateLive &&
		    (best == candidates_.end() || c->lastSeen > best->lastSeen))
			best = c;
	if (best == candidates_.end())
		return;

	Candidate c = std::move(*best);
	candidates_.erase(best);
	/* The silent one is not retired: if it comes back it is a newcomer like any other. */
	flushHeld(now, events, true);
	track(c.session, c.peer, c.newestSequence + 1, now);
	started_ = c.firstSeen;
	budget_ = c.budget;
	senderToken_ = c.token;
	tokenSent_ = c.tokenSent;
	tokenRepeats_ = c.tokenRepeats;
	stats_.takeovers++;
	window_.accept(c.newestSequence);
	/* Its SESSION was seen while it waited; ask again for the base frame's keyframe that came with it. */
	wantSessionReply_ = config_.returnPath;
	if (c.sessionMessage)
		release(*c.sessionMessage, now, events);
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
		/* A bad CRC dropped fragments of the texture, or of a layer: those are missing again. */
		if (r.error() == DecodeError::BadChecksum)
			for (std::size_t i = 0; i < textureRepair_.have.size(); ++i)
				textureRepair_.have[i] = texture_.has(static_cast<uint16_t>(i));
	} else {
		textureRepair_.took(f.index, now);
	}
	/*
	 * A layer newer than any delivered, whatever the verdict: the fragment
	 * that completed it may also have failed another layer's CRC.
	 */
	const int layer = texture_.newestLayer();
	const bool last = texture_.complete();
	if (last)
		stats_.textureTime = now - started_;
	if (layer <= deliveredLayer_)
		return;
	/* The session's first layer: this session's figure, as textureTime is. */
	if (deliveredLayer_ < 0)
		stats_.firstLayerTime = now - started_;
	deliveredLayer_ = layer;
	stats_.textureLayers++;
	auto bytes = texture_.layerBytes(static_cast<uint8_t>(layer));
	events.push_back(TextureComplete{ { bytes.begin(), bytes.end() }, now - started_, static_cast<uint8_t>(layer), last });
}

/* ---- shape models (docs/protocol.md 11.13) ------------------------------ */

void ReceiverSession::Repair::begin(uint16_t fragments, SessionTime now)
{
	have.assign(fragments, false);
	nackCount.assign(fragments, 0);
	nackedAt.assign(fragments, SessionTime{ INT64_MIN / 2 });
	highest = 0;
	any = false;
	last = now;
	gap = SessionTime{ 0 };
}

void ReceiverSession::Repair::took(uint16_t index, SessionTime now)
{
	if (index < have.size() && !have[index]) {
		if (any) {
			const SessionTime d = now - last;
			gap = gap == SessionTime{ 0 } ? d : (gap * 7 + d) / 8;
		}
		have[index] = true;
		/*
		 * A pass moving forward had yet to send what lies beyond: NACKs of
		 * those were refused, not lost, and must not run out and end in a
		 * REQUEST for the whole object.
		 */
		if (!any || index > highest)
			std::fill(nackCount.begin() + std::min<std::size_t>(index + 1u, nackCount.size()), nackCount.end(), 0);
	}
	any = true;
	highest = std::max<uint32_t>(highest, index);
	last = now;
}

SessionTime ReceiverSession::Repair::stallAfter(SessionTime least, SessionTime most) const
{
	return std::max(least, std::min(most, gap * 4));
}

void ReceiverSession::clearModels()
{
	model_.reset();
	modelRepair_.clear();
	modelRefused_ = false;
	models_.clear();
	directory_ = {};
	wantModel_ = false;
	lastModelRequest_ = SessionTime{ INT64_MIN / 2 };
	if (config_.models)
		config_.models->clear();
}

bool ReceiverSession::hasModel() const
{
	if (!active_ || params_.modelId == 0)
		return false;
	return std::any_of(models_.begin(), models_.end(), [&](const HeldModel &m) {
		return m.id == params_.modelId && m.size == params_.modelSize && m.crc == params_.modelCrc;
	});
}

/* The SESSION names a model we lack and could take: worth NACKs and REQUESTs. */
bool ReceiverSession::modelWanted() const
{
	return config_.models && v2_ && active_ && params_.modelId != 0 && model_.started() && !modelRefused_ &&
	       !hasModel();
}

/* The SESSION (first, or an update) names its model: reassemble it unless it is held already. */
void ReceiverSession::beginModel(SessionTime now)
{
	model_.reset();
	modelRepair_.clear();
	modelRefused_ = false;
	wantModel_ = false;
	if (!config_.models || !v2_ || params_.modelId == 0 || hasModel())
		return;
	if (!model_.begin(params_)) {
		/* The SESSION's own fields do not add up: no fragment could fit them. */
		stats_.modelErrors++;
		modelRefused_ = true;
		return;
	}
	modelRepair_.begin(params_.modelFragments, now);
}

void ReceiverSession::onModelFragment(const ShapeModelFragment &f, SessionTime now, std::vector<ReceiverEvent> &events)
{
	if (!active_) {
		stats_.noSession++;
		return;
	}
	/* Without a store there is nothing to load into: never asked for, so not an error either. */
	if (!config_.models || !v2_)
		return;
	if (params_.modelId == 0 || f.modelId != params_.modelId) {
		stats_.modelErrors++;
		return;
	}
	if (!model_.started() || modelRefused_ || hasModel())
		return;
	auto r = model_.add(f);
	if (!r) {
		stats_.modelErrors++;
		if (r.error() == DecodeError::BadChecksum)
			std::fill(modelRepair_.have.begin(), modelRepair_.have.end(), false);
		return;
	}
	modelRepair_.took(f.index, now);
	if (*r != ReassemblyStatus::Complete)
		return;

	/* The CRC matched, so these are the sender's bytes: one that does not decode will not decode again. */
	auto object = decodeShapeModelObject(model_.bytes());
	const uint8_t tag = ModelDirectory::tagOf(params_.modelId);
	model_.reset();
	if (!object) {
		stats_.modelErrors++;
		modelRefused_ = true;
		return;
	}
	/* load() replaces whatever held the tag (an id 4 back): that one is gone from the store. */
	std::erase_if(models_, [&](const HeldModel &m) { return ModelDirectory::tagOf(m.id) == tag; });
	directory_.byTag[tag].reset();
	if (!config_.models->load(tag, *object, params_.quantStep)) {
		stats_.modelErrors++;
		modelRefused_ = true;
		return;
	}
	while (models_.size() >= kHeldModels) {
		directory_.byTag[ModelDirectory::tagOf(models_.front().id)].reset();
		models_.pop_front();
	}
	models_.push_back({ params_.modelId, params_.modelSize, params_.modelCrc });
	directory_.byTag[tag] = std::move(object->priors);
	stats_.modelsReceived++;
	wantModel_ = false;
	/* Speak up at once: the sender codes MODEL records only for receivers that report the model. */
	lastHeartbeat_ = SessionTime{ INT64_MIN / 2 };
	events.push_back(ModelReceived{ params_.modelId, now - started_ });
}

void ReceiverSession::onKeyframe(const KeyframeMessage &m, SessionTime now, std::vector<ReceiverEvent> &events)
{
	/* Every frame a record names (its own and its reference) was a keyframe the sender sent. */
	const uint32_t oldest = m.records.back().frame;
	if (!firstFrame_)
		firstFrame_ = oldest;
	for (const CodedKeyframe &c : m.records) {
		if (c.frame >= *firstFrame_ && !decoder_.find(c.frame) && !wasDelivered(c.frame))
			known_.try_emplace(c.frame, Known{ false, now });
		if ((c.coding == KeyframeCoding::Predictive || c.coding == KeyframeCoding::ModelPredictive) &&
		    c.reference >= *firstFrame_ && !decoder_.find(c.reference) && !wasDelivered(c.reference))
			known_.try_emplace(c.reference, Known{ false, now });
	}

	/* A datagram all older than one seen before: a repair (or very late); what it resolves came back. */
	const bool behind = newestNamed_ && m.records.front().frame < *newestNamed_;
	if (!newestNamed_ || m.records.front().frame > *newestNamed_)
		newestNamed_ = m.records.front().frame;
	auto r = decoder_.decode(m, config_.models);
	if (!r) {
		if (r.error() == DecodeError::MissingReference) {
			stats_.missingReference++;
			/* A late copy of frames delivered already, its reference gone from the history, asks for nothing. */
			const bool late = allDelivered(m);
			if (!late)
				wakeQuietSequences(now);
			if (late) {
				stats_.duplicates++;
			} else if (trackingLosses() && !lostSequences_.empty()) {
				/* The reference may be in a datagram we asked (or will ask) for: try again when something resolves. */
				if (awaiting_.empty())
					awaitingSince_ = now;
				awaiting_.push_back({ m, behind });
				if (awaiting_.size() > kMaxAwaiting) {
					awaiting_.pop_front();
					wantIntra_ = true;
				}
			} else {
				wantIntra_ = true;
			}
		} else if (r.error() == DecodeError::UnknownModel) {
			/* Read with the priors, but the store lacks the model (or there is none). */
			stats_.unknownModel++;
			if (modelWanted())
				wantModel_ = true;
		} else {
			stats_.textureErrors++;
		}
	} else {
		const bool resolved = !r->empty();
		accept(m, std::move(*r), behind, now, events);
		/* Some of it resolved, some waits for a reference a repair may bring (found in review). */
		auto partial = [&](const KeyframeMessage &k) {
			return std::any_of(k.records.begin(), k.records.end(), [&](const CodedKeyframe &c) {
				/* The base frame's record resolves again whenever it comes: it never waits. */
				return c.frame >= *firstFrame_ && !(active_ && c.frame == params_.baseFrame) &&
				       !decoder_.find(c.frame) && !wasDelivered(c.frame);
			});
		};
		const bool waits = partial(m);
		if (waits)
			wakeQuietSequences(now);
		if (waits && trackingLosses() && !lostSequences_.empty() && awaiting_.size() < kMaxAwaiting) {
			if (awaiting_.empty())
				awaitingSince_ = now;
			awaiting_.push_back({ m, behind });
		}
		/* What waited for a reference may resolve now, and what waited behind it in turn. */
		for (bool progress = resolved; progress && !awaiting_.empty();) {
			progress = false;
			for (auto it = awaiting_.begin(); it != awaiting_.end();) {
				auto again = decoder_.decode(it->message, config_.models);
				if (!again && again.error() == DecodeError::MissingReference) {
					++it;
					continue;
				}
				/*
				 * Progress is what was delivered: a record older than the
				 * decoder's history resolves at every try and leaves it again.
				 */
				if (again && !again->empty() && accept(it->message, std::move(*again), it->behind, now, events) > 0)
					progress = true;
				if (again && partial(it->message)) {
					++it;
					continue;
				}
				it = awaiting_.erase(it);
			}
		}
		if (awaiting_.empty())
			awaitingSince_ = now;
		/*
		 * Nothing we know of is missing: the numbers already asked for were
		 * answered, or were not keyframes (a repair comes in a datagram of
		 * its own, so their own numbers never come), or were keyframes that
		 * nothing has named yet, whose repair was lost: those go quiet, not
		 * away, until a missing reference wakes them (found in CI under TSan:
		 * forgotten, they broke the chain until an intra record).
		 */
		if (awaiting_.empty() && std::none_of(known_.begin(), known_.end(), [&](const auto &k) {
			    return !k.second.resolved && !decoder_.find(k.first);
		    }))
			for (LostSequence &l : lostSequences_)
				l.quiet = l.quiet || l.nacks > 0;
	}

	/*
	 * Frames older than every record of this datagram can no longer come by
	 * redundancy; a repair may still bring them within sequenceRepairWait.
	 */
	const bool repairing = trackingLosses();
	for (auto it = known_.begin(); it != known_.end() && (it->first < oldest || known_.size() > kMaxKnownFrames);) {
		const bool settled = it->second.resolved || decoder_.find(it->first);
		if (!settled && repairing && known_.size() <= kMaxKnownFrames && now - it->second.since < config_.sequenceRepairWait) {
			++it;
			continue;
		}
		if (!settled)
			stats_.keyframesLost++;
		it = known_.erase(it);
	}
}

std::size_t ReceiverSession::accept(const KeyframeMessage &m, std::vector<KeyframeRecord> records, bool repaired,
				    SessionTime now, std::vector<ReceiverEvent> &events)
{
	/* Each frame once per session; only the base frame's record may come again (for the texture's sake). */
	std::erase_if(records, [&](const KeyframeRecord &k) {
		if (active_ && k.frame == params_.baseFrame)
			return false;
		/* Older than every frame remembered (the window is full): as good as delivered (found in review). */
		if (wasDelivered(k.frame)) {
			stats_.duplicates++;
			return true;
		}
		delivered_.insert(k.frame);
		return false;
	});
	while (delivered_.size() > kMaxDelivered)
		delivered_.erase(delivered_.begin());
	for (const KeyframeRecord &k : records) {
		stats_.keyframesReceived++;
		/*
		 * The base frame's record comes again and again, late: it says
		 * little of where the stream is, so it anchors only an empty
		 * window, and the first other record re-anchors it freely.
		 */
		const bool base = active_ && k.frame == params_.baseFrame;
		if (!anchorFrame_ || (anchorFromBase_ && !base)) {
			anchorFrame_ = k.frame;
			anchorAt_ = now;
			anchorFromBase_ = base;
		}
		if (k.frame != m.records.front().frame)
			stats_.keyframesRecovered++;
		if (repaired && !base)
			stats_.keyframesRepaired++;
		auto it = known_.find(k.frame);
		if (it != known_.end())
			it->second.resolved = true;
	}
	/* The base frame's record does not count: it resolves again whenever it comes. */
	const std::size_t delivered = static_cast<std::size_t>(std::count_if(records.begin(), records.end(), [&](const KeyframeRecord &k) {
		return !(active_ && k.frame == params_.baseFrame);
	}));
	if (records.empty())
		return 0;
	if (active_) {
		events.push_back(KeyframesReceived{ std::move(records) });
		return delivered;
	}
	pending_.insert(pending_.end(), records.begin(), records.end());
	if (pending_.size() > kMaxPendingKeyframes) {
		const auto excess = pending_.size() - kMaxPendingKeyframes;
		stats_.keyframesLost += excess;
		pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(excess));
	}
	return delivered;
}

/* ---- sequence repair (docs/protocol.md 11.15) ---------------------------- */

bool ReceiverSession::wasDelivered(uint32_t frame) const
{
	return delivered_.count(frame) || (delivered_.size() >= kMaxDelivered && frame < *delivered_.begin());
}

bool ReceiverSession::trackingLosses() const
{
	return config_.sequenceRepair && config_.returnPath && tracking_ && active_ && v2_;
}

bool ReceiverSession::repairingSequences() const
{
	return trackingLosses() && tokenSent_;
}

void ReceiverSession::gaveUp(uint32_t from, uint32_t to, SessionTime now)
{
	(void)now;
	const int32_t gap = distance(from, to);
	if (gap <= 0 || !trackingLosses() || static_cast<std::size_t>(gap) > kMaxLostSequences)
		return;
	for (uint32_t s = from; s != to; s++)
		lostSequences_.push_back({ s, 0, SessionTime{ INT64_MIN / 2 } });
	while (lostSequences_.size() > kMaxLostSequences)
		lostSequences_.pop_front();
}

void ReceiverSession::wakeQuietSequences(SessionTime now)
{
	/* What was quiet for sequenceRepairWait has left the list, whether or not a poll came since. */
	std::erase_if(lostSequences_,
		      [&](const LostSequence &l) { return l.quiet && now - l.nackedAt >= config_.sequenceRepairWait; });
	for (LostSequence &l : lostSequences_)
		l.quiet = false;
}

bool ReceiverSession::allDelivered(const KeyframeMessage &m) const
{
	return std::all_of(m.records.begin(), m.records.end(), [&](const CodedKeyframe &c) { return wasDelivered(c.frame); });
}

/* The lost numbers due a NACK, as offsets from the oldest of them; those out of NACKs (or long quiet) are dropped. */
std::optional<Nack> ReceiverSession::dueSequenceNack(SessionTime now)
{
	std::erase_if(lostSequences_, [&](const LostSequence &l) {
		return (l.nacks >= config_.maxSequenceNacks && now - l.nackedAt >= config_.sequenceNackRetry) ||
		       (l.quiet && now - l.nackedAt >= config_.sequenceRepairWait);
	});
	if (now - lastSequenceNack_ < config_.sequenceNackInterval)
		return std::nullopt;
	std::optional<uint32_t> base;
	Nack n{ 0, {}, kNackSequence };
	for (LostSequence &l : lostSequences_) {
		if (l.quiet || l.nacks >= config_.maxSequenceNacks || now - l.nackedAt < config_.sequenceNackRetry)
			continue;
		if (!base)
			base = l.sequence;
		const int32_t offset = distance(*base, l.sequence);
		if (offset < 0 || offset > 0xffff)
			continue;
		if (!n.ranges.empty() && n.ranges.back().first + n.ranges.back().length == offset) {
			n.ranges.back().length++;
		} else if (n.ranges.empty() || offset > n.ranges.back().first + n.ranges.back().length) {
			if (n.ranges.size() == kMaxNackRanges)
				break;
			n.ranges.push_back({ static_cast<uint16_t>(offset), 1 });
		} else {
			continue;
		}
		l.nacks++;
		l.nackedAt = now;
		stats_.sequenceNacks++;
	}
	if (!base || n.ranges.empty())
		return std::nullopt;
	n.fragmentCount = static_cast<uint16_t>(*base & kShortFieldMask);
	return n;
}

/* ---- return path -------------------------------------------------------- */

bool ReceiverSession::send(ReceiverPoll &out, PeerId peer, AmplificationBudget &budget, uint32_t session,
			   const Message &m)
{
	return send(out, peer, budget, DatagramHeader{ 0, session, sequence_ }, m);
}

bool ReceiverSession::send(ReceiverPoll &out, PeerId peer, AmplificationBudget &budget, const DatagramHeader &header,
			   const Message &m)
{
	auto bytes = encodeDatagram(header, m);
	if (!bytes)
		return false;
	const std::size_t onWire = bytes->size() + config_.sealGrowth;
	if (!budget.allows(onWire)) {
		stats_.amplificationLimited++;
		return false;
	}
	budget.onSent(onWire);
	sequence_++;
	const MessageType type = messageType(m);
	stats_.sent.add(type, bytes->size(), config_.ipHeaderSize);
	out.send.push_back(Outgoing{ std::move(*bytes), peer, type });
	return true;
}

/*
 * Until the handshake is done both ways (no token yet, or the token not yet
 * sent a few times) a lost HEARTBEAT would cost a whole interval, and on a
 * lossy link repairs wait for it: heartbeats go faster then.
 */
SessionTime ReceiverSession::heartbeatGap(uint64_t token, unsigned repeats) const
{
	return token == 0 || repeats > 0 ? std::min(config_.heartbeatInterval, config_.handshakeHeartbeatInterval)
					 : config_.heartbeatInterval;
}

Heartbeat ReceiverSession::heartbeat() const
{
	Heartbeat h;
	h.role = PeerRole::Receiver;
	h.state = (active_ ? kStateHasSession : 0) | (texture_.complete() ? kStateTextureComplete : 0) |
		  (v2_ && hasModel() ? kStateHasModel : 0) |
		  (v2_ && config_.sequenceRepair && config_.returnPath ? kStateSequenceRepair : 0);
	h.fragmentsHeld = texture_.receivedCount();
	h.lastFrame = rendered_;
	h.echoSequence = window_.newest();
	h.datagrams = static_cast<uint32_t>(stats_.received.total().datagrams);
	h.lost = static_cast<uint32_t>(window_.lost());
	h.challenge = challenge_;
	h.response = senderToken_;
	return h;
}

DatagramHeader ReceiverSession::v2Header() const
{
	return DatagramHeader{ v2Flags_, streamId_, sequence_, kVersion2 };
}

/*
 * Missing fragments of one object (the texture's or the model's) worth
 * asking for now, as ranges; exhausted when none has NACKs left.
 */
std::optional<Nack> ReceiverSession::dueNack(Repair &rep, uint16_t fragments, bool joinedLate, SessionTime now,
					     bool &exhausted)
{
	exhausted = true;
	/*
	 * A receiver that saw the stream from its start waits for the pass; one
	 * that joined late asks at once for everything it lacks (the sender
	 * leaves out what its running pass is still going to send).
	 */
	const bool lateAndEmpty = !rep.any && (joinedLate || now - rep.last >= config_.lateJoinGrace);
	const SessionTime stall = rep.stallAfter(config_.textureStall, config_.textureStallMost);
	if (!rep.any && !lateAndEmpty && now - rep.last < stall) {
		exhausted = false;
		return std::nullopt;
	}
	const bool stalled = lateAndEmpty || now - rep.last >= stall;
	const uint32_t limit = stalled ? fragments : rep.highest;
	Nack n;
	n.fragmentCount = fragments;
	for (uint32_t i = 0; i < fragments && i < rep.have.size(); i++) {
		if (rep.have[i])
			continue;
		if (rep.nackCount[i] < config_.maxNackRetries)
			exhausted = false;
		if (i >= limit || rep.nackCount[i] >= config_.maxNackRetries ||
		    now - rep.nackedAt[i] < config_.nackRetryInterval)
			continue;
		if (!n.ranges.empty() && n.ranges.back().first + n.ranges.back().length == i) {
			n.ranges.back().length++;
		} else {
			if (n.ranges.size() == kMaxNackRanges)
				break;
			n.ranges.push_back({ static_cast<uint16_t>(i), 1 });
		}
		rep.nackCount[i]++;
		rep.nackedAt[i] = now;
	}
	if (n.ranges.empty())
		return std::nullopt;
	return n;
}

ReceiverPoll ReceiverSession::poll(SessionTime now)
{
	ReceiverPoll out;
	flushHeld(now, out.events, false);
	/* A reference that no repair brought: the chain waits for an intra record instead. */
	if (!awaiting_.empty() && (now - awaitingSince_ >= config_.sequenceRepairWait || !trackingLosses() ||
				   lostSequences_.empty())) {
		stats_.sequenceRepairsAbandoned += awaiting_.size();
		awaiting_.clear();
		wantIntra_ = true;
	}
	maybeTakeOver(now, out.events);
	if (!config_.returnPath)
		return out;

	/* Newcomers: our challenge, and their token back once they sent one. Within their 3x budget. */
	for (Candidate &c : candidates_) {
		if (!c.anySequence || now - c.lastHeartbeat < heartbeatGap(c.token, c.tokenRepeats))
			continue;
		Heartbeat h;
		h.role = PeerRole::Receiver;
		h.echoSequence = c.newestSequence;
		h.challenge = c.challenge;
		h.response = c.token;
		if (send(out, c.peer, c.budget, c.session, Message{ h })) {
			c.tokenSent = c.token != 0;
			if (c.token != 0 && c.tokenRepeats > 0)
				c.tokenRepeats--;
		}
		c.lastHeartbeat = now;
	}
	/* Sealed under a key we lack: the SESSION brings the key (an unproven request brings the next repeat forward). */
	for (Candidate &c : candidates_) {
		if (!c.wantSession || now - c.lastSessionRequest < config_.sessionRequestInterval)
			continue;
		if (send(out, c.peer, c.budget, c.session, Message{ Request{ kRequestSession } }))
			stats_.requestsSent++;
		c.lastSessionRequest = now;
	}
	if (tagQuery_ && !tracking_ && now - tagQuery_->lastSeen < config_.sessionTimeout &&
	    now - tagQuery_->lastRequest >= config_.sessionRequestInterval) {
		const DatagramHeader h{ 0, tagQuery_->tag, sequence_, kVersion2 };
		if (send(out, tagQuery_->peer, tagQuery_->budget, h, Message{ Request{ kRequestSession } }))
			stats_.requestsSent++;
		tagQuery_->lastRequest = now;
	}
	if (!tracking_)
		return out;

	if (now - lastHeartbeat_ >= heartbeatGap(senderToken_, tokenRepeats_)) {
		/* A v2 stream's HEARTBEAT is v2 (long form): only there can kStateHasModel travel. */
		const DatagramHeader h = v2_ ? v2Header() : DatagramHeader{ 0, streamId_, sequence_ };
		if (send(out, senderPeer_, budget_, h, Message{ heartbeat() })) {
			tokenSent_ = senderToken_ != 0;
			if (senderToken_ != 0 && tokenRepeats_ > 0)
				tokenRepeats_--;
		}
		lastHeartbeat_ = now;
	}

	/* Ours lacks its SESSION, or took over and needs the base frame's keyframe that comes with a reply. */
	if ((!active_ || wantSessionReply_) && now - lastSessionRequest_ >= config_.sessionRequestInterval) {
		if (send(out, senderPeer_, budget_, streamId_, Message{ Request{ kRequestSession } })) {
			stats_.requestsSent++;
			if (tokenSent_)
				wantSessionReply_ = false;
		}
		lastSessionRequest_ = now;
	}
	/* Repairs are served to handshaken peers only: ask once the sender has its token back from us. */
	if (!active_ || !tokenSent_)
		return out;

	if (repairingSequences()) {
		if (auto n = dueSequenceNack(now)) {
			if (send(out, senderPeer_, budget_, v2Header(), Message{ std::move(*n) }))
				stats_.nacksSent++;
			lastSequenceNack_ = now;
		}
	}
	if (wantIntra_ && now - lastIntraRequest_ >= config_.intraRequestInterval) {
		if (send(out, senderPeer_, budget_, streamId_, Message{ Request{ kRequestIntra } }))
			stats_.requestsSent++;
		lastIntraRequest_ = now;
		wantIntra_ = false;
	}

	const bool wantTexture = !texture_.complete();
	const bool wantModel = modelWanted();
	if ((wantTexture || wantModel) && now - std::max(lastNack_, lastNackCheck_) >= config_.nackInterval) {
		/* Looked now, whether or not anything was due: the next look is nackInterval away. */
		lastNackCheck_ = now;
		/* One NACK per look, the texture's first: the picture needs it, the model only saves bytes. */
		bool nacked = false;
		bool exhausted = false;
		if (wantTexture) {
			if (auto n = dueNack(textureRepair_, params_.fragmentCount, joinedLate_, now, exhausted)) {
				if (send(out, senderPeer_, budget_, streamId_, Message{ std::move(*n) }))
					stats_.nacksSent++;
				lastNack_ = now;
				nacked = true;
			} else if (exhausted && now - lastTextureRequest_ >= config_.textureRequestInterval) {
				if (send(out, senderPeer_, budget_, streamId_, Message{ Request{ kRequestTexture } }))
					stats_.requestsSent++;
				lastTextureRequest_ = now;
				std::fill(textureRepair_.nackCount.begin(), textureRepair_.nackCount.end(), 0);
			}
		}
		/*
		 * The model's pass starts behind the SESSION that names it: a late
		 * joiner waits lateJoinGrace like one that saw the SESSION first.
		 * Object 1 exists in v2 only, so these go in a v2 long header.
		 */
		if (!nacked && wantModel) {
			exhausted = false;
			if (auto n = dueNack(modelRepair_, params_.modelFragments, false, now, exhausted)) {
				n->object = kNackModel;
				if (send(out, senderPeer_, budget_, v2Header(), Message{ std::move(*n) }))
					stats_.nacksSent++;
				lastNack_ = now;
			} else if (exhausted && now - lastModelRequest_ >= config_.textureRequestInterval) {
				if (send(out, senderPeer_, budget_, v2Header(), Message{ Request{ kRequestModel } }))
					stats_.requestsSent++;
				lastModelRequest_ = now;
				wantModel_ = false;
				std::fill(modelRepair_.nackCount.begin(), modelRepair_.nackCount.end(), 0);
			}
		}
	}
	/* MODEL keyframes we could not resolve: the sender is coding with a model we lack. */
	if (wantModel_ && wantModel && now - lastModelRequest_ >= config_.modelRequestInterval) {
		if (send(out, senderPeer_, budget_, v2Header(), Message{ Request{ kRequestModel } }))
			stats_.requestsSent++;
		lastModelRequest_ = now;
		wantModel_ = false;
	}
	if (!wantModel)
		wantModel_ = false;
	return out;
}

SessionTime ReceiverSession::nextWakeup() const
{
	SessionTime t = kNever;
	for (const Held &h : held_)
		t = std::min(t, h.arrived + config_.reorderHold);
	/* A newcomer may take over once ours has been silent long enough, or be forgotten. */
	for (const Candidate &c : candidates_) {
		t = std::min(t, c.lastSeen + config_.sessionTimeout + std::chrono::milliseconds(1));
		/* Only while it is still live then; after that it waits for its next datagram. */
		SessionTime when = std::max(lastAccepted_ + config_.takeoverSilence, c.lastSeen);
		if (config_.returnPath && !budget_.validated())
			when = std::min(when, std::max(started_ + config_.validationGrace, c.lastSeen));
		if (c.anySequence && proven(c) && tracking_ && when <= c.lastSeen + config_.candidateLive)
			t = std::min(t, when);
		if (config_.returnPath && c.anySequence)
			t = std::min(t, c.lastHeartbeat + heartbeatGap(c.token, c.tokenRepeats));
		if (config_.returnPath && c.wantSession)
			t = std::min(t, c.lastSessionRequest + config_.sessionRequestInterval);
	}
	if (config_.returnPath && tagQuery_ && !tracking_) {
		const SessionTime ask = tagQuery_->lastRequest + config_.sessionRequestInterval;
		if (ask < tagQuery_->lastSeen + config_.sessionTimeout)
			t = std::min(t, ask);
	}
	if (!config_.returnPath || !tracking_)
		return t;
	t = std::min(t, lastHeartbeat_ + heartbeatGap(senderToken_, tokenRepeats_));
	if (!active_ || wantSessionReply_)
		t = std::min(t, lastSessionRequest_ + config_.sessionRequestInterval);
	if (active_ && tokenSent_ && wantIntra_)
		t = std::min(t, lastIntraRequest_ + config_.intraRequestInterval);
	if (!awaiting_.empty())
		t = std::min(t, awaitingSince_ + config_.sequenceRepairWait);
	if (repairingSequences())
		for (const LostSequence &l : lostSequences_)
			if (!l.quiet)
				t = std::min(t, std::max(l.nackedAt + config_.sequenceNackRetry, lastSequenceNack_ + config_.sequenceNackInterval));
	if (active_ && tokenSent_ && (!texture_.complete() || modelWanted()))
		t = std::min(t, std::max(lastNack_, lastNackCheck_) + config_.nackInterval);
	if (active_ && tokenSent_ && wantModel_ && modelWanted())
		t = std::min(t, lastModelRequest_ + config_.modelRequestInterval);
	return t;
}

} /* namespace facewire::protocol */
