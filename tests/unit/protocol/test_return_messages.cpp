/* SPDX-License-Identifier: MIT */
/* NACK, HEARTBEAT and REQUEST: round trips, golden bytes, truncated prefixes, range checks. */
#include <gtest/gtest.h>

#include <vector>

#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/datagram.h"

using namespace facewire::protocol;

namespace {

const DatagramHeader kHeader{ 0, 0x01020304, 5 };

std::vector<uint8_t> encoded(const Message &m)
{
	auto r = encodeDatagram(kHeader, m);
	EXPECT_TRUE(r.ok());
	return r ? *r : std::vector<uint8_t>{};
}

DecodeError decodeError(const std::vector<uint8_t> &d)
{
	auto r = decodeDatagram(d);
	EXPECT_FALSE(r.ok());
	return r ? DecodeError::Truncated : r.error();
}

/* Replaces the CRC so a body change is seen by the body checks. */
std::vector<uint8_t> reseal(std::vector<uint8_t> d)
{
	d.resize(d.size() - 4);
	const uint32_t crc = crc32c(d);
	for (int s = 24; s >= 0; s -= 8)
		d.push_back(static_cast<uint8_t>(crc >> s));
	return d;
}

Nack goldenNack()
{
	return Nack{ 9, { { 1, 2 }, { 7, 1 } } };
}

Heartbeat goldenHeartbeat()
{
	Heartbeat h;
	h.role = PeerRole::Receiver;
	h.state = kStateHasSession;
	h.fragmentsHeld = 6;
	h.lastFrame = 0x64;
	h.echoSequence = 0x1234;
	h.datagrams = 0x200;
	h.lost = 3;
	h.challenge = 0x0102030405060708ull;
	h.response = 0x1112131415161718ull;
	return h;
}

void expectTruncatedPrefixes(const std::vector<uint8_t> &d)
{
	for (std::size_t n = 0; n < d.size(); n++) {
		const std::vector<uint8_t> prefix(d.begin(), d.begin() + n);
		const DecodeError e = decodeError(prefix);
		EXPECT_TRUE(e == DecodeError::Truncated || e == DecodeError::BadChecksum) << n;
		/* Resealed, a shorter body must be caught by the body's own checks. */
		if (n >= kOverhead) {
			const DecodeError b = decodeError(reseal(prefix));
			EXPECT_TRUE(b == DecodeError::Truncated || b == DecodeError::BadValue) << n;
		}
	}
}

} /* namespace */

TEST(ReturnMessages, RoundTrip)
{
	for (const Message &m : { Message{ goldenNack() }, Message{ goldenHeartbeat() },
				  Message{ Request{ kRequestSession | kRequestTexture } },
				  Message{ Heartbeat{ PeerRole::Sender, 0, 0, 42, 0, 7, 0, 0, 0 } },
				  Message{ Heartbeat{ PeerRole::Sender, 0, 0, 42, 0, 7, 0, 90, 1765555200123456ull } } }) {
		auto d = decodeDatagram(encoded(m));
		ASSERT_TRUE(d.ok());
		EXPECT_EQ(d->header, kHeader);
		EXPECT_EQ(d->message, m);
	}
}

TEST(ReturnMessages, GoldenNack)
{
	const std::vector<uint8_t> body{ 0xfc, 0x15, 0x00, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05,
					 0x00, 0x09, 0x02, 0x00, 0x01, 0x00, 0x02, 0x00, 0x07, 0x00, 0x01 };
	const std::vector<uint8_t> d = encoded(Message{ goldenNack() });
	ASSERT_EQ(d.size(), body.size() + 4);
	EXPECT_EQ(std::vector<uint8_t>(d.begin(), d.end() - 4), body);
	EXPECT_EQ(d.size(), kOverhead + kNackFixedSize + 2 * kNackRangeSize);
	expectTruncatedPrefixes(d);
}

TEST(ReturnMessages, GoldenHeartbeatAndRequest)
{
	const std::vector<uint8_t> hb{ 0xfc, 0x16, 0x00, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05,
				       0x01, 0x01, 0x00, 0x06, 0x00, 0x00, 0x00, 0x64, 0x00, 0x00, 0x12, 0x34,
				       0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x00, 0x03,
				       0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
				       0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08,
				       0x11, 0x12, 0x13, 0x14, 0x15, 0x16, 0x17, 0x18 };
	std::vector<uint8_t> d = encoded(Message{ goldenHeartbeat() });
	ASSERT_EQ(d.size(), kOverhead + kHeartbeatBodySize);
	EXPECT_EQ(std::vector<uint8_t>(d.begin(), d.end() - 4), hb);
	EXPECT_EQ(crc32c(std::span(d).first(d.size() - 4)), (uint32_t{ d[d.size() - 4] } << 24) |
		  (uint32_t{ d[d.size() - 3] } << 16) | (uint32_t{ d[d.size() - 2] } << 8) | d[d.size() - 1]);
	expectTruncatedPrefixes(d);

	/* A sender's clock report: frame 90 captured at 2025-12-12 16:00:00.123456 UTC. */
	d = encoded(Message{ Heartbeat{ PeerRole::Sender, 0, 0, 42, 0, 7, 0, 90, 1765555200123456ull } });
	const std::vector<uint8_t> sr{ 0xfc, 0x16, 0x00, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05,
				       0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x2a, 0x00, 0x00, 0x00, 0x00,
				       0x00, 0x00, 0x00, 0x07, 0x00, 0x00, 0x00, 0x00,
				       0x00, 0x00, 0x00, 0x5a, 0x00, 0x06, 0x45, 0xc3, 0x5a, 0x88, 0xe2, 0x40,
				       0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
				       0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00 };
	EXPECT_EQ(std::vector<uint8_t>(d.begin(), d.end() - 4), sr);
	expectTruncatedPrefixes(d);

	d = encoded(Message{ Request{ kRequestTexture } });
	const std::vector<uint8_t> rq{ 0xfc, 0x17, 0x00, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05, 0x02, 0x00 };
	ASSERT_EQ(d.size(), kOverhead + kRequestBodySize);
	EXPECT_EQ(std::vector<uint8_t>(d.begin(), d.end() - 4), rq);
	expectTruncatedPrefixes(d);
}

