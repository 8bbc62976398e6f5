/* SPDX-License-Identifier: MIT */
/* Time and peer names the session logic is handed by its caller; it reads no clock. */
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <vector>

#include "facewire/protocol/wire_format.h"

namespace facewire::protocol {

/*
 * A point on the caller's monotonic clock, as the time since its epoch
 * (steady_clock::now().time_since_epoch() cast to microseconds), and
 * durations alike. Tests pass any increasing sequence.
 */
using SessionTime = std::chrono::microseconds;

/* "Never": what nextWakeup() returns when nothing is scheduled. */
inline constexpr SessionTime kNever = SessionTime::max();

/* A remote endpoint, named by the transport (e.g. an index into its address table). */
using PeerId = uint64_t;

/* A datagram to send. to = nullopt: the stream destination (the unicast peer or the group). */
struct Outgoing {
	std::vector<uint8_t> bytes;
	std::optional<PeerId> to;
	MessageType type = MessageType::Session;
};

/* Bytes on the wire for one message type, in one direction. */
struct TypeCounters {
	uint64_t datagrams = 0;
	uint64_t bytes = 0;		/* facewire datagrams, header and trailer included */
	uint64_t wireBytes = 0;		/* plus the configured UDP/IP header per datagram */
};

/* Indexed by type code; [0] counts what did not decode. */
struct TrafficCounters {
	TypeCounters byType[kMaxMessageType + 1];

	void add(MessageType type, std::size_t size, std::size_t ipHeader)
	{
		TypeCounters &c = byType[static_cast<uint8_t>(type) <= kMaxMessageType ? static_cast<uint8_t>(type) : 0];
		c.datagrams++;
		c.bytes += size;
		c.wireBytes += size + ipHeader;
	}
	TypeCounters total() const
	{
		TypeCounters t;
		for (const TypeCounters &c : byType) {
			t.datagrams += c.datagrams;
			t.bytes += c.bytes;
			t.wireBytes += c.wireBytes;
		}
		return t;
	}
	const TypeCounters &operator[](MessageType type) const { return byType[static_cast<uint8_t>(type)]; }
};

/* IPv4 (20) + UDP (8); IPv6 is 48. */
inline constexpr std::size_t kUdpIpv4HeaderSize = 28;

} /* namespace facewire::protocol */
