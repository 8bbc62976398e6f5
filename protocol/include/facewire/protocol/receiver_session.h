/* SPDX-License-Identifier: MIT */
/* The receiver daemon's session logic: ordering, resync, repair requests; no I/O. */
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <variant>
#include <vector>

#include "facewire/protocol/amplification_budget.h"
#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_decoder.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/model_directory.h"
#include "facewire/protocol/model_reassembler.h"
#include "facewire/protocol/model_synthesis.h"
#include "facewire/protocol/path_token.h"
#include "facewire/protocol/sequence_window.h"
#include "facewire/protocol/session_clock.h"
#include "facewire/protocol/texture_reassembler.h"

namespace facewire::protocol {

struct ReceiverConfig {
	/* Whether datagrams can go back to the sender (not for multicast-only receivers). */
	bool returnPath = true;
	DecodeLimits limits;
	std::size_t keyframeHistory = 16;
	/* A datagram after a gap waits this long for the gap to fill; 0 = deliver at once. */
	SessionTime reorderHold = std::chrono::milliseconds(20);
	std::size_t reorderCapacity = 64;
	uint32_t sequenceSpan = 1024;
	/*
	 * No further ahead than the window reaches: one datagram that jumped
	 * further would leave the real stream behind the window (tooOld) until
	 * it caught up, minutes of it. A longer outage re-anchors after
	 * sessionTimeout of silence instead.
	 */
	uint32_t maxSequenceJump = 1024;
	/* Silence after which another session's data, or a sequence jump, is taken. */
	SessionTime sessionTimeout = std::chrono::seconds(3);
	SessionTime heartbeatInterval = std::chrono::seconds(1);
	/* ... and while the handshake is not done both ways (within the 3x budget). */
	SessionTime handshakeHeartbeatInterval = std::chrono::milliseconds(200);
	SessionTime sessionRequestInterval = std::chrono::milliseconds(500);
	/* Least gap between NACK datagrams, and between two NACKs of one fragment. */
	SessionTime nackInterval = std::chrono::milliseconds(100);
	SessionTime nackRetryInterval = std::chrono::milliseconds(400);
	unsigned maxNackRetries = 6;
	/*
	 * v2 sequence repair (docs/protocol.md 11.15): the sequence numbers a
	 * gap was given up on are NACKed (object kNackSequence), HEARTBEATs say
	 * so (kStateSequenceRepair), and a KEYFRAME whose reference is missing
	 * waits up to sequenceRepairWait for the repair before an intra one is
	 * asked for (it covers the 5 NACKs, 800 ms, and a round trip), and a
	 * known frame counts as lost only that long after it was first named. Each number is NACKed at most maxSequenceNacks times,
	 * sequenceNackRetry apart; NACK datagrams of sequences go at most every
	 * sequenceNackInterval.
	 */
	bool sequenceRepair = true;
	SessionTime sequenceNackInterval = std::chrono::milliseconds(20);
	SessionTime sequenceNackRetry = std::chrono::milliseconds(200);
	unsigned maxSequenceNacks = 5;
	SessionTime sequenceRepairWait = std::chrono::milliseconds(1500);
	/*
	 * No fragment for this long: the fragments after the highest one seen
	 * count as missing. It grows to 4 times the mean gap between new
	 * fragments, up to textureStallMost: on a thin link a pass that sends
	 * a fragment every few seconds is slow, not stalled, and NACKs for what
	 * it has yet to send would run out and end in a REQUEST for all of it.
	 */
	SessionTime textureStall = std::chrono::milliseconds(1500);
	SessionTime textureStallMost = std::chrono::seconds(10);
	/* When every missing fragment ran out of NACKs: REQUEST the texture this often. */
	SessionTime textureRequestInterval = std::chrono::seconds(5);
	SessionTime intraRequestInterval = std::chrono::seconds(1);
	/*
	 * v2 shape models (docs/protocol.md 11.13). Not owned, and must outlive
	 * the session; without one the receiver never asks for a model and its
	 * MODEL records stay UnknownModel.
	 */
	ModelStore *models = nullptr;
	/* A MODEL keyframe of a model the SESSION names but we lack: REQUEST the model at most this often. */
	SessionTime modelRequestInterval = std::chrono::seconds(1);
	/* Ended or replaced session ids whose late datagrams are ignored. */
	std::size_t retiredSessions = 4;
	std::size_t ipHeaderSize = kUdpIpv4HeaderSize;
	/*
	 * Bytes the channel adds to each datagram we send (the secure mode's
	 * tag and endpoint id, 20): the 3x budgets count what goes on the wire.
	 */
	std::size_t sealGrowth = 0;

