/* SPDX-License-Identifier: MIT */
/* UdpLink: non-blocking sends, one receive always armed, peers evicted least recently heard. */
#include "udp_link.h"

#include <asio/ip/multicast.hpp>

namespace facewire::protocol::transport {

namespace {

/* Whether the routing table has a way to the group (a machine with only lo has none). */
bool hasRoute(asio::io_context &io, const asio::ip::udp::endpoint &endpoint)
{
	asio::ip::udp::socket probe(io);
	std::error_code ec;
	probe.open(endpoint.protocol(), ec);
	if (ec)
		return false;
	probe.connect(endpoint, ec);
	return !ec;
}

} /* namespace */

UdpLink::UdpLink(asio::io_context &io, const LinkOptions &options, Role role)
	: options_(options), role_(role), socket_(io)
{
}

UdpLink::~UdpLink()
{
	close();
}

Result<std::unique_ptr<Link>, TransportError>
UdpLink::open(asio::io_context &io, const Address &address, const LinkOptions &options, Role role)
{
	std::unique_ptr<UdpLink> link(new UdpLink(io, options, role));
	asio::ip::udp::socket &socket = link->socket_;
	const asio::ip::udp::endpoint endpoint(address.ip, address.port);
	const bool multicast = address.kind == TransportKind::UdpMulticast;
	const std::string where = address.toString();
	std::error_code ec;

	socket.open(endpoint.protocol(), ec);
	if (ec)
		return unexpected(makeTransportError(ec, "open socket for " + where));

	if (role == Role::Sender) {
		/* Bound now, so replies can arrive before the first send. */
		const asio::ip::address any = address.ip.is_v6()
			? asio::ip::address(asio::ip::address_v6::any())
			: asio::ip::address(asio::ip::address_v4::any());
		socket.bind(asio::ip::udp::endpoint(any, 0), ec);
		if (ec)
			return unexpected(makeTransportError(ec, "bind sender socket for " + where));
		if (multicast) {
			socket.set_option(asio::ip::multicast::hops(options.multicastTtl), ec);
			if (!ec)
				socket.set_option(asio::ip::multicast::enable_loopback(options.multicastLoopback), ec);
			if (!ec && address.ip.is_v4()) {
				std::optional<asio::ip::address_v4> interface = options.multicastInterface;
				if (!interface && !hasRoute(io, endpoint))
					interface = asio::ip::address_v4::loopback();
				if (interface)
					socket.set_option(asio::ip::multicast::outbound_interface(*interface), ec);
			}
			if (ec)
				return unexpected(TransportError{ TransportErrc::MulticastUnavailable, ec,
								  "multicast options for " + where + ": " + ec.message() });
		}
		link->destination_ = endpoint;
		link->destinationPeer_ = link->peerFor(endpoint);
	} else {
		if (multicast) {
			/* Several receivers on one host share the group's port. */
			socket.set_option(asio::ip::udp::socket::reuse_address(true), ec);
			const asio::ip::address any = address.ip.is_v6()
				? asio::ip::address(asio::ip::address_v6::any())
				: asio::ip::address(asio::ip::address_v4::any());
			if (!ec)
				socket.bind(asio::ip::udp::endpoint(any, address.port), ec);
			if (ec)
				return unexpected(makeTransportError(ec, "bind " + where));
			if (address.ip.is_v4()) {
				const asio::ip::address_v4 group = address.ip.to_v4();
				if (options.multicastInterface) {
					socket.set_option(asio::ip::multicast::join_group(group, *options.multicastInterface), ec);
				} else {
					socket.set_option(asio::ip::multicast::join_group(group), ec);
					if (ec) {
						ec.clear();
						socket.set_option(asio::ip::multicast::join_group(
									  group, asio::ip::address_v4::loopback()),
								  ec);
					}
				}
			} else {
				socket.set_option(asio::ip::multicast::join_group(address.ip), ec);
			}
			if (ec)
				return unexpected(TransportError{ TransportErrc::MulticastUnavailable, ec,
								  "join " + where + ": " + ec.message() });
		} else {
			socket.bind(endpoint, ec);
			if (ec)
				return unexpected(makeTransportError(ec, "bind " + where));
		}
	}

	/* send() must never block the io_context: a full buffer is a drop, as on the wire. */
	socket.non_blocking(true, ec);
	if (ec)
		return unexpected(makeTransportError(ec, "non-blocking socket for " + where));

	link->startReceive();
	return std::unique_ptr<Link>(std::move(link));
}

void UdpLink::close()
{
	if (closed_)
		return;
	closed_ = true;
	*alive_ = false;
	std::error_code ec;
	socket_.close(ec);
}

std::optional<PeerId> UdpLink::destinationPeer() const
{
	if (!destination_ || destination_->address().is_multicast())
		return std::nullopt;
	return destinationPeer_;
}

std::optional<std::string> UdpLink::peerAddress(PeerId peer) const
{
	const auto it = peers_.find(peer.value);
	if (it == peers_.end())
		return std::nullopt;
	const auto &ep = it->second.endpoint;
	const std::string ip = ep.address().to_string();
	return (ep.address().is_v6() ? "[" + ip + "]" : ip) + ":" + std::to_string(ep.port());
}

uint16_t UdpLink::localPort() const
{
	std::error_code ec;
	const auto ep = socket_.local_endpoint(ec);
	return ec ? 0 : ep.port();
}

std::size_t UdpLink::overhead(const asio::ip::udp::endpoint &endpoint) const
{
	return endpoint.address().is_v6() ? kUdpIpv6Overhead : kUdpIpv4Overhead;
}

void UdpLink::startReceive()
{
	std::shared_ptr<bool> alive = alive_;
	socket_.async_receive_from(asio::buffer(buffer_), from_,
				   [this, alive](const std::error_code &ec, std::size_t length) {
					   if (!*alive)
						   return;
					   onReceive(ec, length);
				   });
}

void UdpLink::onReceive(const std::error_code &ec, std::size_t length)
{
	if (ec == asio::error::operation_aborted)
		return;

	if (ec) {
		/* ICMP errors surface here on some systems; the socket stays usable. */
		counters_.receiveErrors++;
		lastError_ = makeTransportError(ec, "receive");
	} else if (length > options_.maxDatagramSize) {
		counters_.oversizeDropped++;
	} else {
		counters_.datagramsReceived++;
		counters_.bytesReceived += length;
		counters_.wireBytesReceived += length + overhead(from_);
		const PeerId peer = peerFor(from_);
		if (onReceive_) {
			std::shared_ptr<bool> alive = alive_;
			onReceive_(peer, std::span<const uint8_t>(buffer_.data(), length));
			/* The handler may have closed or destroyed the link. */
			if (!*alive)
				return;
		}
	}
	if (!closed_)
		startReceive();
}

PeerId UdpLink::peerFor(const asio::ip::udp::endpoint &endpoint)
{
	tick_++;
	const auto known = byEndpoint_.find(endpoint);
	if (known != byEndpoint_.end()) {
		peers_[known->second].lastHeard = tick_;
		return PeerId{ known->second };
	}

	if (peers_.size() >= std::max<std::size_t>(options_.maxPeers, 1)) {
		/*
		 * Forget the source heard least recently, never the configured
		 * destination, and a confirmed one (the live sender) only when
		 * every other is confirmed: a flood of new source ports must not
		 * give the live sender a new id.
		 */
		auto oldest = peers_.end();
		for (auto it = peers_.begin(); it != peers_.end(); ++it) {
			if (destinationPeer_ && it->first == destinationPeer_->value)
				continue;
			const bool better = oldest == peers_.end() ||
					    (!it->second.confirmed && oldest->second.confirmed) ||
					    (!it->second.confirmed == !oldest->second.confirmed &&
					     it->second.lastHeard < oldest->second.lastHeard);
			if (better)
				oldest = it;
		}
		if (oldest != peers_.end()) {
			const PeerId gone{ oldest->first };
			byEndpoint_.erase(oldest->second.endpoint);
			peers_.erase(oldest);
			counters_.peersEvicted++;
			if (onPeer_)
				onPeer_(gone, PeerEvent::Disconnected);
		}
	}

	const PeerId peer{ nextPeer_++ };
	peers_[peer.value] = Peer{ endpoint, tick_ };
	byEndpoint_[endpoint] = peer.value;
	counters_.peersAccepted++;
	if (onPeer_ && (!destinationPeer_ || role_ == Role::Receiver))
		onPeer_(peer, PeerEvent::Connected);
	return peer;
}

void UdpLink::confirmPeer(PeerId peer)
{
	const auto it = peers_.find(peer.value);
	if (it == peers_.end() || it->second.confirmed)
		return;
	it->second.confirmed = ++tick_;
	/* A few at most (restarted senders leave theirs): the oldest confirmation lapses first. */
	std::size_t confirmed = 0;
	auto oldest = peers_.end();
	for (auto i = peers_.begin(); i != peers_.end(); ++i)
		if (i->second.confirmed) {
			confirmed++;
			if (oldest == peers_.end() || i->second.confirmed < oldest->second.confirmed)
				oldest = i;
		}
	if (confirmed > kMaxConfirmedPeers)
		oldest->second.confirmed = 0;
}

void UdpLink::send(std::span<const uint8_t> bytes, std::optional<PeerId> to)
{
	if (closed_) {
		counters_.sendDropped++;
		return;
	}
	if (bytes.size() > options_.maxDatagramSize) {
		counters_.oversizeDropped++;
		return;
	}
	if (to) {
		const auto it = peers_.find(to->value);
		if (it == peers_.end()) {
			counters_.sendDropped++;
			return;
		}
		sendTo(bytes, it->second.endpoint);
	} else if (destination_) {
		sendTo(bytes, *destination_);
	} else {
		for (const auto &[id, peer] : peers_)
			sendTo(bytes, peer.endpoint);
	}
}

void UdpLink::sendTo(std::span<const uint8_t> bytes, const asio::ip::udp::endpoint &endpoint)
{
	std::error_code ec;
	socket_.send_to(asio::buffer(bytes.data(), bytes.size()), endpoint, 0, ec);
	if (ec == asio::error::would_block) {
		counters_.sendDropped++;
		return;
	}
	if (ec) {
		counters_.sendErrors++;
		lastError_ = makeTransportError(ec, "send to " + endpoint.address().to_string());
		return;
	}
	counters_.datagramsSent++;
	counters_.bytesSent += bytes.size();
	counters_.wireBytesSent += bytes.size() + overhead(endpoint);
}

} /* namespace facewire::protocol::transport */
