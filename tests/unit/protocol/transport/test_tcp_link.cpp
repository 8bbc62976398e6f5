/* SPDX-License-Identifier: MIT */
/* TCP links on loopback: framing, oversize, reconnect, and the receiver's cap, eviction, timeouts and byte budget. */
#include <gtest/gtest.h>

#include <asio/ip/tcp.hpp>
#include <asio/write.hpp>

#include "facewire/protocol/transport/link.h"
#include "io_helpers.h"

using namespace facewire::protocol::transport;
using namespace facewire::protocol::transport::test;

namespace {

struct Received {
	PeerId from;
	std::vector<uint8_t> bytes;
};

void collect(Link &link, std::vector<Received> &out)
{
	link.setReceiveHandler([&out](PeerId from, std::span<const uint8_t> bytes) {
		out.push_back({ from, std::vector<uint8_t>(bytes.begin(), bytes.end()) });
	});
}

std::vector<uint8_t> frame(const std::vector<uint8_t> &bytes)
{
	std::vector<uint8_t> out = { static_cast<uint8_t>(bytes.size() >> 8), static_cast<uint8_t>(bytes.size()) };
	out.insert(out.end(), bytes.begin(), bytes.end());
	return out;
}

class TcpLinkTest : public ::testing::Test
{
protected:
	void SetUp() override
	{
		auto r = openReceiverLink(io_, literal("tcp://127.0.0.1:0"), options_);
		ASSERT_TRUE(r.ok()) << r.error().message;
		receiver_ = std::move(*r);
		collect(*receiver_, got_);
	}

	/* A raw client, to write byte patterns a Link would never produce. */
	asio::ip::tcp::socket rawClient()
	{
		asio::ip::tcp::socket socket(io_);
		socket.connect({ asio::ip::address_v4::loopback(), receiver_->localPort() });
		return socket;
	}