	/* ---- who may take the stream over (docs/protocol.md, "Threats") ---- */
	/* Keys our path challenges; random per run, chosen by the caller. */
	TokenKey challengeKey{};
	/*
	 * Take no session before it proved it is fresh, not a recording: it
	 * echoed our challenge, or (no return path) its sealed clock report is
	 * within maxClockSkew of ours. For the secure mode, where "it opened"
	 * proves the key but not the time.
	 */
	bool requireFresh = false;
	/* The live session must have been silent this long before a proven newcomer takes over. */
	SessionTime takeoverSilence = std::chrono::milliseconds(1500);
	/* A newcomer must have been heard this recently to take over. */
	SessionTime candidateLive = std::chrono::seconds(1);
	/*
	 * With a way back, a live sender that has not echoed our challenge
	 * this long after it was first heard gives way to a newcomer that has
	 * (a real sender answers within a round trip).
	 */
	SessionTime validationGrace = std::chrono::seconds(1);
	/* Newcomers (session id, address) watched at once; unproven ones are evicted first. */
	std::size_t maxCandidates = 4;
	/* Wall clock (microseconds since the Unix epoch) at SessionTime 0; 0 = unknown, no clock check. */
	int64_t wallClockAtZero = 0;
	SessionTime maxClockSkew = std::chrono::seconds(30);

