/* SPDX-License-Identifier: MIT */
/* Signed <-> unsigned interleave used before every Exp-Golomb and Rice code. */
#pragma once

#include <cstdint>

namespace facewire::protocol {

/* 0, -1, 1, -2, 2 ... -> 0, 1, 2, 3, 4 ... */
constexpr uint32_t zigzag(int32_t v)
{
	return (static_cast<uint32_t>(v) << 1) ^ static_cast<uint32_t>(v >> 31);
}

constexpr int32_t unzigzag(uint32_t u)
{
	return static_cast<int32_t>(u >> 1) ^ -static_cast<int32_t>(u & 1);
}

static_assert(zigzag(0) == 0 && zigzag(-1) == 1 && zigzag(1) == 2 && zigzag(-2) == 3);
static_assert(zigzag(INT32_MIN) == UINT32_MAX && unzigzag(UINT32_MAX) == INT32_MIN);

} /* namespace facewire::protocol */
