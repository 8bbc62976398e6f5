/* SPDX-License-Identifier: MIT */
/* TcpConnection: frame parsing that tells "need more bytes" from "bad length", and a bounded write queue. */
#include "tcp_connection.h"

#include <asio/write.hpp>

namespace facewire::protocol::transport {

TcpConnection::TcpConnection(asio::ip::tcp::socket socket, PeerId id, std::shared_ptr<TcpShared> shared)
	: socket_(std::move(socket)), id_(id), shared_(std::move(shared))
{
	std::error_code ec;
	const auto ep = socket_.remote_endpoint(ec);
	if (!ec) {
		const std::string ip = ep.address().to_string();
		remote_ = (ep.address().is_v6() ? "[" + ip + "]" : ip) + ":" + std::to_string(ep.port());
	}
	/* Keyframes are tiny and latency matters more than segment count. */
	socket_.set_option(asio::ip::tcp::no_delay(true), ec);
	pending_.reserve(kTcpFramePrefix + shared_->options.maxDatagramSize + kReadChunk);
}

void TcpConnection::start()
{
	read();
}

void TcpConnection::close(bool quiet)
{
	if (closed_)
		return;
	closed_ = true;
	std::error_code ec;
	socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ec);
	/* The queue stays: an aborted write may still name its front buffer. */
	socket_.close(ec);
	if (!quiet && shared_->alive && shared_->onClosed)
		shared_->onClosed(id_);
}

void TcpConnection::read()
{
	socket_.async_read_some(asio::buffer(chunk_),
				[self = shared_from_this()](const std::error_code &ec, std::size_t length) {
					self->onRead(ec, length);
				});
}

void TcpConnection::onRead(const std::error_code &ec, std::size_t length)
{
	if (closed_ || !shared_->alive)
		return;
	if (ec) {
		if (ec != asio::error::eof && ec != asio::error::operation_aborted) {
			shared_->counters.receiveErrors++;
			shared_->lastError = makeTransportError(ec, "read from " + remote_);
		}
		close();
		return;
	}

	pending_.insert(pending_.end(), chunk_.begin(), chunk_.begin() + length);
	std::size_t offset = 0;
	const std::size_t maxSize = shared_->options.maxDatagramSize;
	const std::shared_ptr<TcpShared> shared = shared_;
	while (pending_.size() - offset >= kTcpFramePrefix) {
		const std::size_t size = (std::size_t(pending_[offset]) << 8) | pending_[offset + 1];
		if (size > maxSize) {
			/* The stream cannot be resynchronised: drop this connection, not the link. */
			shared->counters.framingErrors++;
			shared->lastError = TransportError{ TransportErrc::SystemError, {},
							    "frame of " + std::to_string(size) + " bytes from " +
								    remote_ + " exceeds " + std::to_string(maxSize) };
			close();
			return;
		}
		if (pending_.size() - offset < kTcpFramePrefix + size)
			break;
		shared->counters.datagramsReceived++;
		shared->counters.bytesReceived += size;
		shared->counters.wireBytesReceived += size + kTcpFramePrefix;
		if (shared->onReceive)
			shared->onReceive(id_, std::span<const uint8_t>(pending_.data() + offset + kTcpFramePrefix, size));
		if (closed_ || !shared->alive)
			return;
		offset += kTcpFramePrefix + size;
	}
	pending_.erase(pending_.begin(), pending_.begin() + offset);
	read();
}

void TcpConnection::send(std::span<const uint8_t> bytes)
{
	if (closed_) {
		shared_->counters.sendDropped++;
		return;
	}
	const std::size_t frameSize = kTcpFramePrefix + bytes.size();
	if (queuedBytes_ + frameSize > shared_->options.maxTcpQueueBytes) {
		shared_->counters.sendDropped++;
		return;
	}
	std::vector<uint8_t> frame;
	frame.reserve(frameSize);
	frame.push_back(static_cast<uint8_t>(bytes.size() >> 8));
	frame.push_back(static_cast<uint8_t>(bytes.size() & 0xff));
	frame.insert(frame.end(), bytes.begin(), bytes.end());
	queue_.push_back(std::move(frame));
	queuedBytes_ += frameSize;
	if (!writing_)
		write();
}

void TcpConnection::write()
{
	writing_ = true;
	asio::async_write(socket_, asio::buffer(queue_.front()),
			  [self = shared_from_this()](const std::error_code &ec, std::size_t) {
				  self->writing_ = false;
				  if (self->closed_ || !self->shared_->alive)
					  return;
				  if (ec) {
					  self->shared_->counters.sendErrors++;
					  self->shared_->lastError = makeTransportError(ec, "write to " + self->remote_);
					  self->close();
					  return;
				  }
				  const std::size_t size = self->queue_.front().size();
				  self->queue_.pop_front();
				  self->queuedBytes_ -= size;
				  self->shared_->counters.datagramsSent++;
				  self->shared_->counters.bytesSent += size - kTcpFramePrefix;
				  self->shared_->counters.wireBytesSent += size;
				  if (!self->queue_.empty())
					  self->write();
			  });
}

} /* namespace facewire::protocol::transport */
