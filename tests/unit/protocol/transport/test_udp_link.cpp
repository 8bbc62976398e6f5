/* SPDX-License-Identifier: MIT */
/* UDP links on loopback: round trip and reply, counters, oversize, port in use, IPv6, multicast. */
#include <gtest/gtest.h>

#include <asio/ip/udp.hpp>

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

/* Sender -> receiver, then the receiver replies to the source it heard. */
void roundTrip(const char *listenText, std::size_t overhead)
{
	asio::io_context io;
	auto receiver = openReceiverLink(io, literal(listenText));
	ASSERT_TRUE(receiver.ok()) << receiver.error().message;
	Address dest = literal(listenText);
	dest.port = (*receiver)->localPort();
	ASSERT_NE(dest.port, 0);
	auto sender = openSenderLink(io, dest);
	ASSERT_TRUE(sender.ok()) << sender.error().message;

	std::vector<Received> atReceiver, atSender;
	collect(**receiver, atReceiver);
	collect(**sender, atSender);

	const auto hello = bytesOf({ 1, 2, 3, 4, 5 });
	(*sender)->send(hello);
	ASSERT_TRUE(runUntil(io, [&] { return atReceiver.size() == 1; }));
	EXPECT_EQ(atReceiver[0].bytes, hello);
	EXPECT_EQ((*receiver)->peerCount(), 1u);
	ASSERT_TRUE((*receiver)->peerAddress(atReceiver[0].from).has_value());

	const auto reply = bytesOf({ 9, 8, 7 });
	(*receiver)->send(reply, atReceiver[0].from);
	/* Unset destination on a receiver: every peer, here the one sender. */
	(*receiver)->send(reply);
	ASSERT_TRUE(runUntil(io, [&] { return atSender.size() == 2; }));
	EXPECT_EQ(atSender[0].bytes, reply);
	/* The replies come from the destination itself: the sender link says so; a receiver link has none. */
	ASSERT_TRUE((*sender)->destinationPeer().has_value());
	EXPECT_EQ(atSender[0].from, *(*sender)->destinationPeer());
	EXPECT_FALSE((*receiver)->destinationPeer().has_value());

	const LinkCounters &s = (*sender)->counters();
	EXPECT_EQ(s.datagramsSent, 1u);
	EXPECT_EQ(s.bytesSent, 5u);
	EXPECT_EQ(s.wireBytesSent, 5u + overhead);
	EXPECT_EQ(s.datagramsReceived, 2u);
	EXPECT_EQ(s.wireBytesReceived, 2 * (3u + overhead));
	const LinkCounters &r = (*receiver)->counters();
	EXPECT_EQ(r.datagramsReceived, 1u);
	EXPECT_EQ(r.wireBytesReceived, 5u + overhead);
	EXPECT_EQ(r.datagramsSent, 2u);
}

TEST(UdpLink, Ipv4RoundTripAndReply)
{
	roundTrip("udp://127.0.0.1:0", kUdpIpv4Overhead);
}

TEST(UdpLink, Ipv6RoundTripAndReply)
{
	asio::io_context io;
	asio::ip::udp::socket probe(io);
	std::error_code ec;
	probe.open(asio::ip::udp::v6(), ec);
	if (!ec)
		probe.bind(asio::ip::udp::endpoint(asio::ip::address_v6::loopback(), 0), ec);
	if (ec)
		GTEST_SKIP() << "no IPv6 loopback: " << ec.message();
	roundTrip("udp://[::1]:0", kUdpIpv6Overhead);
}

TEST(UdpLink, PortInUseIsAddressInUse)
{
	asio::io_context io;
	auto first = openReceiverLink(io, literal("udp://127.0.0.1:0"));
	ASSERT_TRUE(first.ok());
	Address again = literal("udp://127.0.0.1:0");
	again.port = (*first)->localPort();
	auto second = openReceiverLink(io, again);
	ASSERT_FALSE(second.ok());
	EXPECT_EQ(second.error().code, TransportErrc::AddressInUse);
	EXPECT_EQ(second.error().system.value(), EADDRINUSE);
	EXPECT_NE(second.error().message.find(std::to_string(again.port)), std::string::npos);
}

