/* SPDX-License-Identifier: MIT */
/* Address parsing: the valid forms (v4, v6, multicast, names) and each class of bad input. */
#include <gtest/gtest.h>

#include "facewire/protocol/transport/address.h"

using namespace facewire::protocol::transport;

namespace {

struct Valid {
	const char *text;
	TransportKind kind;
	const char *ip;
	uint16_t port;
};

TEST(Address, ValidTable)
{
	const Valid cases[] = {
		{ "udp://127.0.0.1:5000", TransportKind::Udp, "127.0.0.1", 5000 },
		{ "tcp://127.0.0.1:65535", TransportKind::Tcp, "127.0.0.1", 65535 },
		{ "udp://0.0.0.0:0", TransportKind::Udp, "0.0.0.0", 0 },
		{ "udp://[::1]:5000", TransportKind::Udp, "::1", 5000 },
		{ "tcp://[::]:7000", TransportKind::Tcp, "::", 7000 },
		{ "udp://239.1.2.3:5004", TransportKind::UdpMulticast, "239.1.2.3", 5004 },
		{ "udp://224.0.0.251:5353", TransportKind::UdpMulticast, "224.0.0.251", 5353 },
		{ "udp://239.255.255.255:1", TransportKind::UdpMulticast, "239.255.255.255", 1 },
		{ "udp://[ff02::1]:5000", TransportKind::UdpMulticast, "ff02::1", 5000 },
		{ "udp://[ff15::abcd]:5000", TransportKind::UdpMulticast, "ff15::abcd", 5000 },
		/* Just outside 224.0.0.0/4 on both sides: unicast. */
		{ "udp://223.255.255.255:5000", TransportKind::Udp, "223.255.255.255", 5000 },
		{ "udp://240.0.0.1:5000", TransportKind::Udp, "240.0.0.1", 5000 },
	};
	for (const Valid &c : cases) {
		SCOPED_TRACE(c.text);
		const auto a = parseAddress(c.text, Resolve::No);
		ASSERT_TRUE(a.ok()) << a.error().message;
		EXPECT_EQ(a->kind, c.kind);
		EXPECT_EQ(a->ip.to_string(), c.ip);
		EXPECT_EQ(a->port, c.port);
	}
}

TEST(Address, CanonicalForm)
{
	EXPECT_EQ(parseAddress("udp://[::1]:5000")->toString(), "udp://[::1]:5000");
	EXPECT_EQ(parseAddress("tcp://10.0.0.1:80")->toString(), "tcp://10.0.0.1:80");
	EXPECT_EQ(parseAddress("udp://[::1]:5000")->host, "::1");
	EXPECT_TRUE(parseAddress("udp://[::1]:5000")->isV6());
}

TEST(Address, ResolvesLocalhostPreferringIpv4)
{
	const auto a = parseAddress("udp://localhost:5000");
	ASSERT_TRUE(a.ok()) << a.error().message;
	EXPECT_TRUE(a->ip.is_loopback());
	EXPECT_TRUE(a->ip.is_v4());
	EXPECT_EQ(a->host, "localhost");
}

TEST(Address, NameWithoutResolutionIsRejected)
{
	const auto a = parseAddress("udp://localhost:5000", Resolve::No);
	ASSERT_FALSE(a.ok());
	EXPECT_EQ(a.error().code, TransportErrc::BadAddress);
}

TEST(Address, UnresolvableName)
{
	/* .invalid is reserved never to resolve (RFC 6761). */
	const auto a = parseAddress("udp://no-such-host.invalid:5000");
	ASSERT_FALSE(a.ok());
	EXPECT_EQ(a.error().code, TransportErrc::ResolveFailed);
	EXPECT_NE(a.error().message.find("no-such-host.invalid"), std::string::npos);
}

struct Invalid {
	const char *text;
	const char *why;	/* a word the message must contain */
};

TEST(Address, InvalidTable)
{
	const Invalid cases[] = {
		{ "", "expected" },
		{ "127.0.0.1:5000", "expected" },
		{ "http://127.0.0.1:5000", "scheme" },
		{ "UDP://127.0.0.1:5000", "scheme" },
		{ "udp://127.0.0.1", "missing port" },
		{ "udp://127.0.0.1:", "missing port" },
		{ "udp://:5000", "empty host" },
		{ "udp://[]:5000", "empty host" },
		{ "udp://127.0.0.1:65536", "out of range" },
		{ "udp://127.0.0.1:99999999999999999999", "out of range" },
		{ "udp://127.0.0.1:-1", "not a number" },
		{ "udp://127.0.0.1:50a", "not a number" },
		{ "udp://127.0.0.1:5000/path", "not a number" },
		{ "udp://::1:5000", "brackets" },
		{ "udp://[::1]", "missing port" },
		{ "udp://[::1:5000", "']'" },
		{ "udp://[127.0.0.1]:5000", "IPv6" },
		{ "udp://[localhost]:5000", "IPv6" },
		{ "tcp://239.1.2.3:5000", "multicast" },
		{ "tcp://[ff02::1]:5000", "multicast" },
	};
	for (const Invalid &c : cases) {
		SCOPED_TRACE(c.text);
		const auto a = parseAddress(c.text, Resolve::No);
		ASSERT_FALSE(a.ok());
		EXPECT_EQ(a.error().code, TransportErrc::BadAddress);
		EXPECT_NE(a.error().message.find(c.why), std::string::npos) << a.error().message;
	}
}

} /* namespace */
