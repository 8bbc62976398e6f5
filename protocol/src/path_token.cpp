/* SPDX-License-Identifier: MIT */
/* Path tokens over libsodium's crypto_shorthash (SipHash-2-4, 64-bit output). */
#include "facewire/protocol/path_token.h"

#include <sodium.h>

namespace facewire::protocol {

static_assert(crypto_shorthash_KEYBYTES == std::tuple_size_v<TokenKey>);
static_assert(crypto_shorthash_BYTES == 8);

TokenKey randomTokenKey()
{
	TokenKey key;
	if (sodium_init() < 0)
		__builtin_trap();	/* no entropy source: nothing safe to carry on with */
	randombytes_buf(key.data(), key.size());
	return key;
}

uint64_t pathToken(const TokenKey &key, uint64_t peer, uint32_t session)
{
	uint8_t in[12];
	for (int i = 0; i < 8; i++)
		in[i] = static_cast<uint8_t>(peer >> (56 - 8 * i));
	for (int i = 0; i < 4; i++)
		in[8 + i] = static_cast<uint8_t>(session >> (24 - 8 * i));
	uint8_t out[8];
	crypto_shorthash(out, in, sizeof(in), key.data());
	uint64_t t = 0;
	for (uint8_t b : out)
		t = (t << 8) | b;
	return t != 0 ? t : 1;
}

} /* namespace facewire::protocol */
