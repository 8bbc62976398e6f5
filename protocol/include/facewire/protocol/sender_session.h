/* SPDX-License-Identifier: MIT */
/* The sender daemon's session logic: what to send when, paced, with repairs; no I/O. */
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <span>
#include <vector>

#include "facewire/protocol/datagram.h"
#include "facewire/protocol/errors.h"
#include "facewire/protocol/amplification_budget.h"
#include "facewire/protocol/keyframe_encoder.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/path_token.h"
#include "facewire/protocol/result.h"
#include "facewire/protocol/session_clock.h"
#include "facewire/protocol/texture_fragmenter.h"

namespace facewire::protocol {

struct SenderConfig {
	/* Random per session, chosen by the caller (a new one after every restart). */
	uint32_t sessionId = 0;
	/*
	 * The stream's wire format, 1 or 2 (docs/protocol.md section 11); the
	 * return path is read in either. v2: a CRC-32C trailer only with
	 * wireCrc (for a transport without a checksum of its own), and the long
	 * header for SESSION, HEARTBEAT, BYE and whenever the last long one is
	 * longHeaderInterval old, so a receiver that missed the SESSION learns
	 * the full session id within that; and every datagram for the first
	 * longHeaderStart of the session and, to a unicast destination, until
	 * it answers.
	 */
	uint8_t wireVersion = kVersion2;
	bool wireCrc = false;
	/*
	 * v2: PREDICTIVE records take each point's residual against its parent
	 * in the prediction tree (docs/protocol.md 11.17): 9-13% fewer residual
	 * bits than the chain. v1 always chains, whatever this says.
	 */
	PointPrediction prediction = PointPrediction::Tree;
	SessionTime longHeaderInterval = std::chrono::seconds(1);
	SessionTime longHeaderStart = std::chrono::seconds(3);
	/*
	 * The first datagram's sequence number: random per session, chosen by
	 * the caller, so that "echo a sequence number we sent" proves a peer
	 * sees the stream rather than that it guessed 0.
	 */
	uint32_t initialSequence = 0;
	/* Keys the address-bound handshake tokens; random per run, chosen by the caller. */
	TokenKey tokenKey{};
	/*
	 * The destination is a group (multicast) whose members may have no way
	 * back: what one member reports must not lower the others' protection,
	 * so loss reports may raise redundancy but never lower it.
	 */
	bool groupDestination = false;
	/* Records per KEYFRAME datagram: the new one and redundancy - 1 before it (the most, when adaptive). */
	unsigned redundancy = 3;
	/*
	 * Fit the records per datagram to the loss handshaken receivers report
	 * in their HEARTBEATs: 2 while every one reports under 2% loss, else
	 * `redundancy`; 1 while none of them has the texture yet (and loss is
	 * low), to give the texture room. Without reports (no return path) it
	 * stays at `redundancy`.
	 */
	bool adaptiveRedundancy = true;
	/* A lower redundancy is taken only after the loss stayed low this long; a higher one at once. */
	SessionTime redundancyHold = std::chrono::seconds(3);
	unsigned intraPeriod = 32;
	/*
	 * The intra period while every handshaken receiver that reports repairs
	 * by sequence and none reports 5% loss or more (v2, not to a group): one
	 * that misses a reference asks for an intra record (REQUEST), so the
	 * periodic ones are only for a receiver that cannot ask. 0: intraPeriod
	 * always.
	 */
	unsigned intraPeriodRepaired = 256;
	/* SESSION to the stream destination this often, for receivers that join late. */
	SessionTime sessionRepeat = std::chrono::seconds(1);
	/* The repeat interval once a handshaken peer exists (it asks when it needs SESSION). */
	SessionTime sessionRepeatHandshaken = std::chrono::seconds(1);
	/*
	 * On a rated link the repeats take at most this share of it: a SESSION
	 * is about 100 bytes on the wire, 40% of 2 kbit/s at one a second, which
	 * left a group's texture no room (every 4 s there, 2 s at 4 kbit/s).
	 */
	double sessionRepeatShare = 0.1;
	/* The least gap between two SESSIONs however they are asked for. */
	SessionTime minSessionGap = std::chrono::milliseconds(200);
	/*
	 * The whole texture again this long after the last pass ended; 0 =
	 * never. Skipped while the destination answers (a unicast destination
	 * that is handshaken asks for what it lacks), never for a group.
	 */
	SessionTime textureRepeat = std::chrono::seconds(10);
	/* Link rate, UDP/IP headers included; 0 = unlimited. */
	double maxKbps = 0;
	std::size_t ipHeaderSize = kUdpIpv4HeaderSize;
	/* Bytes the channel adds to each datagram (the secure mode's tag, 12; SESSION 28): budgets count the wire. */
	std::size_t sealGrowth = 0;
	std::size_t sessionSealGrowth = 0;
	/* BASE_TEXTURE payload per datagram; 0 = chosen from maxKbps (an eighth of a second's budget). */
	uint16_t fragmentSize = 0;
	/* HEARTBEAT to the stream destination after this long without sending anything; 0 = never. */
	SessionTime heartbeatInterval = std::chrono::seconds(1);
	/* A HEARTBEAT with the capture clock to the stream destination at least this often; 0 = never. */
	SessionTime clockReportInterval = std::chrono::seconds(5);
	/*
	 * ... and this often while the destination answers: it has proved its
	 * freshness by the challenge, so the clock is only for its latency
	 * figures and the slips (which still go at clockSlipInterval).
	 */
	SessionTime clockReportIntervalAnswered = std::chrono::seconds(15);
	SessionTime clockSlipInterval = std::chrono::seconds(1);
	std::size_t maxPeers = 32;
	SessionTime peerTimeout = std::chrono::seconds(10);
	/* Repairs of one fragment to one peer (NACK or REQUEST) per repairWindow. */
	unsigned maxRepairsPerFragment = 4;
	SessionTime repairWindow = std::chrono::seconds(10);
	/* A HEARTBEAT proves the peer sees the stream when it echoes one of our last this many sequences. */
	uint32_t handshakeEchoWindow = 1u << 16;
	/*
	 * v2 sequence repair (docs/protocol.md 11.15): the new records of the
	 * last this many KEYFRAME datagrams to the stream destination are kept,
	 * and sent again to a handshaken peer that NACKs their sequence numbers
	 * (object kNackSequence), at most maxSequenceRepairs times per datagram
	 * and peer. While every reporting peer says it NACKs sequences
	 * (HEARTBEAT kStateSequenceRepair) and loss is low, adaptive redundancy
	 * sends one record per datagram instead of two. 0: none kept, the
	 * NACKs are ignored, and redundancy never goes below 2 for them.
	 */
	std::size_t repairHistory = 64;
	unsigned maxSequenceRepairs = 5;
	/*
	 * Keyframes waiting for the rate limit. Beyond it one is dropped: the
	 * one the receiver's interpolation between its neighbours misses least
	 * (never the newest). Records are coded when they go, so a dropped one
	 * is never a reference, and a backlog goes in one datagram.
	 */
	std::size_t keyframeQueue = 8;
	/*
	 * With maxKbps, while a texture or model pass (or repair) waits: the
	 * most of the one-second window keyframe datagrams may take, so that
	 * a keyframe stream as fast as the link still leaves the texture a
	 * share (docs/protocol.md 6d, "Rate"). 1: keyframes take what they need.
	 */
	double keyframeShare = 0.75;
	/*
	 * Several keyframes per datagram: a new keyframe waits up to this long
	 * for others to share its datagram (0: each goes alone, at once). The
	 * datagram then carries the new ones and, as redundancy, the new ones
	 * of the redundancy - 1 datagrams before it (as many as fit in
	 * kMaxRecords), so a loss costs nothing as before. Saves the 48 bytes
	 * of headers a datagram costs (UDP/IPv4, ours, point count and frame);
	 * receivers need that much more playout delay (--jitter-ms).
	 */
	SessionTime maxDelay{ 0 };
	/*
	 * With no handshaken peer to say it holds the model (no return path),
	 * MODEL records start this long after the model's first pass ended:
	 * SESSION repeats name the model meanwhile, and a receiver that missed
	 * fragments cannot ask. With handshaken peers, when every one of them
	 * reports holding it.
	 */
	SessionTime modelHold = std::chrono::seconds(2);
	/* REQUEST intra is honoured at most this often, whoever asks (intra records cost ~2x). */
	SessionTime intraRequestGap = std::chrono::seconds(1);
	/* The least gap between two challenge replies to one unproven peer. */
	SessionTime challengeReplyGap = std::chrono::milliseconds(100);
	/*
	 * With maxKbps: what all unproven strangers together may take of the
	 * link (challenge replies), so that they cannot starve the stream; the
	 * configured destination, unproven, has the same share again of its own.
	 */
	double unprovenShare = 0.05;
	/* An unproven REQUEST SESSION brings the next repeat forward, but not closer than this to the last one. */
	SessionTime unprovenSessionGap = std::chrono::seconds(1);
	/*
	 * Datagrams one session may send before it must give way to a new
	 * session id: the sequence (and the secure mode's nonce) never wraps.
	 * BYE may still go past it.
	 */
	uint64_t maxDatagrams = (uint64_t{ 1 } << 32) - (uint64_t{ 1 } << 20);
};

struct SenderStats {
	TrafficCounters sent;
	TrafficCounters received;
	uint64_t malformed = 0;		/* datagrams from peers that did not decode */
	uint64_t wrongSession = 0;	/* decoded, but not for this session id */
	uint64_t unexpected = 0;	/* message types a sender does not take */
	uint64_t refused = 0;		/* requests/NACKs from peers that are not handshaken */
	uint64_t challengesSent = 0;	/* HEARTBEATs carrying a token to an unproven peer */
	uint64_t amplificationLimited = 0;	/* datagrams held back: an unproven peer's 3x budget */
	uint64_t unprovenLimited = 0;	/* challenge replies held back: the unproven share of the link */
	uint64_t intraRequestsIgnored = 0;	/* REQUEST intra within intraRequestGap of the last one */
	uint64_t handshakes = 0;	/* peers that proved themselves */
	uint64_t repairsSent = 0;	/* fragments sent to a peer on NACK or REQUEST */
	uint64_t repairsCapped = 0;	/* fragments not sent again: maxRepairsPerFragment reached */
	uint64_t repairsInPass = 0;	/* asked for, but the running stream pass is still to send them */
	uint64_t requestsInPass = 0;	/* texture REQUESTs from peers holding all the first pass has sent */
	uint64_t sequenceRepairs = 0;	/* KEYFRAME datagrams sent to a peer on a sequence NACK */
	uint64_t sequenceRepairRecords = 0;	/* records in them */
	uint64_t sequenceRepairsCapped = 0;	/* sequences not repaired again: maxSequenceRepairs reached */
	uint64_t sequenceRepairsUnknown = 0;	/* sequences NACKed that name no KEYFRAME datagram still kept */
	uint64_t modelsSet = 0;		/* shape models the session named (setModel) */
	uint64_t modelPasses = 0;	/* complete passes of the current model to the stream destination */
	uint64_t modelRepairsSent = 0;	/* model fragments sent to a peer on NACK or REQUEST */
	uint64_t keyframesDropped = 0;	/* queue overflow under the rate limit (the least missed one each time) */
	uint64_t keyframesShareLimited = 0;	/* times keyframes began to wait for their share beside a pass */
	uint64_t keyframesSent = 0;
	uint64_t texturePasses = 0;	/* complete passes to the stream destination */
	uint64_t textureRepeatsSkipped = 0;	/* repeat passes not sent: the destination answers */
	SessionTime maxKeyframeDelay{ 0 };	/* longest time a keyframe waited for the rate limit */
	/*
	 * What KEYFRAME datagrams' bytes went on (UDP/IP headers are
	 * ipHeaderSize each): our header and CRC, the fixed body (frame, and
	 * v1's point count), the new records, and the redundant ones (the
	 * datagram's size less its size with the new records alone).
	 */
	struct KeyframeParts {
		uint64_t header = 0, fixed = 0, newRecords = 0, redundant = 0;
	} keyframeParts;
	unsigned redundancy = 0;		/* records per KEYFRAME datagram now */
	unsigned intraPeriod = 0;		/* records per periodic intra one now (0: only the first) */
	uint64_t redundancyChanges = 0;
	double reportedLoss = 0;		/* the worst handshaken receiver's, smoothed */
	std::size_t maxWindowBytes = 0;		/* the busiest 1 s on the wire (with maxKbps) */
	/*
	 * Where the link went, wire bytes (sealing and UDP/IP headers
	 * included): KEYFRAME datagrams to the stream destination (the base
	 * frame's sent again with SESSION among them); texture and model
	 * passes to it; repairs (fragments, the base keyframe and KEYFRAME
	 * datagrams sent to one peer); control (SESSION, HEARTBEAT, BYE).
	 */
	struct LinkSplit {
		uint64_t keyframes = 0, texture = 0, model = 0, repairs = 0, control = 0;
		uint64_t total() const { return keyframes + texture + model + repairs + control; }
	} split;
	std::size_t peers = 0;
	std::size_t handshakenPeers = 0;
};

/*
 * Feed it keyframes and the peers' datagrams, call poll() at nextWakeup() or
 * whenever something came in, and send what poll() returns. Every datagram
 * gets its sequence number when poll() hands it out, so sequence order is
 * send order.
 */
class SenderSession
{
public:
	explicit SenderSession(const SenderConfig &config);