	/* ---- limits on what the wire declares ---- */
	/* width x height of a SESSION; beyond it the SESSION is refused (the frame and maps scale with it). */
	uint64_t maxPixels = 3840ull * 2160;
	double minFps = 1;
	double maxFps = 240;
	/* A keyframe may name a frame at most this far ahead of the stream's clock since its first record. */
	SessionTime frameLead = std::chrono::seconds(10);
	/*
	 * No fragment this long after a SESSION that came first: it was a
	 * repeat, the pass is over, NACK everything. A stream's first SESSION
	 * has fragment 0 right behind it; asking too early costs only a NACK
	 * (the sender leaves out what its pass still sends).
	 */
	SessionTime lateJoinGrace = std::chrono::milliseconds(100);
};

/* What became of one datagram (ngtcp2's read_pkt verdict). */
enum class DatagramVerdict {
	Accepted,	/* of the live session from its sender: acted on */
	Malformed,	/* did not decode */
	Unexpected,	/* a type (or role) a receiver does not take */
	Stale,		/* of an ended session */
	Candidate,	/* of a newcomer, watched until it proves itself */
	Refused,	/* a duplicate, out of the sequence or frame window, or over a limit */
};

struct SessionStarted {
	uint32_t sessionId = 0;
	SessionParams params;
};
/*
 * A layer of the base texture is in and checked: its own image file. The
 * last layer is the whole texture; an earlier one a coarser picture to show
 * until a later one arrives. Layers may arrive out of order (a later one
 * first, an earlier one never): each is delivered once, and only if newer
 * than every one delivered before.
 */
struct TextureComplete {
	std::vector<uint8_t> bytes;
	SessionTime elapsed{ 0 };	/* since the session's first datagram */
	uint8_t layer = 0;
	bool last = true;
};
/* Newly resolved keyframes, oldest first; each frame number is delivered once per session. */
struct KeyframesReceived {
	std::vector<KeyframeRecord> records;
};
struct SessionEnded {
	Bye bye;
};
/* The sender's capture clock: frame `frame` was captured at `wallMicros` (its wall clock, Unix epoch). */
struct ClockReport {
	uint32_t frame = 0;
	uint64_t wallMicros = 0;
};
/* The shape model the SESSION names is reassembled, checked and in the store: its MODEL records resolve from now on. */
struct ModelReceived {
	uint8_t modelId = 0;
	SessionTime elapsed{ 0 };	/* since the session's first datagram */
};
using ReceiverEvent = std::variant<SessionStarted, TextureComplete, KeyframesReceived, SessionEnded, ClockReport,
				   ModelReceived>;

struct ReceiverStats {
	TrafficCounters received;
	TrafficCounters sent;
	/* Indexed by DecodeError value: datagrams that did not decode. */
	uint64_t malformed[16] = {};
	uint64_t malformedTotal = 0;
	uint64_t duplicates = 0;
	uint64_t reordered = 0;		/* accepted although older than the newest seen */
	uint64_t tooOld = 0;		/* behind the sequence window */
	uint64_t tooFar = 0;		/* implausible forward jump */
	uint64_t staleSession = 0;	/* data of a retired session id */
	uint64_t unknownTag = 0;	/* v2 short headers not of the tracked stream from its sender */
	uint64_t unexpected = 0;	/* message types a receiver does not take */
	uint64_t noSession = 0;		/* fragments before the SESSION */
	uint64_t textureErrors = 0;	/* fragments the reassembler refused */
	uint64_t sessionsStarted = 0;
	uint64_t keyframesReceived = 0;		/* records resolved */
	uint64_t keyframesRecovered = 0;	/* resolved from a redundant (not the newest) record */
	uint64_t keyframesLost = 0;		/* known frame numbers that never resolved */
	uint64_t missingReference = 0;
	uint64_t keyframesRepaired = 0;		/* resolved from a KEYFRAME all older than one before it: a sequence repair (or a late datagram) */
	uint64_t sequenceLost = 0;
	uint64_t sequenceNacks = 0;		/* sequence numbers NACKed (each time) */
	uint64_t sequenceRepairsAbandoned = 0;	/* KEYFRAMEs that waited sequenceRepairWait in vain */
	uint64_t nacksSent = 0;
	uint64_t requestsSent = 0;
	/* Threats (docs/protocol.md): each refusal counted where it happens. */
	uint64_t wrongAddress = 0;	/* the live session's id from an address that is not its sender's */
	uint64_t candidates = 0;	/* newcomers (session id, address) seen */
	uint64_t candidatesEvicted = 0;
	uint64_t takeovers = 0;		/* newcomers that took the stream over */
	uint64_t validations = 0;	/* addresses that echoed our challenge */
	uint64_t notFresh = 0;		/* clock reports outside maxClockSkew */
	uint64_t sessionsRefused = 0;	/* SESSIONs over a limit (pixels, fps) */
	uint64_t framesOutOfWindow = 0;	/* keyframe datagrams naming frames too far ahead */
	uint64_t amplificationLimited = 0;	/* datagrams held back by an address's 3x budget */
	/* v2 shape models (docs/protocol.md 11.13). */
	uint64_t modelsReceived = 0;	/* objects reassembled, CRC checked, decoded and loaded */
	uint64_t modelErrors = 0;	/* fragments refused (another model id, inconsistent), bad CRCs, objects that did not decode or load */
	uint64_t unknownModel = 0;	/* KEYFRAMEs with a MODEL record of a model we do not hold */
	std::optional<SessionTime> textureTime;	/* first datagram to texture complete */
	std::optional<SessionTime> firstLayerTime;	/* first datagram to the first decodable layer */
	uint64_t textureLayers = 0;	/* layers delivered (a single-layer texture: 1) */
};

struct ReceiverPoll {
	std::vector<ReceiverEvent> events;
	/* Each to one address (Outgoing::to): the live sender's, or a newcomer's challenge. */
	std::vector<Outgoing> send;
};

/*
 * Session rules in docs/protocol.md "Session rules". Call poll() at
 * nextWakeup() and after onDatagram(); events come from both.
 */
class ReceiverSession
{
public:
	explicit ReceiverSession(const ReceiverConfig &config = {});