TEST(ReturnMessages, NackRanges)
{
	/* Empty, zero length, adjacent, overlapping, descending, past the count. */
	for (const Nack &bad : { Nack{ 9, {} }, Nack{ 9, { { 1, 0 } } }, Nack{ 9, { { 1, 2 }, { 3, 1 } } },
				 Nack{ 9, { { 1, 3 }, { 2, 1 } } }, Nack{ 9, { { 5, 1 }, { 1, 1 } } },
				 Nack{ 9, { { 8, 2 } } }, Nack{ 0, { { 0, 1 } } } })
		EXPECT_FALSE(encodeDatagram(kHeader, Message{ bad }).ok());
	Nack many{ 200, {} };
	for (uint16_t i = 0; i < kMaxNackRanges; i++)
		many.ranges.push_back({ static_cast<uint16_t>(2 * i), 1 });
	const std::vector<uint8_t> d = encoded(Message{ many });
	EXPECT_EQ(d.size(), 146u);
	many.ranges.push_back({ 150, 1 });
	EXPECT_FALSE(encodeDatagram(kHeader, Message{ many }).ok());

	/* On the wire: a range count of 33 is TooLarge, 0 BadValue, an adjacent pair BadValue. */
	std::vector<uint8_t> w = encoded(Message{ goldenNack() });
	w[13] = 33;
	EXPECT_EQ(decodeError(reseal(w)), DecodeError::TooLarge);
	w[13] = 0;
	EXPECT_EQ(decodeError(reseal(w)), DecodeError::BadValue);
	w = encoded(Message{ goldenNack() });
	w[19] = 3; /* second range starts where the first ends */
	EXPECT_EQ(decodeError(reseal(w)), DecodeError::BadValue);
	/* A declared count beyond the bytes present: Truncated, before anything is read. */
	w = encoded(Message{ goldenNack() });
	w[13] = 3;
	EXPECT_EQ(decodeError(reseal(w)), DecodeError::Truncated);
	/* Trailing bytes. */
	w = encoded(Message{ goldenNack() });
	w.insert(w.end() - 4, 0);
	EXPECT_EQ(decodeError(reseal(w)), DecodeError::LengthMismatch);
}

TEST(ReturnMessages, FieldRanges)
{
	std::vector<uint8_t> w = encoded(Message{ goldenHeartbeat() });
	w[11] = 2; /* role */
	EXPECT_EQ(decodeError(reseal(w)), DecodeError::BadValue);
	w = encoded(Message{ goldenHeartbeat() });
	w[12] = 0x04; /* reserved state bit */
	EXPECT_EQ(decodeError(reseal(w)), DecodeError::BadValue);
	/* A sender's heartbeat carries no receiver fields. */
	EXPECT_FALSE(encodeDatagram(kHeader, Message{ Heartbeat{ PeerRole::Sender, 1, 0, 0, 0, 0, 0 } }).ok());
	/* A clock frame without a clock time, and a receiver's clock report, are refused. */
	EXPECT_FALSE(encodeDatagram(kHeader, Message{ Heartbeat{ PeerRole::Sender, 0, 0, 0, 0, 0, 0, 5, 0 } }).ok());
	w = encoded(Message{ goldenHeartbeat() });
	w[11 + 31] = 1; /* receiver clock time */
	EXPECT_EQ(decodeError(reseal(w)), DecodeError::BadValue);

	w = encoded(Message{ Request{ kRequestSession } });
	w[11] = 0;
	EXPECT_EQ(decodeError(reseal(w)), DecodeError::BadValue);
	w[11] = 0x08;
	EXPECT_EQ(decodeError(reseal(w)), DecodeError::BadValue);
	w[11] = kRequestIntra;
	w[12] = 1; /* reserved */
	EXPECT_EQ(decodeError(reseal(w)), DecodeError::BadValue);
	EXPECT_FALSE(encodeDatagram(kHeader, Message{ Request{ 0 } }).ok());
}
