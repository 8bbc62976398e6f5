/* SPDX-License-Identifier: MIT */
/* Strict parsing of transport addresses, with host names resolved through Asio. */
#include "facewire/protocol/transport/address.h"

#include <charconv>

#include <asio/io_context.hpp>
#include <asio/ip/udp.hpp>

namespace facewire::protocol::transport {

namespace {

Unexpected<TransportError> bad(std::string_view text, const std::string &why)
{
	return unexpected(TransportError{ TransportErrc::BadAddress, {},
					  "bad address '" + std::string(text) + "': " + why });
}

} /* namespace */

const char *toString(TransportKind kind)
{
	switch (kind) {
	case TransportKind::Udp: return "udp";
	case TransportKind::UdpMulticast: return "udp-multicast";
	case TransportKind::Tcp: return "tcp";
	}
	return "unknown";
}

std::string Address::toString() const
{
	const std::string scheme = kind == TransportKind::Tcp ? "tcp://" : "udp://";
	const std::string ipText = ip.to_string();
	return scheme + (ip.is_v6() ? "[" + ipText + "]" : ipText) + ":" + std::to_string(port);
}

Result<Address, TransportError> parseAddress(std::string_view text, Resolve resolve)
{
	Address address;

	const std::size_t sep = text.find("://");
	if (sep == std::string_view::npos)
		return bad(text, "expected udp://host:port or tcp://host:port");
	const std::string_view scheme = text.substr(0, sep);
	if (scheme == "udp")
		address.kind = TransportKind::Udp;
	else if (scheme == "tcp")
		address.kind = TransportKind::Tcp;
	else
		return bad(text, "unknown scheme '" + std::string(scheme) + "' (expected udp or tcp)");

	std::string_view rest = text.substr(sep + 3);
	std::string_view host;
	std::string_view portText;
	bool bracketed = false;
	if (!rest.empty() && rest.front() == '[') {
		const std::size_t close = rest.find(']');
		if (close == std::string_view::npos)
			return bad(text, "'[' without ']'");
		host = rest.substr(1, close - 1);
		rest = rest.substr(close + 1);
		if (rest.empty() || rest.front() != ':')
			return bad(text, "missing port (expected [host]:port)");
		portText = rest.substr(1);
		bracketed = true;
	} else {
		const std::size_t colon = rest.rfind(':');
		if (colon == std::string_view::npos)
			return bad(text, "missing port (expected host:port)");
		host = rest.substr(0, colon);
		portText = rest.substr(colon + 1);
		if (host.find(':') != std::string_view::npos)
			return bad(text, "IPv6 addresses need brackets, e.g. udp://[::1]:5000");
	}

	if (host.empty())
		return bad(text, "empty host");
	if (portText.empty())
		return bad(text, "missing port");
	unsigned long port = 0;
	const auto [end, ec] = std::from_chars(portText.data(), portText.data() + portText.size(), port);
	if (ec == std::errc::result_out_of_range || (ec == std::errc() && port > 65535))
		return bad(text, "port out of range (0-65535)");
	if (ec != std::errc() || end != portText.data() + portText.size())
		return bad(text, "port '" + std::string(portText) + "' is not a number");
	address.port = static_cast<uint16_t>(port);
	address.host = std::string(host);

	std::error_code parseError;
	address.ip = asio::ip::make_address(address.host, parseError);
	if (bracketed && !parseError && !address.ip.is_v6())
		return bad(text, "brackets are for IPv6 addresses only");
	if (parseError) {
		if (bracketed)
			return bad(text, "'" + address.host + "' is not an IPv6 address");
		if (resolve == Resolve::No)
			return bad(text, "'" + address.host + "' is not an IP literal");

		asio::io_context io;
		asio::ip::udp::resolver resolver(io);
		std::error_code resolveError;
		const auto results = resolver.resolve(address.host, "", resolveError);
		if (resolveError || results.empty())
			return unexpected(TransportError{ TransportErrc::ResolveFailed, resolveError,
							  "cannot resolve '" + address.host + "'" +
								  (resolveError ? ": " + resolveError.message() : "") });
		/* IPv4 first: "localhost" should not depend on the resolver's order. */
		address.ip = results.begin()->endpoint().address();
		for (const auto &entry : results) {
			if (entry.endpoint().address().is_v4()) {
				address.ip = entry.endpoint().address();
				break;
			}
		}
	}

	if (address.ip.is_multicast()) {
		if (address.kind == TransportKind::Tcp)
			return bad(text, "TCP cannot use a multicast group");
		address.kind = TransportKind::UdpMulticast;
	}
	return address;
}

} /* namespace facewire::protocol::transport */
