/* SPDX-License-Identifier: MIT */
/* Link: datagrams to and from peers, the same over UDP, UDP multicast and length-framed TCP. */
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include <asio/io_context.hpp>
#include <asio/ip/address.hpp>

#include "facewire/protocol/result.h"
#include "facewire/protocol/transport/address.h"
#include "facewire/protocol/transport/transport_error.h"
#include "facewire/protocol/wire_format.h"

namespace facewire::protocol::transport {

/*
 * A remote end: a UDP source address or one TCP connection. Ids are never
 * reused within a Link, so a reconnected TCP peer or an evicted and
 * returning UDP source gets a new id. 0 is never a valid id.
 */
struct PeerId {
	uint32_t value = 0;
	friend bool operator==(PeerId, PeerId) = default;
	friend auto operator<=>(PeerId, PeerId) = default;
};

/* IPv4 20 + UDP 8, IPv6 40 + UDP 8: what each datagram costs on top of its payload. */
inline constexpr std::size_t kUdpIpv4Overhead = 28;
inline constexpr std::size_t kUdpIpv6Overhead = 48;
/* TCP frames a datagram as a 2-byte big-endian length + the bytes. */
inline constexpr std::size_t kTcpFramePrefix = 2;
/* Larger than any datagram we accept, so an oversized one is seen, not truncated to fit. */
inline constexpr std::size_t kReceiveBufferSize = 1500;

/*
 * Counters since the link opened. "bytes" are payload only; "wireBytes" add
 * the UDP/IP headers (28 or 48 per datagram) for UDP, and the 2-byte length
 * prefix for TCP (TCP/IP headers are not counted: segments coalesce frames,
 * so there is no per-datagram figure to give).
 */
struct LinkCounters {
	uint64_t datagramsSent = 0;
	uint64_t bytesSent = 0;
	uint64_t wireBytesSent = 0;
	uint64_t datagramsReceived = 0;
	uint64_t bytesReceived = 0;
	uint64_t wireBytesReceived = 0;
	uint64_t oversizeDropped = 0;	/* received above maxDatagramSize, or asked to send one */
	uint64_t sendErrors = 0;	/* the socket refused (unreachable, ...); see lastError() */
	uint64_t sendDropped = 0;	/* no connection yet, unknown peer or TCP queue full */
	uint64_t receiveErrors = 0;
	uint64_t framingErrors = 0;	/* TCP length above the maximum: connection closed */
	uint64_t peersAccepted = 0;
	uint64_t peersRejected = 0;	/* TCP connections beyond maxPeers with every slot confirmed, closed at once */
	/* UDP: sources forgotten to make room (least recently heard). TCP: unconfirmed connections closed for a newcomer (oldest first). */
	uint64_t peersEvicted = 0;
	uint64_t peersTimedOut = 0;	/* TCP: unconfirmed past unconfirmedTimeout, or confirmed and silent past confirmedIdleTimeout */
	uint64_t peersOverBudget = 0;	/* TCP: unconfirmed connections that delivered more than maxUnconfirmedBytes */
	uint64_t reconnects = 0;	/* TCP sender: connections made after the first */
};

struct LinkOptions {
	/* Datagrams above this are dropped and counted, both ways. */
	std::size_t maxDatagramSize = kMaxDatagramSize;
	/* Receiver: UDP sources remembered, TCP connections accepted. 1 = "one sender". */
	std::size_t maxPeers = 64;
	/* TCP: bytes waiting to be written per connection before send() drops. */
	std::size_t maxTcpQueueBytes = 64 * 1024;
	/*
	 * TCP receiver: a connection not confirmed (confirmPeer) this long after
	 * its accept is closed, however many bytes it trickles. Longer than the
	 * receiver session's 3 s sessionTimeout, so a restarted sender whose first
	 * datagrams wait for the old session to time out is confirmed in time.
	 * 0 = never.
	 */
	std::chrono::milliseconds unconfirmedTimeout{ 5000 };
	/*
	 * TCP receiver: a confirmed connection that delivered nothing this long
	 * is closed, so a sender whose host vanished does not hold its slot for
	 * ever (a sender sends at least a HEARTBEAT a second). 0 = never.
	 */
	std::chrono::milliseconds confirmedIdleTimeout{ 30000 };
	/*
	 * TCP receiver: bytes (frames with their prefixes) an unconfirmed
	 * connection may deliver before it is closed. A sender is confirmed by
	 * its first datagram (SESSION); 64 KiB is a texture pass at full speed
	 * and bounds what one unproven connection makes the receiver open.
	 * 0 = no limit.
	 */
	std::size_t maxUnconfirmedBytes = 64 * 1024;
	/* TCP sender: first retry delay, doubled after each failure up to the maximum. */
	std::chrono::milliseconds reconnectInitial{ 100 };
	std::chrono::milliseconds reconnectMax{ 2000 };
	/* Multicast: hop limit, and whether our own host sees the group (tests on one host do). */
	int multicastTtl = 1;
	bool multicastLoopback = true;
	/*
	 * Multicast: the local IPv4 address of the interface to send on and join
	 * with (IPv6: unused, the default interface). Unset: the default one, and
	 * if that fails (no multicast route, as on a machine with only lo), the
	 * loopback interface.
	 */
	std::optional<asio::ip::address_v4> multicastInterface;
};

enum class PeerEvent { Connected, Disconnected };

class Link
{
public:
	using ReceiveHandler = std::function<void(PeerId from, std::span<const uint8_t> bytes)>;
	using PeerHandler = std::function<void(PeerId peer, PeerEvent event)>;