	/*
	 * Starts the session: the texture's fields of params are filled in from
	 * texture (the returned params are what SESSION carries). BadValue for an
	 * empty texture or params the wire cannot carry.
	 */
	Result<SessionParams, EncodeError> start(const SessionParams &params, std::vector<uint8_t> texture,
						 SessionTime now);

	/*
	 * v2: the session's shape model from now on (docs/protocol.md 11.10):
	 * SESSION names it (sent again at once), its object goes to the stream
	 * destination in a pass after the texture's, like the texture, and is
	 * repaired on NACK (object kNackModel) and REQUEST (kRequestModel) of
	 * handshaken peers. MODEL records of it and of the model before it may
	 * be pushed once modelReady() says so. ids go up by one (1..255, then
	 * 1). Returns its fragment count; BadValue in v1, before start(), for id
	 * 0, an id that is not the previous + 1, empty or oversized bytes, or
	 * priors without coefficients.
	 */
	Result<std::size_t, EncodeError> setModel(uint8_t id, std::vector<uint8_t> object, const ModelRecordPriors &priors,
						  SessionTime now);
	/* Whether receivers hold model id: MODEL records of it may go (see modelHold). */
	bool modelReady(uint8_t id, SessionTime now) const;

	/*
	 * Queues the keyframe; it goes out at the next poll(), ahead of texture
	 * fragments, once it is due: maxDelay after now, or at sendBy when the
	 * caller knows when receivers need it (the display time of the first
	 * frame after the keyframe before it, less the transit). A record goes
	 * with the others held when the first of them is due. sendBy is capped
	 * at now + maxDelay + the lookahead's frames, the most a receiver's
	 * playout delay covers; a sendBy already past sends at the next poll.
	 */
	Result<std::size_t, EncodeError> pushKeyframe(const KeyframeRecord &record, SessionTime now,
						      std::optional<SessionTime> sendBy = std::nullopt);