	/* `from`: the link's id for the source address (ids are never reused). */
	std::vector<ReceiverEvent> onDatagram(PeerId from, std::span<const uint8_t> bytes, SessionTime now);
	DatagramVerdict lastVerdict() const { return verdict_; }
	/*
	 * A sealed datagram of `session` that could not be opened yet because
	 * its SESSION (and with it the session's key) has not come: nothing in
	 * it is trusted, but `from` is asked for the SESSION, within the 3x
	 * budget its bytes earn and at most every sessionRequestInterval.
	 */
	void onUnreadable(PeerId from, uint32_t session, std::size_t size, SessionTime now);
	ReceiverPoll poll(SessionTime now);
	SessionTime nextWakeup() const;

	/* The playout's progress, reported in HEARTBEATs. */
	void setRenderedFrame(uint32_t frame) { rendered_ = frame; }

	bool active() const { return active_; }
	uint32_t sessionId() const { return streamId_; }
	/* The address the live session is bound to. */
	std::optional<PeerId> senderPeer() const { return tracking_ ? std::optional<PeerId>(senderPeer_) : std::nullopt; }
	/* The live sender echoed our challenge: it receives at its address. */
	bool senderValidated() const { return tracking_ && budget_.validated(); }
	const SessionParams &params() const { return params_; }
	bool textureComplete() const { return texture_.complete(); }
	/* The shape model the current SESSION names is held (kStateHasModel). */
	bool hasModel() const;
	std::size_t heldDatagrams() const { return held_.size(); }
	/* When the current stream's first datagram came (its tracking began). */
	SessionTime trackingSince() const { return started_; }
	const ReceiverStats &stats() const { return stats_; }

private:
	struct Held {
		uint32_t sequence;
		SessionTime arrived;
		Datagram datagram;
	};

	struct Candidate {
		uint32_t session = 0;
		PeerId peer = 0;
		SessionTime firstSeen{ 0 }, lastSeen{ 0 };
		AmplificationBudget budget;
		uint64_t challenge = 0;		/* ours for it */
		uint64_t token = 0;		/* its token for us */
		bool tokenSent = false;
		unsigned tokenRepeats = 0;
		bool fresh = false;		/* its clock report was within maxClockSkew */
		uint32_t newestSequence = 0;
		bool anySequence = false;	/* a datagram of it decoded (not only sealed ones we could not open) */
		std::optional<Datagram> sessionMessage;	/* its latest SESSION */
		SessionTime lastHeartbeat{ INT64_MIN / 2 };
		/* Sealed datagrams we had no key for: ask it for SESSION. */
		bool wantSession = false;
		SessionTime lastSessionRequest{ INT64_MIN / 2 };
	};

