/* SPDX-License-Identifier: MIT */
/* UdpLink: unicast and multicast datagrams on one socket, sources mapped to peer ids. */
#pragma once

#include <array>
#include <map>
#include <memory>

#include <asio/ip/udp.hpp>

#include "facewire/protocol/transport/link.h"

namespace facewire::protocol::transport {

/* Confirmed sources kept against floods; more are a restart loop's leftovers. */
inline constexpr std::size_t kMaxConfirmedPeers = 4;

class UdpLink final : public Link
{
public:
	enum class Role { Sender, Receiver };

	static Result<std::unique_ptr<Link>, TransportError>
	open(asio::io_context &io, const Address &address, const LinkOptions &options, Role role);

	~UdpLink() override;

	void setReceiveHandler(ReceiveHandler handler) override { onReceive_ = std::move(handler); }
	void setPeerHandler(PeerHandler handler) override { onPeer_ = std::move(handler); }
	void send(std::span<const uint8_t> bytes, std::optional<PeerId> to = {}) override;
	void confirmPeer(PeerId peer) override;
	void close() override;
	std::size_t peerCount() const override { return peers_.size(); }
	std::optional<std::string> peerAddress(PeerId peer) const override;
	std::optional<PeerId> destinationPeer() const override;
	uint16_t localPort() const override;
	bool connected() const override { return !closed_; }
	const LinkCounters &counters() const override { return counters_; }
	std::optional<TransportError> lastError() const override { return lastError_; }

private:
	struct Peer {
		asio::ip::udp::endpoint endpoint;
		uint64_t lastHeard = 0;
		/* confirmPeer(): kept against a flood of new sources (0 = not confirmed, else when). */
		uint64_t confirmed = 0;
	};

	UdpLink(asio::io_context &io, const LinkOptions &options, Role role);

	void startReceive();
	void onReceive(const std::error_code &ec, std::size_t length);
	PeerId peerFor(const asio::ip::udp::endpoint &endpoint);
	void sendTo(std::span<const uint8_t> bytes, const asio::ip::udp::endpoint &endpoint);
	std::size_t overhead(const asio::ip::udp::endpoint &endpoint) const;

	LinkOptions options_;
	Role role_;
	asio::ip::udp::socket socket_;
	std::optional<asio::ip::udp::endpoint> destination_;
	std::optional<PeerId> destinationPeer_;

	/* Shared with pending handlers so that none touches a destroyed link. */
	std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
	bool closed_ = false;

	std::array<uint8_t, kReceiveBufferSize> buffer_;
	asio::ip::udp::endpoint from_;

	std::map<uint32_t, Peer> peers_;
	std::map<asio::ip::udp::endpoint, uint32_t> byEndpoint_;
	uint32_t nextPeer_ = 1;
	uint64_t tick_ = 0;

	ReceiveHandler onReceive_;
	PeerHandler onPeer_;
	LinkCounters counters_;
	std::optional<TransportError> lastError_;
};

} /* namespace facewire::protocol::transport */