	/*
	 * Frame `frame` was captured at `wallMicros` (microseconds since the
	 * Unix epoch, the sender's wall clock). The newest one goes out in
	 * sender HEARTBEATs, so receivers can tell capture-to-display latency.
	 * A `slipped` clock (frames no longer at frame / fps from the last
	 * report: the source fell behind) is reported soon, at most once per
	 * clockSlipInterval.
	 */
	void setCaptureClock(uint32_t frame, uint64_t wallMicros, bool slipped = false);

	/* A datagram from a receiver (HEARTBEAT, NACK, REQUEST). */
	void onDatagram(PeerId from, std::span<const uint8_t> bytes, SessionTime now);

	/*
	 * The peer that is the configured destination, if the transport can
	 * tell (a unicast address seen as a source, a TCP connection). Its
	 * challenge replies draw on a share of their own: strangers, however
	 * many, cannot keep it waiting for its token. None: every peer is a
	 * stranger until proven (multicast).
	 */
	void setDestination(std::optional<PeerId> peer) { destination_ = peer; }

	/* Everything due now that the rate allows. */
	std::vector<Outgoing> poll(SessionTime now);

	/*
	 * The BYE to send; the session is over after it. The caller sends it
	 * `copies` times (a lost BYE only delays a receiver's exit): the rate's
	 * window counts them all.
	 */
	std::vector<Outgoing> stop(SessionTime now, ByeReason reason = ByeReason::Normal, unsigned copies = 1);
	/* When `copies` BYEs fit the rate's window: an end that can wait (the input's) waits for it, so BYE keeps to the rate too. */
	SessionTime byeReady(unsigned copies, SessionTime now);

