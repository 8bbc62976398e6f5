/* SPDX-License-Identifier: MIT */
/* The receiver daemon's session logic: ordering, resync, repair requests; no I/O. */
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <span>
#include <variant>
#include <vector>

#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_decoder.h"
#include "facewire/protocol/messages.h"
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
	uint32_t maxSequenceJump = 4096;
	/* Silence after which another session's data, or a sequence jump, is taken. */
	SessionTime sessionTimeout = std::chrono::seconds(3);
	SessionTime heartbeatInterval = std::chrono::seconds(1);
	SessionTime sessionRequestInterval = std::chrono::milliseconds(500);
	/* Least gap between NACK datagrams, and between two NACKs of one fragment. */
	SessionTime nackInterval = std::chrono::milliseconds(100);
	SessionTime nackRetryInterval = std::chrono::milliseconds(400);
	unsigned maxNackRetries = 6;
	/* No fragment for this long: the fragments after the highest one seen count as missing. */
	SessionTime textureStall = std::chrono::milliseconds(1500);
	/* When every missing fragment ran out of NACKs: REQUEST the texture this often. */
	SessionTime textureRequestInterval = std::chrono::seconds(5);
	SessionTime intraRequestInterval = std::chrono::seconds(1);
	/* Ended or replaced session ids whose late datagrams are ignored. */
	std::size_t retiredSessions = 4;
	std::size_t ipHeaderSize = kUdpIpv4HeaderSize;
};

struct SessionStarted {
	uint32_t sessionId = 0;
	SessionParams params;
};
struct TextureComplete {
	std::vector<uint8_t> bytes;
	SessionTime elapsed{ 0 };	/* since the session's first datagram */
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
using ReceiverEvent = std::variant<SessionStarted, TextureComplete, KeyframesReceived, SessionEnded, ClockReport>;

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
	uint64_t otherSession = 0;	/* data of a session id that is not the current one */
	uint64_t staleSession = 0;	/* data of a retired session id */
	uint64_t unexpected = 0;	/* message types a receiver does not take */
	uint64_t noSession = 0;		/* fragments before the SESSION */
	uint64_t textureErrors = 0;	/* fragments the reassembler refused */
	uint64_t sessionsStarted = 0;
	uint64_t keyframesReceived = 0;		/* records resolved */
	uint64_t keyframesRecovered = 0;	/* resolved from a redundant (not the newest) record */
	uint64_t keyframesLost = 0;		/* known frame numbers that never resolved */
	uint64_t missingReference = 0;
	uint64_t sequenceLost = 0;
	uint64_t nacksSent = 0;
	uint64_t requestsSent = 0;
	std::optional<SessionTime> textureTime;	/* first datagram to texture complete */
};

struct ReceiverPoll {
	std::vector<ReceiverEvent> events;
	std::vector<Outgoing> send;	/* to the sender (Outgoing::to is unset) */
};

/*
 * Session rules in docs/protocol.md "Session rules". Call poll() at
 * nextWakeup() and after onDatagram(); events come from both.
 */
class ReceiverSession
{
public:
	explicit ReceiverSession(const ReceiverConfig &config = {});

	std::vector<ReceiverEvent> onDatagram(std::span<const uint8_t> bytes, SessionTime now);
	ReceiverPoll poll(SessionTime now);
	SessionTime nextWakeup() const;

	/* The playout's progress, reported in HEARTBEATs. */
	void setRenderedFrame(uint32_t frame) { rendered_ = frame; }

	bool active() const { return active_; }
	uint32_t sessionId() const { return streamId_; }
	const SessionParams &params() const { return params_; }
	bool textureComplete() const { return texture_.complete(); }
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

	void track(uint32_t session, uint32_t sequence, SessionTime now);
	void retire(uint32_t session);
	void release(Datagram &d, SessionTime now, std::vector<ReceiverEvent> &events);
	void drain(SessionTime now, std::vector<ReceiverEvent> &events);
	void flushHeld(SessionTime now, std::vector<ReceiverEvent> &events, bool all);
	void onKeyframe(const KeyframeMessage &m, std::vector<ReceiverEvent> &events);
	void onFragment(const TextureFragment &f, SessionTime now, std::vector<ReceiverEvent> &events);
	std::optional<Outgoing> encode(uint32_t session, const Message &m);
	void send(ReceiverPoll &out, uint32_t session, const Message &m);
	std::optional<Nack> dueNack(SessionTime now, bool &exhausted);

	ReceiverConfig config_;
	ReceiverStats stats_;

	bool tracking_ = false;		/* a stream's datagrams are being ordered */
	bool active_ = false;		/* ... and its SESSION is known */
	uint32_t streamId_ = 0;
	SessionParams params_;
	SessionTime started_{ 0 };
	SessionTime lastAccepted_{ 0 };
	std::optional<uint32_t> candidate_;	/* another session id asking to be heard */
	std::deque<uint32_t> retired_;

	SequenceWindow window_;
	uint32_t nextRelease_ = 0;
	std::vector<Held> held_;	/* sorted by sequence distance from nextRelease_ */

	KeyframeDecoder decoder_;
	std::vector<KeyframeRecord> pending_;	/* resolved before the SESSION */
	std::map<uint32_t, bool> known_;	/* keyframe frame -> resolved, not yet final */
	std::optional<uint32_t> firstFrame_;
	bool wantIntra_ = false;

	TextureReassembler texture_;
	std::vector<bool> have_;
	std::vector<uint8_t> nackCount_;
	std::vector<SessionTime> nackedAt_;
	uint32_t highestFragment_ = 0;
	bool anyFragment_ = false;
	SessionTime lastFragment_{ 0 };
	/* Tracking began after the stream's first datagram: the texture pass may be over. */
	bool joinedLate_ = false;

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
