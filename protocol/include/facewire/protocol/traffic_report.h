/* SPDX-License-Identifier: MIT */
/* Traffic counters as the daemons report them: per message type, in JSON and as rates. */
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "facewire/protocol/session_clock.h"

namespace facewire::protocol {

/* "session", "base_texture", ... as in docs/protocol.md; "malformed" for type 0. */
const char *messageTypeName(uint8_t type);

/*
 * {"keyframe": {"datagrams", "bytes", "wire_bytes"}, ..., "total": {...}}:
 * bytes are UDP payloads, wire_bytes add the UDP/IP header of each datagram.
 * Types with no datagram are left out, "total" never is.
 */
nlohmann::json trafficJson(const TrafficCounters &counters);

/*
 * The wire rate of each type between two snapshots, in kbit/s, busiest
 * first: "12.3 kbit/s (keyframe 10.1, session 0.7, heartbeat 0.1)".
 */
std::string formatTrafficRates(const TrafficCounters &now, const TrafficCounters &before, double seconds);

} /* namespace facewire::protocol */