	/* When poll() next has something to do; kNever when stopped. */
	SessionTime nextWakeup() const;

	const SenderStats &stats() const { return stats_; }
	const SenderConfig &config() const { return config_; }
	bool running() const { return running_; }
	/* maxDatagrams were sent: nothing more goes out; start a new session (new id). */
	bool exhausted() const { return datagramsSent_ >= config_.maxDatagrams; }
	const SessionParams &params() const { return params_; }
	/*
	 * The part of the window keyframes may take beside a pass, as applied:
	 * config().keyframeShare, lowered so the rest holds a fragment and a
	 * HEARTBEAT, at least a quarter; 1 when unlimited (or a fragment can
	 * never fit). Known once start() chose the fragment size.
	 */
	double keyframeShare() const;

private:
	struct Peer {
		SessionTime lastSeen{ 0 };
		bool handshaken = false;
		AmplificationBudget budget;
		/* Its HEARTBEAT's challenge, to send back with our token. */
		bool wantChallengeReply = false;
		uint64_t challenge = 0;
		SessionTime challengedSince{ 0 };	/* when its wait for a reply began */
		SessionTime lastChallengeReply{ INT64_MIN / 2 };
		SessionTime lastSessionReply{ INT64_MIN / 2 };
		bool wantSession = false;
		/* It asked for texture fragments: the base frame's points go with them. */
		bool wantBase = false;
		bool baseSent = false;	/* since the receiver at this address last (re)validated */
		SessionTime lastBaseSent{ INT64_MIN / 2 };
		std::vector<uint8_t> repairs;	/* per fragment: times sent to this peer this window */
		SessionTime repairsSince{ 0 };
		std::vector<bool> queued;
		std::deque<uint16_t> repairQueue;
		/* Texture fragments its last HEARTBEAT (from a handshaken peer) said it holds. */
		uint16_t fragmentsHeld = 0;
		/* The model its HEARTBEATs say it holds (0: none), and its model repairs. */
		uint8_t heldModel = 0;
		std::vector<uint8_t> modelRepairs;
		std::vector<bool> modelQueued;
		std::deque<uint16_t> modelRepairQueue;
		/* Its HEARTBEATs say it NACKs lost sequence numbers; the KEYFRAME datagrams it asked for. */
		bool repairsSequences = false;
		std::deque<uint32_t> sequenceRepairQueue;
		uint8_t sequenceRepairDone = 0;	/* records of the front entry already sent one by one */
		/* Loss from its HEARTBEATs: the counters of the last one, and a smoothed fraction. */
		bool reported = false;
		bool measured = false;	/* two reports: one interval's loss is known */
		bool hasTexture = false;
		/* Its last HEARTBEAT that echoed the stream said it holds the SESSION. */
		bool reportsSession = false;
		uint32_t lastDatagrams = 0, lastLost = 0;
		double loss = 0;
		/* Datagrams sent before the newest it had seen at its last report (index, not sequence). */
		uint64_t echoedAtReport = 0;
	};