	virtual ~Link() = default;
	Link(const Link &) = delete;
	Link &operator=(const Link &) = delete;

	/*
	 * Handlers run on the io_context thread; the byte span is valid only
	 * during the call. Set them before running the io_context.
	 */
	virtual void setReceiveHandler(ReceiveHandler handler) = 0;
	/* TCP connections opening and closing; UDP reports a source's first datagram. */
	virtual void setPeerHandler(PeerHandler handler) = 0;

	/*
	 * Sends one datagram. `to` unset: the destination (sender link) or every
	 * known peer (receiver link). Never blocks and never throws; a failure is
	 * counted (and kept in lastError()). Call on the io_context thread.
	 */
	virtual void send(std::span<const uint8_t> bytes, std::optional<PeerId> to = {}) = 0;

	/*
	 * The daemon's word that `peer` sent a datagram its session accepted
	 * (authentic, in secure mode). TCP receiver: a confirmed connection is
	 * never evicted for a newcomer and is not subject to unconfirmedTimeout
	 * or maxUnconfirmedBytes; unconfirmed ones are. UDP: a confirmed source
	 * keeps its id when a flood of new source ports fills the table (the
	 * least recently heard unconfirmed one is forgotten instead; at most
	 * kMaxConfirmedPeers are kept confirmed). Unknown peers are ignored. The
	 * TCP sender: nothing to do.
	 */
	virtual void confirmPeer(PeerId peer) { (void)peer; }

	/* Stops all I/O; handlers are not called afterwards. Idempotent. */
	virtual void close() = 0;

	virtual std::size_t peerCount() const = 0;
	/* The remote address of a peer, if it is known. */
	virtual std::optional<std::string> peerAddress(PeerId peer) const = 0;
	/*
	 * Sender link: the peer that is the configured destination (UDP: its
	 * address as a source; TCP: the current connection), whose datagrams
	 * come from where the stream goes anyway. None for a multicast group
	 * (a group is never a source) and on a receiver link.
	 */
	virtual std::optional<PeerId> destinationPeer() const { return std::nullopt; }
	/* The bound local port (useful after binding port 0). */
	virtual uint16_t localPort() const = 0;
	/* TCP sender: connected now. UDP: always true. */
	virtual bool connected() const = 0;

	virtual const LinkCounters &counters() const = 0;
	/* The last send or receive error, for a stats line. */
	virtual std::optional<TransportError> lastError() const = 0;

protected:
	Link() = default;
};

/*
 * Sender side. UDP: an unbound socket sending to `dest` and receiving the
 * replies on it. Multicast: the same, with TTL and loopback set. TCP: connects
 * in the background, retrying with backoff, and reconnects when the
 * connection drops; send() before a connection is counted in sendDropped.
 */
Result<std::unique_ptr<Link>, TransportError>
openSenderLink(asio::io_context &io, const Address &dest, const LinkOptions &options = {});

/*
 * Receiver side. UDP: binds `listen` and replies to each source. Multicast:
 * binds the group's port with reuse_address and joins the group. TCP:
 * listens and keeps up to maxPeers connections: at the cap a newcomer
 * evicts the oldest unconfirmed one, and is refused only when all are
 * confirmed (see confirmPeer and the TCP receiver options). AddressInUse,
 * PermissionDenied, MulticastUnavailable or SystemError when that fails.
 */
Result<std::unique_ptr<Link>, TransportError>
openReceiverLink(asio::io_context &io, const Address &listen, const LinkOptions &options = {});

} /* namespace facewire::protocol::transport */
