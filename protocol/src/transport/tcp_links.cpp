/* SPDX-License-Identifier: MIT */
/* The TCP links: connect with exponential backoff; accept, cap, time out and evict unconfirmed connections. */
#include "tcp_links.h"

#include <map>

#include <algorithm>
#include <vector>

namespace facewire::protocol::transport {

TcpLinkBase::TcpLinkBase(const LinkOptions &options)
	: shared_(std::make_shared<TcpShared>())
{
	shared_->options = options;
}

TcpSenderLink::TcpSenderLink(asio::io_context &io, const Address &dest, const LinkOptions &options)
	: TcpLinkBase(options), io_(io), dest_(dest.ip, dest.port), destText_(dest.toString()),
	  connecting_(io), retry_(io), backoff_(options.reconnectInitial)
{
	shared_->onClosed = [this](PeerId peer) { onClosed(peer); };
}

TcpSenderLink::~TcpSenderLink()
{
	close();
}

void TcpSenderLink::start()
{
	connect();
}

void TcpSenderLink::close()
{
	if (closed_)
		return;
	closed_ = true;
	shared_->alive = false;
	std::error_code ec;
	retry_.cancel();
	connecting_.close(ec);
	if (connection_)
		connection_->close(true);
	connection_.reset();
}

void TcpSenderLink::connect()
{
	std::error_code ec;
	connecting_.close(ec);
	connecting_ = asio::ip::tcp::socket(io_);
	const std::shared_ptr<TcpShared> shared = shared_;
	connecting_.async_connect(dest_, [this, shared](const std::error_code &error) {
		if (!shared->alive)
			return;
		onConnect(error);
	});
}

void TcpSenderLink::onConnect(const std::error_code &ec)
{
	if (ec == asio::error::operation_aborted)
		return;
	if (ec) {
		shared_->lastError = makeTransportError(ec, "connect to " + destText_);
		scheduleConnect();
		return;
	}

	const PeerId peer{ nextPeer_++ };
	connection_ = std::make_shared<TcpConnection>(std::move(connecting_), peer, shared_);
	connecting_ = asio::ip::tcp::socket(io_);
	backoff_ = shared_->options.reconnectInitial;
	if (everConnected_)
		shared_->counters.reconnects++;
	everConnected_ = true;
	shared_->counters.peersAccepted++;
	connection_->start();
	if (shared_->onPeer)
		shared_->onPeer(peer, PeerEvent::Connected);
}

void TcpSenderLink::scheduleConnect()
{
	retry_.expires_after(backoff_);
	backoff_ = std::min(backoff_ * 2, shared_->options.reconnectMax);
	const std::shared_ptr<TcpShared> shared = shared_;
	retry_.async_wait([this, shared](const std::error_code &ec) {
		if (ec || !shared->alive)
			return;
		connect();
	});
}

void TcpSenderLink::onClosed(PeerId peer)
{
	if (!connection_ || connection_->id() != peer)
		return;
	connection_.reset();
	if (shared_->onPeer)
		shared_->onPeer(peer, PeerEvent::Disconnected);
	if (shared_->alive)
		scheduleConnect();
}

void TcpSenderLink::send(std::span<const uint8_t> bytes, std::optional<PeerId> to)
{
	if (bytes.size() > shared_->options.maxDatagramSize) {
		shared_->counters.oversizeDropped++;
		return;
	}
	if (!connection_ || (to && *to != connection_->id())) {
		shared_->counters.sendDropped++;
		return;
	}
	connection_->send(bytes);
}

std::optional<PeerId> TcpSenderLink::destinationPeer() const
{
	if (!connection_)
		return std::nullopt;
	return connection_->id();
}

std::optional<std::string> TcpSenderLink::peerAddress(PeerId peer) const
{
	if (!connection_ || connection_->id() != peer)
		return std::nullopt;
	return connection_->remote();
}

uint16_t TcpSenderLink::localPort() const
{
	return 0;
}

TcpReceiverLink::TcpReceiverLink(asio::io_context &io, const LinkOptions &options)
	: TcpLinkBase(options), acceptor_(io), timer_(io)
{
	shared_->onClosed = [this](PeerId peer) { onClosed(peer); };
	/* Every frame passes here first, for the probation's byte budget and the idle clock. */
	shared_->onReceive = [this](PeerId from, std::span<const uint8_t> bytes) { onFrame(from, bytes); };
}

TcpReceiverLink::~TcpReceiverLink()
{
	close();
}

std::optional<TransportError> TcpReceiverLink::listen(const Address &address)
{
	const asio::ip::tcp::endpoint endpoint(address.ip, address.port);
	const std::string where = address.toString();
	std::error_code ec;
	acceptor_.open(endpoint.protocol(), ec);
	if (ec)
		return makeTransportError(ec, "open listener for " + where);
	/* Lets a restarted receiver bind while old connections sit in TIME_WAIT; a live listener still conflicts. */
	acceptor_.set_option(asio::ip::tcp::acceptor::reuse_address(true), ec);
	if (!ec)
		acceptor_.bind(endpoint, ec);
	if (ec)
		return makeTransportError(ec, "bind " + where);
	acceptor_.listen(asio::socket_base::max_listen_connections, ec);
	if (ec)
		return makeTransportError(ec, "listen on " + where);
	accept();
	return std::nullopt;
}

void TcpReceiverLink::close()
{
	if (closed_)
		return;
	closed_ = true;
	shared_->alive = false;
	std::error_code ec;
	acceptor_.close(ec);
	timer_.cancel();
	for (auto &[id, slot] : connections_)
		slot.connection->close(true);
	connections_.clear();
}

void TcpReceiverLink::accept()
{
	const std::shared_ptr<TcpShared> shared = shared_;
	acceptor_.async_accept([this, shared](const std::error_code &ec, asio::ip::tcp::socket socket) {
		if (!shared->alive || ec == asio::error::operation_aborted)
			return;
		if (ec) {
			/* EMFILE and friends: keep accepting, the next one may succeed. */
			shared->counters.receiveErrors++;
			shared->lastError = makeTransportError(ec, "accept");
		} else if (connections_.size() >= std::max<std::size_t>(shared->options.maxPeers, 1) &&
			   !evictOldestUnconfirmed()) {
			/* Every slot holds a confirmed peer: those are never given up for a stranger. */
			shared->counters.peersRejected++;
			std::error_code ignored;
			socket.close(ignored);
		} else if (shared->alive) {
			const PeerId peer{ nextPeer_++ };
			std::error_code endpointError;
			const asio::ip::address host = socket.remote_endpoint(endpointError).address();
			auto connection = std::make_shared<TcpConnection>(std::move(socket), peer, shared);
			const Clock::time_point now = Clock::now();
			connections_[peer.value] = Slot{ connection, now, now, 0, false, host };
			shared->counters.peersAccepted++;
			connection->start();
			if (shared->onPeer)
				shared->onPeer(peer, PeerEvent::Connected);
			if (!shared->alive)
				return;
			armTimer();
		}
		if (!shared->alive)
			return;
		accept();
	});
}

/*
 * Idle connections must not lock the real sender out: at the cap an
 * unconfirmed connection makes room, the oldest of the host that holds the
 * most unconfirmed ones. Squatters that reconnect at once then churn their
 * own host's slots, not a real sender's newly made connection. Its
 * Disconnected event is reported as for any close.
 */
bool TcpReceiverLink::evictOldestUnconfirmed()
{
	std::map<asio::ip::address, std::size_t> perHost;
	for (const auto &[id, slot] : connections_)
		if (!slot.confirmed)
			perHost[slot.host]++;
	if (perHost.empty())
		return false;
	const auto greedy = std::max_element(perHost.begin(), perHost.end(),
					     [](const auto &a, const auto &b) { return a.second < b.second; });
	/* Ids grow with every accept, so the first one found is that host's oldest. */
	for (auto &[id, slot] : connections_) {
		if (slot.confirmed || slot.host != greedy->first)
			continue;
		const std::shared_ptr<TcpConnection> victim = slot.connection;
		shared_->counters.peersEvicted++;
		victim->close();
		return true;
	}
	return false;
}

void TcpReceiverLink::confirmPeer(PeerId peer)
{
	const auto it = connections_.find(peer.value);
	if (it == connections_.end() || it->second.confirmed)
		return;
	it->second.confirmed = true;
	it->second.lastHeard = Clock::now();
	/* Its deadline changed (earlier, if confirmedIdleTimeout is the shorter). */
	armTimer();
}

void TcpReceiverLink::onFrame(PeerId from, std::span<const uint8_t> bytes)
{
	const auto it = connections_.find(from.value);
	if (it == connections_.end())
		return;
	Slot &slot = it->second;
	slot.lastHeard = Clock::now();
	const std::size_t budget = shared_->options.maxUnconfirmedBytes;
	if (!slot.confirmed && budget > 0) {
		slot.unconfirmedBytes += kTcpFramePrefix + bytes.size();
		if (slot.unconfirmedBytes > budget) {
			/* Talks a lot and says nothing the session accepts. */
			const std::shared_ptr<TcpConnection> connection = slot.connection;
			shared_->counters.peersOverBudget++;
			shared_->lastError = TransportError{ TransportErrc::SystemError, {},
							     "unconfirmed connection from " + connection->remote() +
								     " sent more than " + std::to_string(budget) +
								     " bytes: closed" };
			connection->close();
			return;
		}
	}
	if (onReceive_)
		onReceive_(from, bytes);
}

void TcpReceiverLink::onClosed(PeerId peer)
{
	if (connections_.erase(peer.value) && shared_->onPeer)
		shared_->onPeer(peer, PeerEvent::Disconnected);
}

TcpReceiverLink::Clock::time_point TcpReceiverLink::deadline(const Slot &slot) const
{
	const LinkOptions &o = shared_->options;
	if (!slot.confirmed)
		return o.unconfirmedTimeout.count() > 0 ? slot.accepted + o.unconfirmedTimeout : Clock::time_point::max();
	return o.confirmedIdleTimeout.count() > 0 ? slot.lastHeard + o.confirmedIdleTimeout : Clock::time_point::max();
}

/* The next wake-up is the earliest deadline of any connection. */
void TcpReceiverLink::armTimer()
{
	Clock::time_point next = Clock::time_point::max();
	for (const auto &[id, slot] : connections_)
		next = std::min(next, deadline(slot));
	if (next == Clock::time_point::max() || (armedFor_ && *armedFor_ <= next))
		return;
	armedFor_ = next;
	timer_.expires_at(next);
	const std::shared_ptr<TcpShared> shared = shared_;
	timer_.async_wait([this, shared](const std::error_code &ec) {
		if (ec || !shared->alive)
			return;
		onTimer();
	});
}

void TcpReceiverLink::onTimer()
{
	armedFor_.reset();
	/* A Disconnected handler may close the link: test a copy of the shared state, not a member. */
	const std::shared_ptr<TcpShared> shared = shared_;
	const Clock::time_point now = Clock::now();
	std::vector<std::shared_ptr<TcpConnection>> due;
	for (const auto &[id, slot] : connections_)
		if (deadline(slot) <= now)
			due.push_back(slot.connection);
	for (const auto &connection : due) {
		shared->counters.peersTimedOut++;
		connection->close();
		if (!shared->alive)
			return;
	}
	armTimer();
}

void TcpReceiverLink::send(std::span<const uint8_t> bytes, std::optional<PeerId> to)
{
	if (bytes.size() > shared_->options.maxDatagramSize) {
		shared_->counters.oversizeDropped++;
		return;
	}
	if (to) {
		const auto it = connections_.find(to->value);
		if (it == connections_.end()) {
			shared_->counters.sendDropped++;
			return;
		}
		it->second.connection->send(bytes);
		return;
	}
	/* A connection may close itself while sending; iterate over a copy. */
	std::vector<std::shared_ptr<TcpConnection>> all;
	all.reserve(connections_.size());
	for (const auto &[id, slot] : connections_)
		all.push_back(slot.connection);
	for (const auto &connection : all)
		connection->send(bytes);
}

std::optional<std::string> TcpReceiverLink::peerAddress(PeerId peer) const
{
	const auto it = connections_.find(peer.value);
	if (it == connections_.end())
		return std::nullopt;
	return it->second.connection->remote();
}

uint16_t TcpReceiverLink::localPort() const
{
	std::error_code ec;
	const auto ep = acceptor_.local_endpoint(ec);
	return ec ? 0 : ep.port();
}

} /* namespace facewire::protocol::transport */