TEST(UdpLink, PrivilegedPortIsPermissionDeniedUnlessRoot)
{
	asio::io_context io;
	auto link = openReceiverLink(io, literal("udp://127.0.0.1:1"));
	if (link.ok())
		GTEST_SKIP() << "allowed to bind port 1 (root or CAP_NET_BIND_SERVICE)";
	EXPECT_EQ(link.error().code, TransportErrc::PermissionDenied) << link.error().message;
}

TEST(UdpLink, OversizeDatagramsAreCountedAndDropped)
{
	asio::io_context io;
	auto receiver = openReceiverLink(io, literal("udp://127.0.0.1:0"));
	ASSERT_TRUE(receiver.ok());
	std::vector<Received> got;
	collect(**receiver, got);

	/* A raw socket sends what a Link would refuse to. */
	asio::ip::udp::socket raw(io, asio::ip::udp::v4());
	const asio::ip::udp::endpoint to(asio::ip::address_v4::loopback(), (*receiver)->localPort());
	std::vector<uint8_t> big(1201, 0xaa), huge(4000, 0xbb), ok(1200, 0xcc);
	raw.send_to(asio::buffer(big), to);
	raw.send_to(asio::buffer(huge), to);
	raw.send_to(asio::buffer(ok), to);
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 1; }));
	EXPECT_EQ(got[0].bytes.size(), 1200u);
	EXPECT_EQ((*receiver)->counters().oversizeDropped, 2u);

	/* And a Link does not send one. */
	Address dest = literal("udp://127.0.0.1:0");
	dest.port = (*receiver)->localPort();
	auto sender = openSenderLink(io, dest);
	ASSERT_TRUE(sender.ok());
	(*sender)->send(big);
	EXPECT_EQ((*sender)->counters().oversizeDropped, 1u);
	EXPECT_EQ((*sender)->counters().datagramsSent, 0u);
}

TEST(UdpLink, PeerCapEvictsLeastRecentlyHeard)
{
	asio::io_context io;
	LinkOptions options;
	options.maxPeers = 2;
	auto receiver = openReceiverLink(io, literal("udp://127.0.0.1:0"), options);
	ASSERT_TRUE(receiver.ok());
	std::vector<Received> got;
	collect(**receiver, got);
	std::vector<PeerId> gone;
	(*receiver)->setPeerHandler([&](PeerId peer, PeerEvent event) {
		if (event == PeerEvent::Disconnected)
			gone.push_back(peer);
	});

	Address dest = literal("udp://127.0.0.1:0");
	dest.port = (*receiver)->localPort();
	std::vector<std::unique_ptr<Link>> senders;
	for (int i = 0; i < 3; ++i) {
		auto s = openSenderLink(io, dest);
		ASSERT_TRUE(s.ok());
		senders.push_back(std::move(*s));
		senders.back()->send(bytesOf({ i }));
		ASSERT_TRUE(runUntil(io, [&] { return got.size() == std::size_t(i + 1); }));
	}
	EXPECT_EQ((*receiver)->peerCount(), 2u);
	EXPECT_EQ((*receiver)->counters().peersEvicted, 1u);
	ASSERT_EQ(gone.size(), 1u);
	EXPECT_EQ(gone[0], got[0].from);
	EXPECT_FALSE((*receiver)->peerAddress(got[0].from).has_value());
	/* Ids are not reused. */
	EXPECT_NE(got[2].from, got[0].from);
}