	asio::io_context io_;
	LinkOptions options_;
	std::unique_ptr<Link> receiver_;
	std::vector<Received> got_;
};

TEST_F(TcpLinkTest, RoundTripAndReply)
{
	Address dest = literal("tcp://127.0.0.1:0");
	dest.port = receiver_->localPort();
	auto sender = openSenderLink(io_, dest);
	ASSERT_TRUE(sender.ok());
	std::vector<Received> replies;
	collect(**sender, replies);

	ASSERT_TRUE(runUntil(io_, [&] { return (*sender)->connected() && receiver_->peerCount() == 1; }));
	const std::vector<uint8_t> big(1200, 0x5a);
	(*sender)->send(bytesOf({ 1, 2, 3 }));
	(*sender)->send(big);
	(*sender)->send({});
	ASSERT_TRUE(runUntil(io_, [&] { return got_.size() == 3; }));
	EXPECT_EQ(got_[0].bytes, bytesOf({ 1, 2, 3 }));
	EXPECT_EQ(got_[1].bytes, big);
	EXPECT_TRUE(got_[2].bytes.empty());

	receiver_->send(bytesOf({ 4, 5 }), got_[0].from);
	ASSERT_TRUE(runUntil(io_, [&] { return replies.size() == 1; }));
	EXPECT_EQ(replies[0].bytes, bytesOf({ 4, 5 }));
	/* The one connection is the destination. */
	ASSERT_TRUE((*sender)->destinationPeer().has_value());
	EXPECT_EQ(replies[0].from, *(*sender)->destinationPeer());
	EXPECT_FALSE(receiver_->destinationPeer().has_value());

	const LinkCounters &s = (*sender)->counters();
	EXPECT_EQ(s.datagramsSent, 3u);
	EXPECT_EQ(s.bytesSent, 1203u);
	EXPECT_EQ(s.wireBytesSent, 1203u + 3 * kTcpFramePrefix);
	EXPECT_EQ(receiver_->counters().wireBytesReceived, 1203u + 3 * kTcpFramePrefix);
}

TEST_F(TcpLinkTest, SeveralFramesInOneWriteAndOneFrameSplit)
{
	asio::ip::tcp::socket client = rawClient();
	std::vector<uint8_t> stream;
	for (int i = 0; i < 5; ++i) {
		const auto f = frame(std::vector<uint8_t>(10 + i, static_cast<uint8_t>(i)));
		stream.insert(stream.end(), f.begin(), f.end());
	}
	asio::write(client, asio::buffer(stream));
	ASSERT_TRUE(runUntil(io_, [&] { return got_.size() == 5; }));
	for (int i = 0; i < 5; ++i)
		EXPECT_EQ(got_[i].bytes, std::vector<uint8_t>(10 + i, static_cast<uint8_t>(i)));

	/* One frame a byte at a time, the length prefix split too. */
	const auto f = frame(std::vector<uint8_t>(300, 0x77));
	for (uint8_t byte : f) {
		asio::write(client, asio::buffer(&byte, 1));
		runFor(io_, std::chrono::milliseconds(1));
	}
	ASSERT_TRUE(runUntil(io_, [&] { return got_.size() == 6; }));
	EXPECT_EQ(got_[5].bytes, std::vector<uint8_t>(300, 0x77));
	EXPECT_EQ(receiver_->counters().framingErrors, 0u);
}

TEST_F(TcpLinkTest, OversizeLengthClosesThatConnectionOnly)
{
	asio::ip::tcp::socket good = rawClient();
	asio::ip::tcp::socket bad = rawClient();
	ASSERT_TRUE(runUntil(io_, [&] { return receiver_->peerCount() == 2; }));

	const uint8_t tooLong[] = { 0x04, 0xb1, 0, 0, 0 }; /* 1201 */
	asio::write(bad, asio::buffer(tooLong));
	ASSERT_TRUE(runUntil(io_, [&] { return receiver_->counters().framingErrors == 1; }));
	ASSERT_TRUE(runUntil(io_, [&] { return receiver_->peerCount() == 1; }));
	ASSERT_TRUE(receiver_->lastError().has_value());
	EXPECT_NE(receiver_->lastError()->message.find("1201"), std::string::npos);

	/* The closed side reads EOF; the other connection still works. */
	std::error_code ec;
	uint8_t byte;
	runFor(io_, std::chrono::milliseconds(20));
	bad.read_some(asio::buffer(&byte, 1), ec);
	EXPECT_TRUE(ec);
	asio::write(good, asio::buffer(frame(bytesOf({ 1 }))));
	ASSERT_TRUE(runUntil(io_, [&] { return got_.size() == 1; }));
	EXPECT_TRUE(got_.size() == 1 && got_[0].bytes == bytesOf({ 1 }));
}

TEST_F(TcpLinkTest, ReconnectsAfterTheListenerRestarts)
{
	const uint16_t port = receiver_->localPort();
	Address dest = literal("tcp://127.0.0.1:0");
	dest.port = port;
	LinkOptions fast;
	fast.reconnectInitial = std::chrono::milliseconds(20);
	fast.reconnectMax = std::chrono::milliseconds(100);
	auto sender = openSenderLink(io_, dest, fast);
	ASSERT_TRUE(sender.ok());
	std::vector<PeerEvent> events;
	(*sender)->setPeerHandler([&](PeerId, PeerEvent e) { events.push_back(e); });
	ASSERT_TRUE(runUntil(io_, [&] { return (*sender)->connected(); }));
	(*sender)->send(bytesOf({ 1 }));
	ASSERT_TRUE(runUntil(io_, [&] { return got_.size() == 1; }));

	receiver_.reset();
	ASSERT_TRUE(runUntil(io_, [&] { return !(*sender)->connected(); }));
	/* While down, sends are counted drops, not errors or blocking. */
	(*sender)->send(bytesOf({ 2 }));
	EXPECT_EQ((*sender)->counters().sendDropped, 1u);
	runFor(io_, std::chrono::milliseconds(100)); /* a few failed attempts */

	auto again = openReceiverLink(io_, dest);
	ASSERT_TRUE(again.ok()) << again.error().message;
	std::vector<Received> after;
	collect(**again, after);
	ASSERT_TRUE(runUntil(io_, [&] { return (*sender)->connected(); }));
	(*sender)->send(bytesOf({ 3 }));
	ASSERT_TRUE(runUntil(io_, [&] { return after.size() == 1; }));
	EXPECT_EQ(after[0].bytes, bytesOf({ 3 }));
	EXPECT_EQ((*sender)->counters().reconnects, 1u);
	ASSERT_EQ(events.size(), 3u);
	EXPECT_EQ(events[1], PeerEvent::Disconnected);
}

TEST_F(TcpLinkTest, PortInUseIsAddressInUse)
{
	Address again = literal("tcp://127.0.0.1:0");
	again.port = receiver_->localPort();
	auto second = openReceiverLink(io_, again);
	ASSERT_FALSE(second.ok());
	EXPECT_EQ(second.error().code, TransportErrc::AddressInUse);
}

std::unique_ptr<Link> tcpReceiver(asio::io_context &io, const LinkOptions &options)
{
	auto r = openReceiverLink(io, literal("tcp://127.0.0.1:0"), options);
	EXPECT_TRUE(r.ok()) << r.error().message;
	return r.ok() ? std::move(*r) : nullptr;
}

asio::ip::tcp::socket connectTo(asio::io_context &io, const Link &receiver)
{
	asio::ip::tcp::socket socket(io);
	socket.connect({ asio::ip::address_v4::loopback(), receiver.localPort() });
	return socket;
}

Address destOf(const Link &receiver)
{
	Address dest = literal("tcp://127.0.0.1:0");
	dest.port = receiver.localPort();
	return dest;
}

/* True once the receiver closed its end: a read sees EOF or a reset. */
bool closedByPeer(asio::io_context &io, asio::ip::tcp::socket &socket)
{
	socket.non_blocking(true);
	return runUntil(io, [&] {
		uint8_t byte;
		std::error_code ec;
		socket.read_some(asio::buffer(&byte, 1), ec);
		return ec && ec != asio::error::would_block;
	});
}

/* The daemon's side of the bargain: a peer whose datagram was accepted is confirmed. */
void collectAndConfirm(Link &link, std::vector<Received> &out)
{
	link.setReceiveHandler([&link, &out](PeerId from, std::span<const uint8_t> bytes) {
		out.push_back({ from, std::vector<uint8_t>(bytes.begin(), bytes.end()) });
		link.confirmPeer(from);
	});
}

TEST(TcpLinkCap, IdleConnectionsCannotLockOutTheSender)
{
	/* Issue 8: 64 idle connections used to take every slot for good. */
	asio::io_context io;
	auto receiver = tcpReceiver(io, LinkOptions{});
	ASSERT_TRUE(receiver);
	std::vector<Received> got;
	collectAndConfirm(*receiver, got);
	std::vector<asio::ip::tcp::socket> idle;
	for (int i = 0; i < 80; i++)
		idle.push_back(connectTo(io, *receiver));
	ASSERT_TRUE(runUntil(io, [&] { return receiver->counters().peersAccepted == 80; }));
	EXPECT_EQ(receiver->peerCount(), 64u);
	EXPECT_EQ(receiver->counters().peersEvicted, 16u);
	EXPECT_EQ(receiver->counters().peersRejected, 0u);

	auto sender = openSenderLink(io, destOf(*receiver));
	ASSERT_TRUE(sender.ok());
	ASSERT_TRUE(runUntil(io, [&] { return (*sender)->connected(); }));
	for (int i = 0; i < 10; i++)
		(*sender)->send(bytesOf({ 1, i }));
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 10; }));
	EXPECT_EQ(got[9].bytes, bytesOf({ 1, 9 }));

	/* Confirmed, the sender keeps its slot through another 80 strangers. */
	for (int i = 0; i < 80; i++)
		idle.push_back(connectTo(io, *receiver));
	ASSERT_TRUE(runUntil(io, [&] { return receiver->counters().peersAccepted == 161; }));
	EXPECT_EQ(receiver->peerCount(), 64u);
	EXPECT_EQ(receiver->counters().peersEvicted, 97u);
	(*sender)->send(bytesOf({ 2 }));
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 11; }));
	EXPECT_EQ(got[10].from, got[0].from);
	EXPECT_TRUE((*sender)->connected());
	EXPECT_EQ((*sender)->counters().reconnects, 0u);
	/* The oldest strangers went first. */
	EXPECT_TRUE(closedByPeer(io, idle.front()));
}

