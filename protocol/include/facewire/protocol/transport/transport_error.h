/* SPDX-License-Identifier: MIT */
/* Transport errors as values: what went wrong, the system error behind it, and a message. */
#pragma once

#include <string>
#include <system_error>

namespace facewire::protocol::transport {

enum class TransportErrc {
	BadAddress = 1,		/* the text is not a valid udp:// or tcp:// address */
	ResolveFailed,		/* the host name did not resolve */
	AddressInUse,		/* EADDRINUSE on bind */
	PermissionDenied,	/* EACCES/EPERM: privileged port, firewall */
	Unreachable,		/* ENETUNREACH/EHOSTUNREACH/ECONNREFUSED */
	MulticastUnavailable,	/* the group could not be joined or sent to */
	SystemError,		/* anything else; see the system error */
};

struct TransportError {
	TransportErrc code = TransportErrc::SystemError;
	std::error_code system;	/* empty for parse errors */
	std::string message;	/* what was being done, for the user */
};

const char *toString(TransportErrc code);

/* Maps a system error of operation `what` to the class a caller acts on. */
TransportError makeTransportError(const std::error_code &ec, std::string what);

} /* namespace facewire::protocol::transport */
