/* SPDX-License-Identifier: MIT */
/* Transport addresses: udp://host:port, udp://group:port (multicast), tcp://host:port. */
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include <asio/ip/address.hpp>

#include "facewire/protocol/result.h"
#include "facewire/protocol/transport/transport_error.h"

namespace facewire::protocol::transport {

enum class TransportKind {
	Udp,
	UdpMulticast,	/* IPv4 224.0.0.0/4 or IPv6 ff00::/8 group */
	Tcp,
};

struct Address {
	TransportKind kind = TransportKind::Udp;
	std::string host;	/* as written, without IPv6 brackets */
	uint16_t port = 0;
	asio::ip::address ip;	/* resolved (or the literal) */

	bool isV6() const { return ip.is_v6(); }
	/* Canonical form, e.g. "udp://[::1]:5000", with the resolved address. */
	std::string toString() const;
};

const char *toString(TransportKind kind);

enum class Resolve { Yes, No };

/*
 * Parses `scheme://host:port`. Scheme is udp or tcp; IPv6 literals are in
 * brackets; a host name is resolved (first result, IPv4 preferred) unless
 * `resolve` is No, in which case only literals are accepted. Port 0 is
 * accepted (bind to any free port). A udp:// multicast literal gives
 * UdpMulticast; tcp:// to a multicast group is BadAddress. Errors are
 * BadAddress or ResolveFailed, with a message naming the problem.
 */
Result<Address, TransportError> parseAddress(std::string_view text, Resolve resolve = Resolve::Yes);

} /* namespace facewire::protocol::transport */
