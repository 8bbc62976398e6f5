/* SPDX-License-Identifier: MIT */
/* Transport error names and the mapping from system errors to them. */
#include "facewire/protocol/transport/transport_error.h"

#include <cerrno>

namespace facewire::protocol::transport {

const char *toString(TransportErrc code)
{
	switch (code) {
	case TransportErrc::BadAddress: return "bad address";
	case TransportErrc::ResolveFailed: return "host name did not resolve";
	case TransportErrc::AddressInUse: return "address in use";
	case TransportErrc::PermissionDenied: return "permission denied";
	case TransportErrc::Unreachable: return "unreachable";
	case TransportErrc::MulticastUnavailable: return "multicast unavailable";
	case TransportErrc::SystemError: return "system error";
	}
	return "unknown";
}

TransportError makeTransportError(const std::error_code &ec, std::string what)
{
	TransportErrc code = TransportErrc::SystemError;
	/* Asio's system errors carry the errno in the system category. */
	if (ec.category() == std::system_category() || ec.category().name() == std::string("asio.system")) {
		switch (ec.value()) {
		case EADDRINUSE: code = TransportErrc::AddressInUse; break;
		case EACCES:
		case EPERM: code = TransportErrc::PermissionDenied; break;
		case ENETUNREACH:
		case EHOSTUNREACH:
		case ECONNREFUSED:
		case ETIMEDOUT: code = TransportErrc::Unreachable; break;
		case EADDRNOTAVAIL:
		case EAFNOSUPPORT: code = TransportErrc::BadAddress; break;
		default: break;
		}
	}
	return { code, ec, what + ": " + ec.message() };
}

} /* namespace facewire::protocol::transport */
