/* SPDX-License-Identifier: MIT */
/* ImpairRelay: a UDP relay applying an Impairment both ways, with timers on the io_context. */
#pragma once

#include <array>
#include <chrono>
#include <memory>
#include <queue>
#include <vector>

#include <asio/io_context.hpp>
#include <asio/ip/udp.hpp>
#include <asio/steady_timer.hpp>

#include "facewire/protocol/result.h"
#include "facewire/protocol/transport/address.h"
#include "facewire/protocol/transport/impairment.h"
#include "facewire/protocol/transport/link.h"
#include "facewire/protocol/transport/transport_error.h"

namespace facewire::protocol::transport {

struct RelayDirectionStats {
	uint64_t in = 0;
	uint64_t out = 0;
	uint64_t dropped = 0;		/* by the loss decision */
	uint64_t duplicated = 0;
	uint64_t reordered = 0;
	uint64_t corrupted = 0;
	uint64_t overflow = 0;		/* queue full: dropped on top of the loss rate */
	uint64_t sendErrors = 0;
};

struct RelayStats {
	RelayDirectionStats forward;	/* listen -> forward */
	RelayDirectionStats backward;	/* replies, to the latest listen-side source */
	uint64_t foreign = 0;		/* on the forward socket from anyone but the forward address */
	uint64_t oversize = 0;
};

class ImpairRelay
{
public:
	/* Datagrams waiting for their time; more are dropped (counted in overflow). */
	static constexpr std::size_t kDefaultMaxQueued = 4096;

	static Result<std::unique_ptr<ImpairRelay>, TransportError>
	open(asio::io_context &io, const Address &listen, const Address &forward,
	     const ImpairmentConfig &config, std::size_t maxQueued = kDefaultMaxQueued);

	~ImpairRelay();
	ImpairRelay(const ImpairRelay &) = delete;
	ImpairRelay &operator=(const ImpairRelay &) = delete;

	uint16_t listenPort() const;
	const RelayStats &stats() const { return stats_; }
	std::size_t queued() const { return queue_.size(); }
	/* Closes both sockets and drops what is queued. Idempotent. */
	void stop();

private:
	using Clock = std::chrono::steady_clock;

	struct Pending {
		Clock::time_point due;
		uint64_t order;		/* ties keep arrival order */
		ImpairDirection direction;
		asio::ip::udp::endpoint to;
		std::vector<uint8_t> bytes;
	};
	struct Later {
		bool operator()(const Pending &a, const Pending &b) const
		{
			return a.due != b.due ? a.due > b.due : a.order > b.order;
		}
	};

	ImpairRelay(asio::io_context &io, const ImpairmentConfig &config, std::size_t maxQueued);

	void receiveListen();
	void receiveForward();
	void handle(ImpairDirection direction, std::span<const uint8_t> bytes, const asio::ip::udp::endpoint &to);
	void enqueue(ImpairDirection direction, const asio::ip::udp::endpoint &to, std::vector<uint8_t> bytes,
		     std::chrono::microseconds delay);
	void flush();
	void arm();
	RelayDirectionStats &statsOf(ImpairDirection direction);

	Impairment impairment_;
	std::size_t maxQueued_;
	asio::ip::udp::socket listen_;
	asio::ip::udp::socket forward_;
	asio::ip::udp::endpoint forwardTo_;
	std::optional<asio::ip::udp::endpoint> client_;
	asio::steady_timer timer_;
	std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
	bool stopped_ = false;

	std::array<uint8_t, kReceiveBufferSize> listenBuffer_;
	std::array<uint8_t, kReceiveBufferSize> forwardBuffer_;
	asio::ip::udp::endpoint listenFrom_;
	asio::ip::udp::endpoint forwardFrom_;

	std::priority_queue<Pending, std::vector<Pending>, Later> queue_;
	uint64_t order_ = 0;
	uint64_t index_[2] = { 0, 0 };
	RelayStats stats_;
};

} /* namespace facewire::protocol::transport */
