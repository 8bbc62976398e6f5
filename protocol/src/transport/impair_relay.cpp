/* SPDX-License-Identifier: MIT */
/* ImpairRelay: two sockets, one timer over a due-time heap, replies to the latest client. */
#include "facewire/protocol/transport/impair_relay.h"

namespace facewire::protocol::transport {

ImpairRelay::ImpairRelay(asio::io_context &io, const ImpairmentConfig &config, std::size_t maxQueued)
	: impairment_(config), maxQueued_(maxQueued), listen_(io), forward_(io), timer_(io)
{
}

ImpairRelay::~ImpairRelay()
{
	stop();
}

Result<std::unique_ptr<ImpairRelay>, TransportError>
ImpairRelay::open(asio::io_context &io, const Address &listen, const Address &forward,
		  const ImpairmentConfig &config, std::size_t maxQueued)
{
	if (auto why = config.validate())
		return unexpected(TransportError{ TransportErrc::BadAddress, {}, "bad impairment: " + *why });
	if (listen.kind != TransportKind::Udp || forward.kind != TransportKind::Udp)
		return unexpected(TransportError{ TransportErrc::BadAddress, {},
						  "the relay takes unicast udp:// addresses only" });

	std::unique_ptr<ImpairRelay> relay(new ImpairRelay(io, config, maxQueued));
	const asio::ip::udp::endpoint listenAt(listen.ip, listen.port);
	relay->forwardTo_ = asio::ip::udp::endpoint(forward.ip, forward.port);
	std::error_code ec;

	relay->listen_.open(listenAt.protocol(), ec);
	if (!ec)
		relay->listen_.bind(listenAt, ec);
	if (ec)
		return unexpected(makeTransportError(ec, "bind " + listen.toString()));

	const asio::ip::address any = forward.ip.is_v6()
		? asio::ip::address(asio::ip::address_v6::any())
		: asio::ip::address(asio::ip::address_v4::any());
	relay->forward_.open(relay->forwardTo_.protocol(), ec);
	if (!ec)
		relay->forward_.bind(asio::ip::udp::endpoint(any, 0), ec);
	if (ec)
		return unexpected(makeTransportError(ec, "open forward socket for " + forward.toString()));

	relay->listen_.non_blocking(true, ec);
	relay->forward_.non_blocking(true, ec);
	relay->receiveListen();
	relay->receiveForward();
	return relay;
}

uint16_t ImpairRelay::listenPort() const
{
	std::error_code ec;
	const auto ep = listen_.local_endpoint(ec);
	return ec ? 0 : ep.port();
}

void ImpairRelay::stop()
{
	if (stopped_)
		return;
	stopped_ = true;
	*alive_ = false;
	std::error_code ec;
	listen_.close(ec);
	forward_.close(ec);
	timer_.cancel();
	queue_ = {};
}

RelayDirectionStats &ImpairRelay::statsOf(ImpairDirection direction)
{
	return direction == ImpairDirection::Forward ? stats_.forward : stats_.backward;
}

void ImpairRelay::receiveListen()
{
	listen_.async_receive_from(asio::buffer(listenBuffer_), listenFrom_,
				   [this, alive = alive_](const std::error_code &ec, std::size_t length) {
					   if (!*alive || ec == asio::error::operation_aborted)
						   return;
					   if (!ec) {
						   if (length >= listenBuffer_.size()) {
							   stats_.oversize++;
						   } else {
							   client_ = listenFrom_;
							   handle(ImpairDirection::Forward,
								  std::span<const uint8_t>(listenBuffer_.data(), length),
								  forwardTo_);
						   }
					   }
					   receiveListen();
				   });
}

void ImpairRelay::receiveForward()
{
	forward_.async_receive_from(asio::buffer(forwardBuffer_), forwardFrom_,
				    [this, alive = alive_](const std::error_code &ec, std::size_t length) {
					    if (!*alive || ec == asio::error::operation_aborted)
						    return;
					    if (!ec) {
						    if (forwardFrom_ != forwardTo_)
							    stats_.foreign++;
						    else if (length >= forwardBuffer_.size())
							    stats_.oversize++;
						    else if (client_)
							    handle(ImpairDirection::Backward,
								   std::span<const uint8_t>(forwardBuffer_.data(), length),
								   *client_);
					    }
					    receiveForward();
				    });
}

void ImpairRelay::handle(ImpairDirection direction, std::span<const uint8_t> bytes, const asio::ip::udp::endpoint &to)
{
	RelayDirectionStats &stats = statsOf(direction);
	stats.in++;
	const uint64_t index = index_[static_cast<int>(direction)]++;
	const ImpairDecision decision = impairment_.decide(direction, index);
	if (decision.dropped) {
		stats.dropped++;
		return;
	}
	if (decision.reordered)
		stats.reordered++;
	if (decision.corrupted)
		stats.corrupted++;

	std::vector<uint8_t> copy(bytes.begin(), bytes.end());
	if (decision.duplicated) {
		stats.duplicated++;
		enqueue(direction, to, copy, decision.duplicateDelay);
	}
	Impairment::corrupt(decision, copy);
	enqueue(direction, to, std::move(copy), decision.delay);
	flush();
	arm();
}

void ImpairRelay::enqueue(ImpairDirection direction, const asio::ip::udp::endpoint &to, std::vector<uint8_t> bytes,
			  std::chrono::microseconds delay)
{
	if (queue_.size() >= maxQueued_) {
		statsOf(direction).overflow++;
		return;
	}
	queue_.push(Pending{ Clock::now() + delay, order_++, direction, to, std::move(bytes) });
}

void ImpairRelay::flush()
{
	const Clock::time_point now = Clock::now();
	while (!queue_.empty() && queue_.top().due <= now) {
		const Pending &next = queue_.top();
		asio::ip::udp::socket &socket = next.direction == ImpairDirection::Forward ? forward_ : listen_;
		std::error_code ec;
		socket.send_to(asio::buffer(next.bytes), next.to, 0, ec);
		RelayDirectionStats &stats = statsOf(next.direction);
		if (ec)
			stats.sendErrors++;
		else
			stats.out++;
		queue_.pop();
	}
}

void ImpairRelay::arm()
{
	if (queue_.empty() || stopped_)
		return;
	/* Re-arming cancels the earlier wait; its handler sees operation_aborted. */
	timer_.expires_at(queue_.top().due);
	timer_.async_wait([this, alive = alive_](const std::error_code &ec) {
		if (!*alive || ec)
			return;
		flush();
		arm();
	});
}

} /* namespace facewire::protocol::transport */
