/* SPDX-License-Identifier: MIT */
/* One datagram = header + one message + CRC-32C trailer: encode and strict decode. */
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/model_directory.h"
#include "facewire/protocol/result.h"
#include "facewire/protocol/wire_format.h"

namespace facewire::protocol {

/*
 * The per-datagram fields; the type is implied by the message. Version 2
 * (docs/protocol.md section 11) takes kFlagCrc and kFlagLong in flags; in
 * its short form (no kFlagLong) only the low 16 bits of session and
 * sequence travel, and a decoded short header holds just those: the
 * receiver's session extends them (sequenceExtend()).
 */
struct DatagramHeader {
	uint8_t flags = 0;
	uint32_t session = 0;	/* random per sender session */
	uint32_t sequence = 0;	/* +1 per datagram sent in the session */
	uint8_t version = kVersion;

	bool shortForm() const { return version == kVersion2 && (flags & kFlagLong) == 0; }

	bool operator==(const DatagramHeader &) const = default;
};

struct Datagram {
	DatagramHeader header;
	Message message;
};

/* What a decoder accepts at most; checked before anything is allocated. */
struct DecodeLimits {
	std::size_t maxDatagramSize = kMaxDatagramSize;
	uint32_t maxTextureSize = kDefaultMaxTextureSize;
	unsigned maxPoints = kSchemeDlib68Iris2Points;
	unsigned maxRecords = kMaxRecords;
};

/*
 * The 32-bit value nearest to expected with these low 16 bits (RFC 3550
 * A.1's rule): what a short header's sequence (or tag) stands for, given
 * the highest accepted + 1.
 */
uint32_t extend16(uint16_t low, uint32_t expected);

/* v2: whether this type may use the short header (not SESSION, BYE or HEARTBEAT). */
bool shortFormAllowed(MessageType type);

/* Header plus trailer bytes of a datagram with this header. */
std::size_t datagramOverhead(const DatagramHeader &header);

/*
 * Fails with BadValue for a field outside its range (the same checks the
 * decoder makes) and TooLarge when the datagram exceeds kMaxDatagramSize.
 */
Result<std::vector<uint8_t>, EncodeError> encodeDatagram(const DatagramHeader &header,
							  const Message &message,
							  const ModelDirectory *models = nullptr);

/* Never trusts a length, never throws; see docs/protocol.md for the check order. */
Result<Datagram, DecodeError> decodeDatagram(std::span<const uint8_t> bytes,
					     const DecodeLimits &limits = {},
					     const ModelDirectory *models = nullptr);

} /* namespace facewire::protocol */
