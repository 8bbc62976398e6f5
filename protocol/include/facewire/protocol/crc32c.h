/* SPDX-License-Identifier: MIT */
/* CRC-32C (Castagnoli), the datagram trailer and the texture checksum. */
#pragma once

#include <cstdint>
#include <span>

namespace facewire::protocol {

/*
 * Reflected polynomial 0x82F63B78, init 0xFFFFFFFF, final xor 0xFFFFFFFF
 * (as in iSCSI and SCTP). Check value: crc32c("123456789") == 0xE3069283.
 */
inline constexpr uint32_t kCrc32cCheck = 0xe3069283u;

uint32_t crc32c(std::span<const uint8_t> data);

/*
 * Incremental form: start from crc = 0 and feed pieces in order; the result
 * after the last piece equals crc32c() of the concatenation.
 */
uint32_t crc32cUpdate(uint32_t crc, std::span<const uint8_t> data);

} /* namespace facewire::protocol */
