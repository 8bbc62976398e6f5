/* SPDX-License-Identifier: MIT */
/* Secure mode: seal a v1 datagram with XChaCha20-Poly1305 under a pre-shared key, and open it. */
#pragma once

#include <cstddef>
#include <cstdint>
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
/* Bytes a sealed datagram has more than its plain form: the tag replaces the CRC. */
inline constexpr std::size_t kSealGrowthSender = kTagSize - kTrailerSize;
inline constexpr std::size_t kSealGrowthReceiver = kSealGrowthSender + kEndpointIdSize;
/* Sealed datagrams keep the 1200-byte bound, so secure-mode fragments are shorter. */
inline constexpr std::size_t kMaxSecureFragmentPayload = kMaxFragmentPayload - kSealGrowthSender;

static_assert(kSealGrowthSender == 12 && kSealGrowthReceiver == 20);
static_assert(kMaxSecureFragmentPayload == 1167);
/* Nonce: direction, 3 zero, session, sequence, endpoint id, 4 zero. */
static_assert(1 + 3 + 4 + 4 + kEndpointIdSize + 4 == kNonceSize);

/*
 * Who seals. The direction is part of every nonce, so the two directions
 * never share one even under the same (session, sequence), and a datagram
 * reflected back at its sealer does not open.
 */
enum class SecureRole : uint8_t {
	Sender = 0,	/* the stream sender: SESSION, BASE_TEXTURE, KEYFRAME, BYE */
	Receiver = 1,	/* a receiver's return path: requests, heartbeats */
};

/* What open() learned besides the plain datagram; all of it authenticated. */
struct OpenedDatagram {
	std::vector<uint8_t> datagram;	/* a plain v1 datagram, CRC and all */
	uint64_t endpoint = 0;		/* the peer's endpoint id; 0 from a sender */
	uint32_t session = 0;
	uint32_t sequence = 0;
};

/*
 * One end of a secure link. Pure: no I/O, no clock; seal() and open() are
 * const and safe to call from several threads at once.
 *
 * Nonce uniqueness is the caller's side of the contract: a sender never seals
 * two datagrams with the same (session, sequence) under one key, which the v1
 * rules (random session id per session, sequence +1 per datagram) give as long
 * as the sequence does not wrap within a session; a receiver never seals two
 * with the same (session, sequence) under its endpoint id, which randomEndpointId()
 * per process start and a per-datagram sequence give.
 */
class SecureChannel
{
public:
	/* endpointId is used only when role == Receiver; see randomEndpointId(). */
	SecureChannel(Key key, SecureRole role, uint64_t endpointId = 0);

	SecureRole role() const { return role_; }
	uint64_t endpointId() const { return endpointId_; }

	/*
	 * A plain v1 datagram (flags 0, valid CRC) in, the sealed form out.
	 * BadValue when the input is not such a datagram (so a corrupted buffer
	 * is never given a valid tag), TooLarge when the sealed form would exceed
	 * kMaxDatagramSize.
	 */
	Result<std::vector<uint8_t>, EncodeError> seal(std::span<const uint8_t> plainDatagram) const;

	/*
	 * A sealed datagram from the peer role in, the plain v1 datagram out,
	 * with the encrypted flag cleared and the CRC recomputed, ready for
	 * decodeDatagram(). Checks, in order: TooLarge, Truncated/BadMagic/
	 * BadVersion (as the plain decoder), NotEncrypted, Truncated, BadTag.
	 * No replay check: see the overload.
	 */
	Result<std::vector<uint8_t>, DecodeError> open(std::span<const uint8_t> sealed) const;
	Result<OpenedDatagram, DecodeError> openDetailed(std::span<const uint8_t> sealed) const;

	/* open(), then the replay check on the authenticated fields: Replayed. */
	Result<std::vector<uint8_t>, DecodeError> open(std::span<const uint8_t> sealed,
						       ReplayTracker &replay) const;

	/* Random, non-zero: a receiver draws one per process start. */
	static uint64_t randomEndpointId();
	/* Random session id from the CSPRNG, for a sender that wants one. */
	static uint32_t randomSessionId();

private:
	Key key_;
	SecureRole role_;
	uint64_t endpointId_;
};

} /* namespace facewire::protocol */
