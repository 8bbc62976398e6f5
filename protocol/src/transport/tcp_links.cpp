/* SPDX-License-Identifier: MIT */
/* The TCP links: connect with exponential backoff; accept, cap and forget connections. */
#include "tcp_links.h"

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
	: TcpLinkBase(options), acceptor_(io)
{
	shared_->onClosed = [this](PeerId peer) { onClosed(peer); };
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
	for (auto &[id, connection] : connections_)
		connection->close(true);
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
		} else if (connections_.size() >= std::max<std::size_t>(shared->options.maxPeers, 1)) {
			shared->counters.peersRejected++;
			std::error_code ignored;
			socket.close(ignored);
		} else {
			const PeerId peer{ nextPeer_++ };
			auto connection = std::make_shared<TcpConnection>(std::move(socket), peer, shared);
			connections_[peer.value] = connection;
			shared->counters.peersAccepted++;
			connection->start();
			if (shared->onPeer)
				shared->onPeer(peer, PeerEvent::Connected);
			if (!shared->alive)
				return;
		}
		accept();
	});
}

void TcpReceiverLink::onClosed(PeerId peer)
{
	if (connections_.erase(peer.value) && shared_->onPeer)
		shared_->onPeer(peer, PeerEvent::Disconnected);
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
		it->second->send(bytes);
		return;
	}
	/* A connection may close itself while sending; iterate over a copy. */
	const auto all = connections_;
	for (const auto &[id, connection] : all)
		connection->send(bytes);
}

std::optional<std::string> TcpReceiverLink::peerAddress(PeerId peer) const
{
	const auto it = connections_.find(peer.value);
	if (it == connections_.end())
		return std::nullopt;
	return it->second->remote();
}

uint16_t TcpReceiverLink::localPort() const
{
	std::error_code ec;
	const auto ep = acceptor_.local_endpoint(ec);
	return ec ? 0 : ep.port();
}

} /* namespace facewire::protocol::transport */