TEST(TcpLinkCap, TheHostWithTheMostUnconfirmedConnectionsGivesOneUp)
{
	/* Squatters from one host (127.0.0.2) that come back at once must churn their own slots. */
	asio::io_context io;
	LinkOptions options;
	options.maxPeers = 8;
	auto receiver = tcpReceiver(io, options);
	ASSERT_TRUE(receiver);
	const auto fromHost2 = [&] {
		asio::ip::tcp::socket socket(io);
		socket.open(asio::ip::tcp::v4());
		socket.bind({ asio::ip::make_address_v4("127.0.0.2"), 0 });
		socket.connect({ asio::ip::address_v4::loopback(), receiver->localPort() });
		return socket;
	};
	std::vector<asio::ip::tcp::socket> squatters;
	for (int i = 0; i < 7; i++)
		squatters.push_back(fromHost2());
	/* Another host's connection, unconfirmed (it has said nothing yet), is the newest... */
	asio::ip::tcp::socket newcomer = connectTo(io, *receiver);
	ASSERT_TRUE(runUntil(io, [&] { return receiver->counters().peersAccepted == 8; }));
	/* ...yet 40 more squatters evict only squatters. */
	for (int i = 0; i < 40; i++)
		squatters.push_back(fromHost2());
	ASSERT_TRUE(runUntil(io, [&] { return receiver->counters().peersAccepted == 48; }));
	EXPECT_EQ(receiver->counters().peersEvicted, 40u);
	EXPECT_TRUE(closedByPeer(io, squatters.front()));
	/* The newcomer is still open: a read would block (give the loop 300 ms to close it, if it were to). */
	EXPECT_FALSE(runUntil(io, [&] {
		uint8_t byte;
		std::error_code ec;
		newcomer.non_blocking(true);
		newcomer.read_some(asio::buffer(&byte, 1), ec);
		return ec && ec != asio::error::would_block;
	}, std::chrono::milliseconds(300)));
}