TEST(UdpLink, AConfirmedSourceKeepsItsIdThroughAFloodOfNewPorts)
{
	asio::io_context io;
	LinkOptions options;
	options.maxPeers = 4;
	auto receiver = openReceiverLink(io, literal("udp://127.0.0.1:0"), options);
	ASSERT_TRUE(receiver.ok());
	std::vector<Received> got;
	collect(**receiver, got);
	Address dest = literal("udp://127.0.0.1:0");
	dest.port = (*receiver)->localPort();
	auto live = openSenderLink(io, dest);
	ASSERT_TRUE(live.ok());
	(*live)->send(bytesOf({ 1 }));
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 1; }));
	const PeerId liveId = got[0].from;
	(*receiver)->confirmPeer(liveId);

	/* 20 new source ports, each heard after the live one: the table holds 4. */
	std::vector<std::unique_ptr<Link>> flood;
	for (int i = 0; i < 20; ++i) {
		auto s = openSenderLink(io, dest);
		ASSERT_TRUE(s.ok());
		flood.push_back(std::move(*s));
		flood.back()->send(bytesOf({ 2 }));
		ASSERT_TRUE(runUntil(io, [&] { return got.size() == std::size_t(i + 2); }));
	}
	EXPECT_GE((*receiver)->counters().peersEvicted, 16u);
	(*live)->send(bytesOf({ 3 }));
	ASSERT_TRUE(runUntil(io, [&] { return got.size() == 22; }));
	EXPECT_EQ(got.back().from, liveId);
	EXPECT_TRUE((*receiver)->peerAddress(liveId).has_value());
}

TEST(UdpLink, HandlerMayDestroyTheLink)
{
	asio::io_context io;
	auto receiver = openReceiverLink(io, literal("udp://127.0.0.1:0"));
	ASSERT_TRUE(receiver.ok());
	std::unique_ptr<Link> link = std::move(*receiver);
	int calls = 0;
	link->setReceiveHandler([&](PeerId, std::span<const uint8_t>) {
		calls++;
		link.reset();
	});
	Address dest = literal("udp://127.0.0.1:0");
	dest.port = link->localPort();
	auto sender = openSenderLink(io, dest);
	ASSERT_TRUE(sender.ok());
	(*sender)->send(bytesOf({ 1 }));
	(*sender)->send(bytesOf({ 2 }));
	ASSERT_TRUE(runUntil(io, [&] { return calls == 1; }));
	runFor(io, std::chrono::milliseconds(50));
	EXPECT_EQ(calls, 1);
}

TEST(UdpLink, MulticastOnLoopback)
{
	asio::io_context io;
	/* A fixed port: multicast receivers share the group's port. Pick one from the pid to dodge parallel runs. */
	const uint16_t port = static_cast<uint16_t>(41000 + ::getpid() % 2000);
	Address group = literal("udp://239.255.70.1:0");
	group.port = port;
	ASSERT_EQ(group.kind, TransportKind::UdpMulticast);

	auto first = openReceiverLink(io, group);
	if (!first.ok())
		GTEST_SKIP() << "cannot join a multicast group here: " << first.error().message;
	auto second = openReceiverLink(io, group);
	ASSERT_TRUE(second.ok()) << "second receiver on the same group: " << second.error().message;
	auto sender = openSenderLink(io, group);
	ASSERT_TRUE(sender.ok()) << sender.error().message;

	std::vector<Received> a, b, replies;
	collect(**first, a);
	collect(**second, b);
	collect(**sender, replies);
	(*sender)->send(bytesOf({ 0x42, 0x43 }));
	if (!runUntil(io, [&] { return !a.empty() && !b.empty(); }, std::chrono::milliseconds(1000))) {
		const auto error = (*sender)->lastError();
		GTEST_SKIP() << "multicast datagrams do not loop back on this machine"
			     << (error ? ": " + error->message : std::string());
	}
	EXPECT_EQ(a[0].bytes, bytesOf({ 0x42, 0x43 }));
	EXPECT_EQ(b[0].bytes, bytesOf({ 0x42, 0x43 }));

	/* Replies are unicast, straight back to the sender's socket. */
	(*first)->send(bytesOf({ 7 }), a[0].from);
	ASSERT_TRUE(runUntil(io, [&] { return !replies.empty(); }));
	EXPECT_EQ(replies[0].bytes, bytesOf({ 7 }));
	/* A group is never a source: no member's reply is "the destination". */
	EXPECT_FALSE((*sender)->destinationPeer().has_value());
}

} /* namespace */