	void track(uint32_t session, PeerId peer, uint32_t sequence, SessionTime now);
	void onCandidate(PeerId from, Datagram &d, std::size_t size, SessionTime now);
	Candidate &candidate(PeerId from, uint32_t session, uint32_t sequence, SessionTime now);
	bool proven(const Candidate &c) const;
	void maybeTakeOver(SessionTime now, std::vector<ReceiverEvent> &events);
	void onSenderHeartbeat(const Heartbeat &h, SessionTime now, std::vector<ReceiverEvent> &events);
	bool clockFresh(const Heartbeat &h, SessionTime now) const;
	bool sessionWithinLimits(const SessionParams &s) const;
	bool frameWithinWindow(uint32_t frame, SessionTime now) const;
	void retire(uint32_t session);
	void release(Datagram &d, SessionTime now, std::vector<ReceiverEvent> &events);
	void drain(SessionTime now, std::vector<ReceiverEvent> &events);
	void flushHeld(SessionTime now, std::vector<ReceiverEvent> &events, bool all);
	void onKeyframe(const KeyframeMessage &m, SessionTime now, std::vector<ReceiverEvent> &events);
	/* Resolved records of m: counted, anchored, marked known, delivered (or kept until the SESSION); how many were new. */
	std::size_t accept(const KeyframeMessage &m, std::vector<KeyframeRecord> records, bool repaired, SessionTime now,
			   std::vector<ReceiverEvent> &events);
	/*
	 * Sequence repair: on, for a v2 stream whose SESSION we hold. Losses count
	 * from then on, even before the handshake: keyframes lost while it goes
	 * are NACKed once it is done (found in CI, under TSan).
	 */
	bool trackingLosses() const;
	/* ... and the sender will serve us: it has our token. */
	bool repairingSequences() const;
	/* Delivered this session, or older than every frame remembered as delivered. */
	bool wasDelivered(uint32_t frame) const;
	/* The numbers [from, to) were given up on. */
	void gaveUp(uint32_t from, uint32_t to, SessionTime now);
	/* A reference is missing: the quiet numbers may have been its datagram after all. */
	void wakeQuietSequences(SessionTime now);
	/* Every record of m names a frame delivered already: a late copy, which wakes nothing. */
	bool allDelivered(const KeyframeMessage &m) const;
	std::optional<Nack> dueSequenceNack(SessionTime now);
	void onFragment(const TextureFragment &f, SessionTime now, std::vector<ReceiverEvent> &events);
	/* The one place a datagram leaves: to `peer`, within `budget` until it is validated. */
	bool send(ReceiverPoll &out, PeerId peer, AmplificationBudget &budget, uint32_t session, const Message &m);
	bool send(ReceiverPoll &out, PeerId peer, AmplificationBudget &budget, const DatagramHeader &header,
		  const Message &m);
	Heartbeat heartbeat() const;
	SessionTime heartbeatGap(uint64_t token, unsigned repeats) const;
	/* What NACKs ask for, per object: the texture's fragments and the model's. */
	struct Repair {
		std::vector<bool> have;
		std::vector<uint8_t> nackCount;
		std::vector<SessionTime> nackedAt;
		uint32_t highest = 0;
		bool any = false;
		SessionTime last{ 0 };	/* the last fragment, or when the object was announced */
		SessionTime gap{ 0 };	/* mean time between new fragments (1/8 weight), 0 before two */

		void begin(uint16_t fragments, SessionTime now);
		void took(uint16_t index, SessionTime now);
		SessionTime stallAfter(SessionTime least, SessionTime most) const;
		void clear() { *this = Repair{}; }
	};
	std::optional<Nack> dueNack(Repair &r, uint16_t fragments, bool joinedLate, SessionTime now, bool &exhausted);
	void onModelFragment(const ShapeModelFragment &f, SessionTime now, std::vector<ReceiverEvent> &events);
	void beginModel(SessionTime now);
	void clearModels();
	bool modelWanted() const;
	/* A v2 stream's header for what only v2 can carry (model NACKs and REQUESTs, the HEARTBEAT's model bit). */
	DatagramHeader v2Header() const;

	ReceiverConfig config_;
	ReceiverStats stats_;

	bool tracking_ = false;		/* a stream's datagrams are being ordered */
	bool active_ = false;		/* ... and its SESSION is known */
	uint32_t streamId_ = 0;
	SessionParams params_;
	SessionTime started_{ 0 };
	SessionTime lastAccepted_{ 0 };
	std::deque<uint32_t> retired_;
	DatagramVerdict verdict_ = DatagramVerdict::Malformed;

	/* The live sender's address and what it proved. */
	PeerId senderPeer_ = 0;
	AmplificationBudget budget_;
	uint64_t challenge_ = 0;
	uint64_t senderToken_ = 0;
	bool tokenSent_ = false;	/* a HEARTBEAT carried its token: the sender counts us handshaken */
	unsigned tokenRepeats_ = 0;	/* HEARTBEATs still to carry a new token at the handshake pace */
	bool wantSessionReply_ = false;	/* taken over: ask for SESSION (and with it the base keyframe) */
	std::vector<Candidate> candidates_;
	/* v2, nothing tracked: the address whose short datagrams we heard, asked for its SESSION. */
	struct TagQuery {
		PeerId peer = 0;
		uint16_t tag = 0;
		AmplificationBudget budget;
		SessionTime lastSeen{ 0 };
		SessionTime lastRequest{ INT64_MIN / 2 };
	};
	std::optional<TagQuery> tagQuery_;

