/* SPDX-License-Identifier: MIT */
/* Secure mode: seal a v1 datagram with XChaCha20-Poly1305 under keys derived from a pre-shared one, and open it. */
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/key_file.h"
#include "facewire/protocol/replay_window.h"
#include "facewire/protocol/result.h"
#include "facewire/protocol/wire_format.h"

namespace facewire::protocol {

/* docs/secure-mode.md draws the sealed datagram; these match it. */
inline constexpr std::size_t kTagSize = 16;		/* Poly1305 */
inline constexpr std::size_t kNonceSize = 24;		/* XChaCha20 */
inline constexpr std::size_t kEndpointIdSize = 8;	/* only in datagrams sealed by a receiver */
inline constexpr std::size_t kSaltSize = 16;		/* only in SESSION datagrams sealed by the sender */
/* Bytes a sealed datagram has more than its plain form: the tag replaces the CRC. */
inline constexpr std::size_t kSealGrowthSender = kTagSize - kTrailerSize;
inline constexpr std::size_t kSealGrowthSession = kSealGrowthSender + kSaltSize;
inline constexpr std::size_t kSealGrowthReceiver = kSealGrowthSender + kEndpointIdSize;
/* Sealed datagrams keep the 1200-byte bound, so secure-mode fragments are shorter. */
inline constexpr std::size_t kMaxSecureFragmentPayload = kMaxFragmentPayload - kSealGrowthSender;
/*
 * Sequence numbers one session id may use from its first sealed one: a
 * nonce must never repeat, and 2^20 short of the wrap (9.7 h at 30
 * datagrams/s) leaves the session layer, which renews its id earlier, room.
 */
inline constexpr uint64_t kMaxSealsPerSession = (uint64_t{ 1 } << 32) - (uint64_t{ 1 } << 20);
/*
 * Session keys a channel holds: a sender needs its current one, a receiver
 * the one it tracks and a few it may switch between; 8 bounds memory and
 * what replayed SESSIONs of old runs can push out (least recently used first).
 */
inline constexpr std::size_t kMaxSessionKeys = 8;

static_assert(kSealGrowthSender == 12 && kSealGrowthSession == 28 && kSealGrowthReceiver == 20);
static_assert(kMaxSecureFragmentPayload == 1167);
/* Nonce: direction, 3 zero, session, sequence, endpoint id, 4 zero. */
static_assert(1 + 3 + 4 + 4 + kEndpointIdSize + 4 == kNonceSize);

/*
 * Who seals. The direction is part of every nonce, and each direction has
 * keys of its own, so a datagram reflected back at its sealer does not open.
 */
enum class SecureRole : uint8_t {
	Sender = 0,	/* the stream sender: SESSION, BASE_TEXTURE, KEYFRAME, BYE */
	Receiver = 1,	/* a receiver's return path: requests, heartbeats */
};

/* What open() learned besides the plain datagram; all of it authenticated. */
struct OpenedDatagram {
	std::vector<uint8_t> datagram;	/* a plain v1 datagram, CRC and all */
	uint64_t endpoint = 0;		/* the peer's endpoint id; 0 from a sender */
	/* What the replay check keys on with the session: the endpoint id, or a sender's salt bytes 0..7. */
	uint64_t stream = 0;
	uint32_t session = 0;
	uint32_t sequence = 0;
};

struct SecureChannelOptions {
	/* Receiver role: its endpoint id; 0 draws a random one. Unused by a sender. */
	uint64_t endpointId = 0;
	/*
	 * Tests and the worked example only: the salt every session id is sealed
	 * under, instead of a fresh random one. A fixed salt gives up what the salt
	 * is for (nonces that cannot collide across runs).
	 */
	std::optional<std::array<uint8_t, kSaltSize>> fixedSalt;
	/* At most this many session keys (at least 1). */
	std::size_t maxSessionKeys = kMaxSessionKeys;
};

struct SecureCounters {
	uint64_t keysLearned = 0;	/* receiver: session keys taken from authentic SESSIONs */
	uint64_t keysEvicted = 0;	/* session keys forgotten to make room */
	uint64_t endpointRotations = 0;	/* receiver: new endpoint id instead of a repeated sequence */
};

/*
 * One end of a secure link. Pure: no I/O, no clock. Not thread-safe: seal()
 * and open() update the session keys and sequence guards, so one thread
 * (the daemon's io_context) uses a channel.
 *
 * Keys (docs/secure-mode.md section 4): the pre-shared key is only a key
 * derivation key. Receivers seal under one key derived from it; the sender
 * seals each session id under its own subkey, derived from the pre-shared
 * key, a random 16-byte salt drawn when it first seals under that session id,
 * and the session id. SESSION datagrams carry the salt, so a receiver learns
 * a session's key from its SESSION and refuses (NoSessionKey) the session's
 * other datagrams until then.
 *
 * Nonces never repeat under a key: seal() refuses a sender datagram whose
 * sequence is not ahead of the last one sealed under its session id
 * (SequenceReused) or is kMaxSealsPerSession or more past the first
 * (SequenceExhausted); the caller must then start a new session id. A
 * receiver never refuses: on such a sequence it draws a new endpoint id.
 */
class SecureChannel
{
public:
	/* endpointId is used only when role == Receiver; see randomEndpointId(). */
	SecureChannel(Key key, SecureRole role, uint64_t endpointId = 0);
	SecureChannel(Key key, SecureRole role, const SecureChannelOptions &options);
	/* Move-only (the keys are); every key is wiped when the channel goes. */

