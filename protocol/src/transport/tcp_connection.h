/* SPDX-License-Identifier: MIT */
/* TcpConnection: one TCP stream carrying datagrams as 2-byte big-endian length + bytes. */
#pragma once

#include <array>
#include <deque>
#include <functional>
#include <memory>
#include <vector>

#include <asio/ip/tcp.hpp>

#include "facewire/protocol/transport/link.h"

namespace facewire::protocol::transport {

/* What a link and its connections share; outlives the link while handlers are pending. */
struct TcpShared {
	LinkOptions options;
	LinkCounters counters;
	std::optional<TransportError> lastError;
	Link::ReceiveHandler onReceive;
	Link::PeerHandler onPeer;
	/* Set by the owning link; called only while alive. */
	std::function<void(PeerId)> onClosed;
	bool alive = true;
};

class TcpConnection : public std::enable_shared_from_this<TcpConnection>
{
public:
	/* One read of the stream; a partial frame is kept in pending_, at most one frame long. */
	static constexpr std::size_t kReadChunk = 4096;

	TcpConnection(asio::ip::tcp::socket socket, PeerId id, std::shared_ptr<TcpShared> shared);

	void start();
	/* Frames and queues; drops (counted) when the queue is over its byte cap. */
	void send(std::span<const uint8_t> bytes);
	/* Closes the socket; the owner hears of it through onClosed unless `quiet`. */
	void close(bool quiet = false);

	PeerId id() const { return id_; }
	const std::string &remote() const { return remote_; }

private:
	void read();
	void onRead(const std::error_code &ec, std::size_t length);
	void write();

	asio::ip::tcp::socket socket_;
	PeerId id_;
	std::shared_ptr<TcpShared> shared_;
	std::string remote_;
	bool closed_ = false;

	std::array<uint8_t, kReadChunk> chunk_;
	std::vector<uint8_t> pending_;

	std::deque<std::vector<uint8_t>> queue_;
	std::size_t queuedBytes_ = 0;
	bool writing_ = false;
};

} /* namespace facewire::protocol::transport */
