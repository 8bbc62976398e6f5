/* SPDX-License-Identifier: MIT */
/* The error classes of the wire format, one per kind of malformed input. */
#pragma once

#include <cstdint>

namespace facewire::protocol {

/* Receiver side. docs/protocol.md "Error classes" says when each one is returned. */
enum class DecodeError : uint8_t {
	Truncated = 1,		/* a field runs past the end of the datagram */
	BadMagic,
	BadVersion,
	UnknownType,		/* unassigned or reserved-for-later type code */
	BadFlags,		/* a reserved flag bit (incl. Encrypted) is set */
	BadChecksum,
	LengthMismatch,		/* bytes left over after the last field */
	TooLarge,		/* beyond a DecodeLimits maximum */
	BadValue,		/* a field outside its documented range */
	MissingReference,	/* predictive keyframe whose reference is unknown */
	Inconsistent,		/* disagrees with the SESSION or an earlier fragment */
	NoSession,		/* fragment before any SESSION */
	/* Secure mode (docs/secure-mode.md). */
	NotEncrypted,		/* plain datagram where a sealed one is required */
	BadTag,			/* AEAD tag does not verify: forged, corrupted or wrong key */
	Replayed,		/* authentic, but its sequence was seen or is too old */
	NoSessionKey,		/* sender datagram of a session whose SESSION (and key) is not known yet */
	UnknownModel,		/* v2 MODEL record of a shape model the decoder does not hold */
};

/* Sender side: the caller handed in something the wire cannot carry. */
enum class EncodeError : uint8_t {
	BadValue = 1,		/* field out of range, wrong point count */
	TooLarge,		/* datagram would exceed the maximum size */
	BadOrder,		/* keyframe frame numbers not strictly increasing */
	/* Secure mode: sealing would reuse a nonce; start a new session id. */
	SequenceExhausted,	/* 2^32 - 2^20 sequence numbers used under this session id */
	SequenceReused,		/* sequence not ahead of the last one sealed under this session id */
};

const char *toString(DecodeError error);
const char *toString(EncodeError error);

} /* namespace facewire::protocol */