	SecureRole role() const { return role_; }
	/* A receiver's current endpoint id (it changes only on a rotation). */
	uint64_t endpointId() const { return endpointId_; }

	/*
	 * A plain v1 datagram (flags 0, valid CRC) in, the sealed form out.
	 * BadValue when the input is not such a datagram (so a corrupted buffer
	 * is never given a valid tag), TooLarge when the sealed form would exceed
	 * kMaxDatagramSize, SequenceReused / SequenceExhausted (sender only) when
	 * its nonce could repeat: start a new session id.
	 */
	Result<std::vector<uint8_t>, EncodeError> seal(std::span<const uint8_t> plainDatagram);

	/*
	 * A sealed datagram from the peer role in, the plain v1 datagram out,
	 * with the encrypted flag cleared and the CRC recomputed, ready for
	 * decodeDatagram(). Checks, in order: TooLarge, Truncated/BadMagic/
	 * BadVersion (as the plain decoder), NotEncrypted, Truncated,
	 * NoSessionKey (receiver: not a SESSION, and that session's SESSION has
	 * not opened yet; ask for it), BadTag. An authentic SESSION teaches the
	 * channel its session's key. No replay check: see the overloads.
	 */
	Result<std::vector<uint8_t>, DecodeError> open(std::span<const uint8_t> sealed);
	Result<OpenedDatagram, DecodeError> openDetailed(std::span<const uint8_t> sealed);

	/*
	 * open(), then the replay check on the authenticated fields: Replayed.
	 * A replayed SESSION teaches nothing.
	 */
	Result<std::vector<uint8_t>, DecodeError> open(std::span<const uint8_t> sealed, ReplayTracker &replay);
	Result<OpenedDatagram, DecodeError> openDetailed(std::span<const uint8_t> sealed, ReplayTracker &replay);

	/* Whether datagrams of this session id can be sealed (sender) or opened (receiver) now. */
	bool hasSessionKey(uint32_t session) const;
	std::size_t sessionKeyCount() const { return sessions_.size(); }
	const SecureCounters &counters() const { return counters_; }

	/* Random, non-zero: a receiver draws one per process start. */
	static uint64_t randomEndpointId();
	/* Random session id from the CSPRNG, for a sender that wants one. */
	static uint32_t randomSessionId();

private:
	/* One session id's key; on the sealing side also its sequence guard. */
	struct SessionKey {
		SessionKey(uint32_t s, std::span<const uint8_t, kSaltSize> saltBytes, Key k);

		uint32_t session = 0;
		std::array<uint8_t, kSaltSize> salt{};
		Key key;
		uint64_t used = 0;	/* LRU stamp */
		uint32_t first = 0;	/* first sequence sealed */
		uint32_t last = 0;	/* last sequence sealed, as an offset from first */
	};

	SessionKey *findSession(uint32_t session);
	SessionKey &insertSession(uint32_t session, std::span<const uint8_t, kSaltSize> salt, Key key);
	Result<OpenedDatagram, DecodeError> openWith(std::span<const uint8_t> sealed, ReplayTracker *replay);
	bool advanceReceiverSequence(uint32_t sequence);

	Key key_;		/* the pre-shared key: only derives the others */
	Key receiverKey_;	/* seals and opens the receivers' direction */
	SecureRole role_;
	uint64_t endpointId_;
	std::optional<std::array<uint8_t, kSaltSize>> fixedSalt_;
	std::size_t maxSessions_;
	std::vector<SessionKey> sessions_;
	uint64_t clock_ = 0;
	/* Receiver role: the sequence guard of the current endpoint id. */
	bool sealedAny_ = false;
	uint32_t first_ = 0;
	uint32_t last_ = 0;
	SecureCounters counters_;
};

} /* namespace facewire::protocol */
