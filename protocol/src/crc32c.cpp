/* SPDX-License-Identifier: MIT */
/* Table-driven CRC-32C, one byte per step. */
#include "facewire/protocol/crc32c.h"

#include <array>

namespace facewire::protocol {

namespace {

constexpr uint32_t kPolyReflected = 0x82f63b78u;

constexpr std::array<uint32_t, 256> makeTable()
{
	std::array<uint32_t, 256> table{};
	for (uint32_t i = 0; i < 256; i++) {
		uint32_t c = i;
		for (int b = 0; b < 8; b++)
			c = (c & 1) ? (c >> 1) ^ kPolyReflected : c >> 1;
		table[i] = c;
	}
	return table;
}

constexpr std::array<uint32_t, 256> kTable = makeTable();
static_assert(kTable[128] == kPolyReflected, "reflected table: the top bit maps to the polynomial");

} /* namespace */

uint32_t crc32cUpdate(uint32_t crc, std::span<const uint8_t> data)
{
	uint32_t c = ~crc;
	for (uint8_t b : data)
		c = kTable[(c ^ b) & 0xff] ^ (c >> 8);
	return ~c;
}

uint32_t crc32c(std::span<const uint8_t> data)
{
	return crc32cUpdate(0, data);
}

} /* namespace facewire::protocol */