TEST(TcpLinkCap, OneSenderOnlyKeepsTheConfirmedOne)
{
	asio::io_context io;
	LinkOptions one;
	one.maxPeers = 1;
	auto receiver = tcpReceiver(io, one);
	ASSERT_TRUE(receiver);
	std::vector<Received> got;
	collectAndConfirm(*receiver, got);

	/* An unconfirmed connection gives its slot up... */
	asio::ip::tcp::socket stranger = connectTo(io, *receiver);
	ASSERT_TRUE(runUntil(io, [&] { return receiver->peerCount() == 1; }));
	auto a = openSenderLink(io, destOf(*receiver));
	ASSERT_TRUE(runUntil(io, [&] { return receiver->counters().peersEvicted == 1; }));
	EXPECT_TRUE(closedByPeer(io, stranger));
	ASSERT_TRUE(runUntil(io, [&] { return (*a)->connected(); }));
	(*a)->send(bytesOf({ 1 }));
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 1; }));

	/* ...a confirmed one does not: the newcomer is refused. */
	LinkOptions slow;
	slow.reconnectInitial = std::chrono::milliseconds(1000);
	auto b = openSenderLink(io, destOf(*receiver), slow);
	ASSERT_TRUE(runUntil(io, [&] { return receiver->counters().peersRejected >= 1; }));
	EXPECT_EQ(receiver->peerCount(), 1u);
	(*a)->send(bytesOf({ 2 }));
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 2; }));
	EXPECT_EQ(got[1].from, got[0].from);
}

TEST(TcpLinkProbation, UnconfirmedIdleConnectionIsClosedConfirmedOneIsNot)
{
	asio::io_context io;
	LinkOptions o;
	o.unconfirmedTimeout = std::chrono::milliseconds(200);
	auto receiver = tcpReceiver(io, o);
	ASSERT_TRUE(receiver);
	std::vector<Received> got;
	collectAndConfirm(*receiver, got);
	std::vector<PeerEvent> events;
	receiver->setPeerHandler([&](PeerId, PeerEvent e) { events.push_back(e); });

	asio::ip::tcp::socket idle = connectTo(io, *receiver);
	asio::ip::tcp::socket talker = connectTo(io, *receiver);
	asio::write(talker, asio::buffer(frame(bytesOf({ 7 }))));
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 1; }));

	ASSERT_TRUE(runUntil(io, [&] { return receiver->counters().peersTimedOut == 1; }));
	EXPECT_TRUE(closedByPeer(io, idle));
	EXPECT_EQ(receiver->peerCount(), 1u);
	ASSERT_EQ(events.size(), 3u);
	EXPECT_EQ(events[2], PeerEvent::Disconnected);

	/* Well past the timeout, the confirmed one still delivers. */
	runFor(io, std::chrono::milliseconds(600));
	EXPECT_EQ(receiver->counters().peersTimedOut, 1u);
	asio::write(talker, asio::buffer(frame(bytesOf({ 8 }))));
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 2; }));
	EXPECT_EQ(got[1].from, got[0].from);
}

