/* SPDX-License-Identifier: MIT */
/* The TCP links: a sender that connects and reconnects, a receiver that keeps up to maxPeers, confirmed ones first. */
#pragma once

#include <map>
#include <memory>

#include <asio/ip/tcp.hpp>
#include <asio/steady_timer.hpp>

#include "facewire/protocol/transport/link.h"
#include "tcp_connection.h"

namespace facewire::protocol::transport {

/* Methods every TCP link shares, over the state its connections also hold. */
class TcpLinkBase : public Link
{
public:
	void setReceiveHandler(ReceiveHandler handler) override { shared_->onReceive = std::move(handler); }
	void setPeerHandler(PeerHandler handler) override { shared_->onPeer = std::move(handler); }
	const LinkCounters &counters() const override { return shared_->counters; }
	std::optional<TransportError> lastError() const override { return shared_->lastError; }

protected:
	explicit TcpLinkBase(const LinkOptions &options);

	std::shared_ptr<TcpShared> shared_;
	uint32_t nextPeer_ = 1;
};

class TcpSenderLink final : public TcpLinkBase
{
public:
	TcpSenderLink(asio::io_context &io, const Address &dest, const LinkOptions &options);
	~TcpSenderLink() override;

	void start();

	void send(std::span<const uint8_t> bytes, std::optional<PeerId> to = {}) override;
	void close() override;
	std::size_t peerCount() const override { return connection_ ? 1 : 0; }
	std::optional<std::string> peerAddress(PeerId peer) const override;
	std::optional<PeerId> destinationPeer() const override;
	uint16_t localPort() const override;
	bool connected() const override { return connection_ != nullptr; }

private:
	void connect();
	void onConnect(const std::error_code &ec);
	void scheduleConnect();
	void onClosed(PeerId peer);

	asio::io_context &io_;
	asio::ip::tcp::endpoint dest_;
	std::string destText_;
	asio::ip::tcp::socket connecting_;
	asio::steady_timer retry_;
	std::chrono::milliseconds backoff_;
	std::shared_ptr<TcpConnection> connection_;
	bool everConnected_ = false;
	bool closed_ = false;
};

/*
 * Accepts up to maxPeers connections. Until the daemon confirms one
 * (confirmPeer), it is on probation: the oldest such is evicted for a
 * newcomer at the cap, and it is closed after unconfirmedTimeout or beyond
 * maxUnconfirmedBytes. One timer serves every deadline: it is armed for the
 * earliest one and re-armed after each sweep.
 */
class TcpReceiverLink final : public TcpLinkBase
{
public:
	TcpReceiverLink(asio::io_context &io, const LinkOptions &options);
	~TcpReceiverLink() override;

	std::optional<TransportError> listen(const Address &address);

	void setReceiveHandler(ReceiveHandler handler) override { onReceive_ = std::move(handler); }
	void send(std::span<const uint8_t> bytes, std::optional<PeerId> to = {}) override;
	void confirmPeer(PeerId peer) override;
	void close() override;
	std::size_t peerCount() const override { return connections_.size(); }
	std::optional<std::string> peerAddress(PeerId peer) const override;
	uint16_t localPort() const override;
	bool connected() const override { return !closed_; }

private:
	using Clock = std::chrono::steady_clock;

	struct Slot {
		std::shared_ptr<TcpConnection> connection;
		Clock::time_point accepted;
		Clock::time_point lastHeard;
		std::size_t unconfirmedBytes = 0;
		bool confirmed = false;
		/* The remote host (not port): a host with many unconfirmed connections gives them up first. */
		asio::ip::address host;
	};

	void accept();
	bool evictOldestUnconfirmed();
	void onFrame(PeerId from, std::span<const uint8_t> bytes);
	void onClosed(PeerId peer);
	Clock::time_point deadline(const Slot &slot) const;
	void armTimer();
	void onTimer();

	asio::ip::tcp::acceptor acceptor_;
	asio::steady_timer timer_;
	std::optional<Clock::time_point> armedFor_;
	ReceiveHandler onReceive_;
	std::map<uint32_t, Slot> connections_;
	bool closed_ = false;
};

} /* namespace facewire::protocol::transport */
