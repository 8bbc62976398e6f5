/* SPDX-License-Identifier: MIT */
/* One datagram = header + one message + CRC-32C trailer: encode and strict decode. */
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/result.h"
#include "facewire/protocol/wire_format.h"

namespace facewire::protocol {

/* The per-datagram fields; version and type are implied by the message. */
struct DatagramHeader {
	uint8_t flags = 0;
	uint32_t session = 0;	/* random per sender session */
	uint32_t sequence = 0;	/* +1 per datagram sent in the session */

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
 * Fails with BadValue for a field outside its range (the same checks the
 * decoder makes) and TooLarge when the datagram exceeds kMaxDatagramSize.
 */
Result<std::vector<uint8_t>, EncodeError> encodeDatagram(const DatagramHeader &header,
							  const Message &message);

/* Never trusts a length, never throws; see docs/protocol.md for the check order. */
Result<Datagram, DecodeError> decodeDatagram(std::span<const uint8_t> bytes,
					     const DecodeLimits &limits = {});

} /* namespace facewire::protocol */