	double bytesPerSecond() const { return config_.maxKbps * 1000.0 / 8.0; }
	bool limited() const { return config_.maxKbps > 0; }
	/* The configured repeat interval, stretched so that repeats of wireBytes keep to sessionRepeatShare. */
	SessionTime sessionRepeatGap(SessionTime configured, std::size_t wireBytes) const;
	void bringSessionForward(SessionTime now);
	void refill(SessionTime now);
	std::size_t windowBytes(SessionTime now);
	bool priorityFits(std::size_t size, SessionTime now);
	bool keyframeFits(std::size_t size, SessionTime now);
	bool shareApplies() const;
	void refillKeyframeShare(SessionTime now);
	double keyframeTokensAt(SessionTime now) const;
	SessionTime keyframeShareReady(std::size_t size, SessionTime now) const;
	SessionTime windowReady(std::size_t size, SessionTime now);
	double bestRoom() const;
	/* A texture or model pass, or a repair of them, waits for the link: keyframes keep to their share. */
	bool passWaiting() const;
	/* The queued keyframe to drop on overflow (see keyframeQueue). */
	std::size_t thinningVictim() const;
	bool textureFits(std::size_t size, SessionTime now);
	void charge(std::size_t size, bool priority, bool keyframe, SessionTime now);

	/*
	 * How a datagram is paced: the window only; the window and, beside a
	 * pass, the keyframes' share of it; the texture's bucket and reserve;
	 * or not at all (BYE).
	 */
	enum class Lane { Priority, Keyframe, Texture, Unpaced };
	enum class SendVerdict { Sent, RateLimited, Amplification, UnprovenShare, Exhausted, EncodeFailed };
	/*
	 * The one place a datagram leaves: sequence number, rate (window and
	 * bucket), an unproven peer's 3x budget and the session's datagram
	 * limit are all checked here, and nowhere else.
	 */
	SendVerdict sendBaseKeyframe(std::vector<Outgoing> &out, std::optional<PeerId> to, SessionTime now);
	/* Adds a sent KEYFRAME datagram to stats_.keyframeParts; fresh: its new records. */
	void countParts(std::span<const uint8_t> sent, std::vector<CodedKeyframe> fresh);
	/* The header the next datagram of this type gets (its form, in v2). */
	DatagramHeader header(MessageType type, uint32_t sequence, SessionTime now) const;
	SendVerdict trySend(std::vector<Outgoing> &out, const Message &message, std::optional<PeerId> to, Lane lane,
			    SessionTime now);
	bool echoValid(uint32_t echo) const;
	std::vector<PeerId> challengeOrder(SessionTime now) const;
	/* A unicast destination that is handshaken: it asks for what it lacks. */
	bool destinationAnswers() const;
	SessionTime clockInterval() const;
	SessionTime slipInterval() const;
	SessionTime replyGap(const Peer &p) const;
	SessionTime shareReady(int bucket) const;
	/* The first pass of a layered texture's coarse layer is still going out on a rated link (docs/protocol.md 11.16). */
	bool coarseLayerPending(SessionTime now) const;
	/* The unicast destination answers, or says it holds the SESSION (echoing the stream). */
	bool destinationHoldsSession() const;
	uint32_t coarseLastFragment() const;
	Peer *peer(PeerId id, SessionTime now);
	void expirePeers(SessionTime now);
	void queueRepair(Peer &p, uint16_t index, SessionTime now);
	void queueModelRepair(Peer &p, uint16_t index, SessionTime now);
	void sendModel(std::vector<Outgoing> &out, bool &blocked, SessionTime now);
	void onLossReport(PeerId id, Peer &p, const Heartbeat &h, SessionTime now);
	Heartbeat heartbeat() const;
	void adaptRedundancy(SessionTime now);
	void adaptIntraPeriod();

