/* SPDX-License-Identifier: MIT */
/* The link factories: pick the adapter for the address kind. */
#include "facewire/protocol/transport/link.h"

#include "tcp_links.h"
#include "udp_link.h"

namespace facewire::protocol::transport {

Result<std::unique_ptr<Link>, TransportError>
openSenderLink(asio::io_context &io, const Address &dest, const LinkOptions &options)
{
	if (dest.kind == TransportKind::Tcp) {
		auto link = std::make_unique<TcpSenderLink>(io, dest, options);
		link->start();
		return std::unique_ptr<Link>(std::move(link));
	}
	return UdpLink::open(io, dest, options, UdpLink::Role::Sender);
}

Result<std::unique_ptr<Link>, TransportError>
openReceiverLink(asio::io_context &io, const Address &listen, const LinkOptions &options)
{
	if (listen.kind == TransportKind::Tcp) {
		auto link = std::make_unique<TcpReceiverLink>(io, options);
		if (auto error = link->listen(listen))
			return unexpected(std::move(*error));
		return std::unique_ptr<Link>(std::move(link));
	}
	return UdpLink::open(io, listen, options, UdpLink::Role::Receiver);
}

} /* namespace facewire::protocol::transport */
