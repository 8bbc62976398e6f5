/* SPDX-License-Identifier: MIT */
/* BitWriter/BitReader: bit order, codes and their extremes. */
#include <gtest/gtest.h>

#include <climits>
#include <random>
#include <vector>

#include "facewire/protocol/bit_reader.h"
#include "facewire/protocol/bit_writer.h"

using namespace facewire::protocol;

TEST(BitCoder, MsbFirstAndZeroPadding)
{
	std::vector<uint8_t> out;
	BitWriter w(out);
	w.bits(0b101, 3);
	w.bits(0x3ff, 10);
	w.finish();
	ASSERT_EQ(out.size(), 2u);
	EXPECT_EQ(out[0], 0b10111111);
	EXPECT_EQ(out[1], 0b11111000);
}

TEST(BitCoder, ExpGolombKnownCodes)
{
	/* 0 -> 1, 1 -> 010, 2 -> 011, 3 -> 00100, 6 -> 00111 */
	std::vector<uint8_t> out;
	BitWriter w(out);
	for (uint32_t v : { 0u, 1u, 2u, 3u, 6u })
		w.expGolomb(v);
	w.finish();
	/* 1 010 011 00100 00111 -> 1010 0110 0100 0011 1(000) */
	ASSERT_EQ(out.size(), 3u);
	EXPECT_EQ(out[0], 0xa6);
	EXPECT_EQ(out[1], 0x43);
	EXPECT_EQ(out[2], 0x80);
}

TEST(BitCoder, RiceKnownCodes)
{
	std::vector<uint8_t> out;
	BitWriter w(out);
	w.rice(0, 0);	/* 0 */
	w.rice(3, 0);	/* 1110 */
	w.rice(6, 2);	/* 10 10 */
	w.finish();
	ASSERT_EQ(out.size(), 2u);
	EXPECT_EQ(out[0], 0b01110101);
	EXPECT_EQ(out[1], 0b00000000);
	EXPECT_EQ(riceLength(6, 2), 4u);
	EXPECT_EQ(riceLength(uint32_t{ kRiceEscapePrefix } << 3, 3), kRiceEscapePrefix + kRiceEscapeBits);
}

TEST(BitCoder, RoundTripExtremes)
{
	const std::vector<uint32_t> unsignedValues = { 0, 1, 2, 3, 7, 8, 255, 65535, 1u << 30,
						       UINT32_MAX - 2, UINT32_MAX - 1 };
	const std::vector<int32_t> signedValues = { 0, 1, -1, 2, -2, 1000, -1000, INT32_MAX, INT32_MIN + 1 };
	/* Around the escape boundary and the largest escape value. */
	std::vector<uint32_t> riceValues = { 0, 1, 19, 20, 21, (1u << 31) - 1 };

	std::vector<uint8_t> out;
	BitWriter w(out);
	for (unsigned n = 1; n <= 32; n++)
		w.bits(n == 32 ? UINT32_MAX : (1u << n) - 1, n);
	for (uint32_t v : unsignedValues)
		w.expGolomb(v);
	for (int32_t v : signedValues)
		w.signedExpGolomb(v);
	for (unsigned k = 0; k <= kMaxRiceParam; k++)
		for (uint32_t v : riceValues) {
			w.rice(v, k);
			w.rice((uint32_t{ kRiceEscapePrefix } << k) - 1, k);	/* longest non-escaped */
			w.rice(uint32_t{ kRiceEscapePrefix } << k, k);		/* shortest escaped */
		}
	w.finish();

	BitReader r(out);
	for (unsigned n = 1; n <= 32; n++) {
		uint32_t v;
		ASSERT_TRUE(r.bits(n, v));
		EXPECT_EQ(v, n == 32 ? UINT32_MAX : (1u << n) - 1);
	}
	for (uint32_t expected : unsignedValues) {
		uint32_t v;
		ASSERT_TRUE(r.expGolomb(v));
		EXPECT_EQ(v, expected);
	}
	for (int32_t expected : signedValues) {
		int32_t v;
		ASSERT_TRUE(r.signedExpGolomb(v));
		EXPECT_EQ(v, expected);
	}
	for (unsigned k = 0; k <= kMaxRiceParam; k++)
		for (uint32_t expected : riceValues) {
			uint32_t v;
			ASSERT_TRUE(r.rice(k, v));
			EXPECT_EQ(v, expected) << "k=" << k;
			ASSERT_TRUE(r.rice(k, v));
			EXPECT_EQ(v, (uint32_t{ kRiceEscapePrefix } << k) - 1);
			ASSERT_TRUE(r.rice(k, v));
			EXPECT_EQ(v, uint32_t{ kRiceEscapePrefix } << k);
		}
	EXPECT_LT(r.remainingBits(), 8u);
}

TEST(BitCoder, RandomRoundTrip)
{
	std::mt19937 rng(7);
	std::vector<std::pair<uint32_t, unsigned>> values;
	std::vector<uint8_t> out;
	BitWriter w(out);
	for (int i = 0; i < 5000; i++) {
		const unsigned k = rng() % (kMaxRiceParam + 1);
		const uint32_t v = rng() >> (1 + rng() % 31);
		values.push_back({ v, k });
		w.rice(v, k);
	}
	w.finish();
	BitReader r(out);
	for (auto [expected, k] : values) {
		uint32_t v;
		ASSERT_TRUE(r.rice(k, v));
		ASSERT_EQ(v, expected);
	}
}

TEST(BitCoder, ReaderRunsOutWithTruncated)
{
	const std::vector<uint8_t> ones = { 0xff, 0xff };
	{
		BitReader r(ones);
		uint32_t v;
		EXPECT_FALSE(r.rice(0, v));	/* 16 ones, no terminator, no escape */
		EXPECT_EQ(r.error(), DecodeError::Truncated);
	}
	{
		BitReader r(ones);
		uint32_t v;
		EXPECT_TRUE(r.bits(16, v));
		EXPECT_FALSE(r.bits(1, v));
		EXPECT_EQ(r.error(), DecodeError::Truncated);
		EXPECT_FALSE(r.expGolomb(v));
	}
	{
		const std::vector<uint8_t> escapeOnly = { 0xff, 0xff, 0xf0 };	/* 20 ones, then too few bits */
		BitReader r(escapeOnly);
		uint32_t v;
		EXPECT_FALSE(r.rice(3, v));
		EXPECT_EQ(r.error(), DecodeError::Truncated);
	}
}

TEST(BitCoder, OverlongExpGolombIsBadValue)
{
	const std::vector<uint8_t> zeros(8, 0);
	BitReader r(zeros);
	uint32_t v;
	EXPECT_FALSE(r.expGolomb(v));
	EXPECT_EQ(r.error(), DecodeError::BadValue);
}