	SenderConfig config_;
	SenderStats stats_;
	bool running_ = false;
	SessionParams params_;
	std::optional<TextureFragmenter> texture_;
	KeyframeEncoder encoder_;
	uint32_t sequence_ = 0;
	uint64_t datagramsSent_ = 0;
	/*
	 * Which datagrams went to one peer only, by send index: each is a gap
	 * in every other receiver's sequence. A report counts the gaps below
	 * the newest sequence it has seen, so the ones to subtract are those
	 * sent between its last two echoes, not between the two reports'
	 * arrival (replies sent while a report was on its way would be
	 * counted a report early, and show as loss in the next one).
	 */
	struct Unicast {
		uint64_t index;
		PeerId to;
	};
	std::deque<Unicast> unicasts_;
	uint64_t unicastsBetween(uint64_t from, uint64_t to, PeerId except) const;
	std::optional<PeerId> destination_;
	/* The unproven share's bucket: [0] the strangers', [1] the configured destination's. */
	double unprovenTokens_[2] = { 0, 0 };
	SessionTime unprovenRefilled_{ 0 };
	SessionTime lastIntra_{ INT64_MIN / 2 };
	uint32_t lastFrame_ = 0;

	/* Coded when it goes, by a copy of encoder_ kept only if it went. */
	struct QueuedKeyframe {
		KeyframeRecord record;
		SessionTime pushed;
		SessionTime due;
	};
	std::deque<QueuedKeyframe> keyframes_;
	/* The new records of the last repairHistory KEYFRAME datagrams, by sequence, oldest first. */
	struct SentKeyframes {
		uint32_t sequence;
		std::vector<CodedKeyframe> records;
		std::map<PeerId, uint8_t> repairs;	/* times sent again to each peer */
	};
	std::deque<SentKeyframes> sentKeyframes_;
	void rememberKeyframes(uint32_t sequence, std::vector<CodedKeyframe> records);
	void queueSequenceRepair(PeerId id, Peer &p, SentKeyframes &kept);
	const SentKeyframes *keptKeyframes(uint32_t sequence) const;
	void sendSequenceRepairs(std::vector<Outgoing> &out, SessionTime now);
	/* The new records of the last datagrams sent, newest first (the next one's redundancy). */
	std::deque<std::vector<CodedKeyframe>> sentGroups_;
	SessionTime lastPoll_{ 0 };
	bool keyframesDue(SessionTime now) const;
	/* Held keyframes go once this many wait (the next would not fit beside their redundancy, or the queue is full). */
	std::size_t holdLimit() const { return std::max<std::size_t>(1, std::min<std::size_t>(kMaxRecords / 2, config_.keyframeQueue)); }
	/* When the held keyframes go: the earliest due of them (dropping one never delays the rest). */
	SessionTime heldDue() const;
	SessionTime lookaheadTime() const;
	bool keyframesShareBlocked_ = false;
	/* While stop() sends what is held: the window's room its BYEs need. */
	std::size_t stopReserve_ = 0;
	std::size_t byeSize(unsigned copies) const
	{
		return (kOverhead + kByeBodySize + config_.sealGrowth + config_.ipHeaderSize) * copies;
	}
	std::size_t lastTriedSize_ = 0;	/* the last datagram trySend encoded, before sealing */
	/* The keyframes' share beside a pass: a bucket at keyframeShare() of the rate (keyframeFits). */
	double keyframeTokens_ = 0;
	SessionTime keyframeShareRefilled_{ 0 };
	/* Keyframes found no room even alone: not tried again before this, unless a pass began or ended. */
	SessionTime keyframeRetry_{ INT64_MIN / 2 };
	bool keyframeRetryPass_ = false;
	/* Wire bytes of the keyframe datagram that found no room (0: none waits): the texture leaves it that room. */
	std::size_t keyframeWaiting_ = 0;
	/* At most `most` records of the queue's front. */
	void sendHeldKeyframes(std::vector<Outgoing> &out, SessionTime now, Lane lane, std::size_t most = SIZE_MAX);