	SequenceWindow window_;
	uint32_t nextRelease_ = 0;
	std::vector<Held> held_;	/* sorted by sequence distance from nextRelease_ */

	KeyframeDecoder decoder_;
	std::vector<KeyframeRecord> pending_;	/* resolved before the SESSION */
	struct Known {
		bool resolved = false;
		SessionTime since{ 0 };	/* first named */
	};
	std::map<uint32_t, Known> known_;	/* keyframe frames, not yet final */
	/* Sequence numbers given up on, oldest first, NACKed until they come or run out of NACKs. */
	struct LostSequence {
		uint32_t sequence = 0;
		uint8_t nacks = 0;
		SessionTime nackedAt{ INT64_MIN / 2 };
		/*
		 * NACKed, and then nothing known was missing: not asked for again
		 * unless a reference turns out missing within sequenceRepairWait
		 * (its repair may have been lost while nothing named its frame yet).
		 */
		bool quiet = false;
	};
	std::deque<LostSequence> lostSequences_;
	std::optional<uint32_t> newestNamed_;	/* the newest frame a KEYFRAME's newest record named */
	/*
	 * Frames delivered, beyond the decoder's short history: a repair or a
	 * copy of one that left the history would be delivered again (found in
	 * review). The newest kMaxDelivered.
	 */
	std::set<uint32_t> delivered_;
	SessionTime lastSequenceNack_{ INT64_MIN / 2 };
	/* KEYFRAMEs whose reference a repair may still bring, oldest first, and when the first came. */
	struct Awaiting {
		KeyframeMessage message;
		bool behind = false;	/* all older than a frame named before it: a repair */
	};
	std::deque<Awaiting> awaiting_;
	SessionTime awaitingSince_{ 0 };
	std::optional<uint32_t> firstFrame_;
	/* The frame window's anchor: the session's first record (the base frame's only until another comes), and when. */
	std::optional<uint32_t> anchorFrame_;
	SessionTime anchorAt_{ 0 };
	bool anchorFromBase_ = false;
	bool wantIntra_ = false;

	TextureReassembler texture_;
	Repair textureRepair_;
	/* The newest texture layer delivered this session (-1: none yet). */
	int deliveredLayer_ = -1;
	/* Tracking began after the stream's first datagram: the texture pass may be over. */
	bool joinedLate_ = false;

	/* The stream's SESSION came in a v2 header (with these flags): what may carry the model bits. */
	bool v2_ = false;
	uint8_t v2Flags_ = kFlagLong;
	/* The SESSION's model, as it is reassembled; the models held (oldest first, at most two). */
	ModelReassembler model_;
	Repair modelRepair_;
	/* The SESSION's model decoded, but it is not one the store takes: asking again would bring the same bytes. */
	bool modelRefused_ = false;
	struct HeldModel {
		uint8_t id = 0;
		uint16_t size = 0;
		uint32_t crc = 0;
	};
	std::deque<HeldModel> models_;
	ModelDirectory directory_;
	/* A MODEL keyframe we could not resolve asks for the model (at most every modelRequestInterval). */
	bool wantModel_ = false;
	SessionTime lastModelRequest_{ INT64_MIN / 2 };

	uint32_t rendered_ = 0;
	uint32_t sequence_ = 0;
	SessionTime lastHeartbeat_{ INT64_MIN / 2 };
	SessionTime lastSessionRequest_{ INT64_MIN / 2 };
	SessionTime lastNack_{ INT64_MIN / 2 };
	SessionTime lastNackCheck_{ INT64_MIN / 2 };
	SessionTime lastTextureRequest_{ INT64_MIN / 2 };
	SessionTime lastIntraRequest_{ INT64_MIN / 2 };
};

} /* namespace facewire::protocol */
