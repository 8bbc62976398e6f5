/* SPDX-License-Identifier: MIT */
/* CRC-32C known answers. */
#include <gtest/gtest.h>

#include <string_view>
#include <vector>

#include "facewire/protocol/crc32c.h"

using namespace facewire::protocol;

namespace {

std::span<const uint8_t> bytesOf(std::string_view s)
{
	return { reinterpret_cast<const uint8_t *>(s.data()), s.size() };
}

} /* namespace */

TEST(Crc32c, CheckValue)
{
	EXPECT_EQ(crc32c(bytesOf("123456789")), 0xe3069283u);
	EXPECT_EQ(crc32c(bytesOf("123456789")), kCrc32cCheck);
}

TEST(Crc32c, KnownAnswers)
{
	/* RFC 3720 B.4: 32 bytes of zeros, of 0xff, and an incrementing pattern. */
	std::vector<uint8_t> zeros(32, 0), ones(32, 0xff), inc(32);
	for (int i = 0; i < 32; i++)
		inc[i] = static_cast<uint8_t>(i);
	EXPECT_EQ(crc32c(zeros), 0x8a9136aau);
	EXPECT_EQ(crc32c(ones), 0x62a8ab43u);
	EXPECT_EQ(crc32c(inc), 0x46dd794eu);
	EXPECT_EQ(crc32c({}), 0u);
}

TEST(Crc32c, IncrementalEqualsOneShot)
{
	const std::string_view s = "facewire sends a face over a very thin link";
	for (std::size_t cut = 0; cut <= s.size(); cut++) {
		uint32_t c = crc32cUpdate(0, bytesOf(s.substr(0, cut)));
		c = crc32cUpdate(c, bytesOf(s.substr(cut)));
		EXPECT_EQ(c, crc32c(bytesOf(s))) << cut;
	}
}