	SessionTime nextSession_{ 0 };
	SessionTime lastSession_{ INT64_MIN / 2 };
	/* The last SESSION's size on the wire, which spaces the repeats that unproven askers bring forward. */
	std::size_t lastSessionWireBytes_ = 0;
	SessionTime lastSent_{ 0 };
	SessionTime lastLong_{ INT64_MIN / 2 };	/* v2: when a long header last went out */
	/* Stream pass over the texture: the next index, or none. */
	std::optional<uint16_t> passIndex_;
	SessionTime nextPass_ = kNever;

	/* Pacing: a token bucket for smoothness, a one-second window for the hard limit. */
	double tokens_ = 0;
	SessionTime refilled_{ 0 };
	struct WindowEntry {
		SessionTime sent;
		std::size_t size;
		bool priority;	/* anything but texture: what the texture must leave room for */
		bool keyframe;	/* the stream's KEYFRAME datagrams (not repairs): their share */
	};
	std::deque<WindowEntry> window_;
	std::size_t windowSum_ = 0;
	std::size_t priorityWindowSum_ = 0;
	std::size_t keyframeWindowSum_ = 0;
	SessionTime started_{ 0 };
	SessionTime lastKeyframePushed_{ 0 };
	/* The base frame's record, intra, repeated with SESSION replies and texture passes. */
	std::optional<KeyframeMessage> baseKeyframe_;
	std::size_t lastKeyframeSize_ = 0;	/* the largest keyframe datagram so far (intra ones) */
	double meanKeyframeSize_ = 0;		/* running mean over the last ~64 */
	uint64_t keyframesSized_ = 0;

	std::map<PeerId, Peer> peers_;

	/*
	 * v2 shape model: the current one's object, cut like the texture; the
	 * priors of it and of the one before, which KEYFRAMEs are coded with.
	 */
	std::optional<TextureFragmenter> model_;
	uint8_t modelId_ = 0;
	uint8_t previousModelId_ = 0;
	bool previousReady_ = false;
	ModelDirectory directory_;
	std::optional<uint16_t> modelPassIndex_;
	SessionTime nextModelPass_ = kNever;
	SessionTime modelPassEnded_ = kNever;
	/* The first SESSION naming the current model: a HEARTBEAT echoing it or later speaks of this model. */
	bool modelSessionSent_ = false;
	uint32_t modelSessionSequence_ = 0;

	SessionTime lowLossSince_ = kNever;
	uint32_t clockFrame_ = 0;
	uint64_t clockTime_ = 0;
	bool clockSlipped_ = false;
	SessionTime lastClockReport_{ INT64_MIN / 2 };
};

} /* namespace facewire::protocol */