TEST(TcpLinkProbation, SlowDripIsClosedAtTheDeadline)
{
	/* A byte every 20 ms keeps the connection busy but never finishes a frame in time. */
	asio::io_context io;
	LinkOptions o;
	o.unconfirmedTimeout = std::chrono::milliseconds(300);
	auto receiver = tcpReceiver(io, o);
	ASSERT_TRUE(receiver);
	std::vector<Received> got;
	collectAndConfirm(*receiver, got);
	asio::ip::tcp::socket drip = connectTo(io, *receiver);
	const auto f = frame(std::vector<uint8_t>(300, 0x33));
	std::size_t sent = 0;
	std::error_code ec;
	const auto limit = std::chrono::steady_clock::now() + std::chrono::seconds(5);
	while (receiver->counters().peersTimedOut == 0 && std::chrono::steady_clock::now() < limit &&
	       sent < f.size()) {
		drip.write_some(asio::buffer(&f[sent], 1), ec);
		if (ec)
			break;
		sent++;
		runFor(io, std::chrono::milliseconds(20));
	}
	EXPECT_EQ(receiver->counters().peersTimedOut, 1u);
	EXPECT_LT(sent, f.size());
	EXPECT_TRUE(got.empty());
	EXPECT_EQ(receiver->peerCount(), 0u);
}

TEST(TcpLinkProbation, UnconfirmedByteBudget)
{
	asio::io_context io;
	LinkOptions o;
	o.maxUnconfirmedBytes = 1000;
	auto receiver = tcpReceiver(io, o);
	ASSERT_TRUE(receiver);
	/* Nothing these send is accepted, so nothing is confirmed. */
	std::vector<Received> got;
	collect(*receiver, got);
	asio::ip::tcp::socket chatty = connectTo(io, *receiver);
	std::vector<uint8_t> stream;
	for (int i = 0; i < 10; i++) {
		const auto f = frame(std::vector<uint8_t>(200, static_cast<uint8_t>(i)));
		stream.insert(stream.end(), f.begin(), f.end());
	}
	asio::write(chatty, asio::buffer(stream));
	ASSERT_TRUE(runUntil(io, [&] { return receiver->counters().peersOverBudget == 1; }));
	/* 4 frames of 202 bytes fit in 1000, the fifth does not. */
	EXPECT_EQ(got.size(), 4u);
	EXPECT_TRUE(closedByPeer(io, chatty));

	/* A confirmed connection has no such budget. */
	collectAndConfirm(*receiver, got);
	asio::ip::tcp::socket sender = connectTo(io, *receiver);
	asio::write(sender, asio::buffer(stream));
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 14; }));
	EXPECT_EQ(receiver->counters().peersOverBudget, 1u);
}

TEST(TcpLinkProbation, ConfirmedButSilentConnectionIsClosed)
{
	asio::io_context io;
	LinkOptions o;
	o.confirmedIdleTimeout = std::chrono::milliseconds(300);
	auto receiver = tcpReceiver(io, o);
	ASSERT_TRUE(receiver);
	std::vector<Received> got;
	collectAndConfirm(*receiver, got);
	asio::ip::tcp::socket gone = connectTo(io, *receiver);
	asio::write(gone, asio::buffer(frame(bytesOf({ 1 }))));
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 1; }));
	ASSERT_TRUE(runUntil(io, [&] { return receiver->counters().peersTimedOut == 1; }));
	EXPECT_TRUE(closedByPeer(io, gone));
	EXPECT_EQ(receiver->peerCount(), 0u);
}

TEST(TcpLinkV6, Ipv6RoundTrip)
{
	asio::io_context io;
	auto receiver = openReceiverLink(io, literal("tcp://[::1]:0"));
	if (!receiver.ok())
		GTEST_SKIP() << "no IPv6 loopback: " << receiver.error().message;
	std::vector<Received> got;
	collect(**receiver, got);
	Address dest = literal("tcp://[::1]:0");
	dest.port = (*receiver)->localPort();
	auto sender = openSenderLink(io, dest);
	ASSERT_TRUE(sender.ok());
	ASSERT_TRUE(runUntil(io, [&] { return (*sender)->connected(); }));
	(*sender)->send(bytesOf({ 6, 6 }));
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 1; }));
	EXPECT_EQ(got[0].bytes, bytesOf({ 6, 6 }));
	ASSERT_TRUE((*receiver)->peerAddress(got[0].from).has_value());
	EXPECT_EQ((*receiver)->peerAddress(got[0].from)->rfind("[::1]:", 0), 0u);
}

} /* namespace */
