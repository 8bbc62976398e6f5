/* SPDX-License-Identifier: MIT */
/* Unpredictable, address-bound values for path validation: a keyed hash (SipHash-2-4). */
#pragma once

#include <array>
#include <cstdint>

namespace facewire::protocol {

/* Random per run, never sent: whoever lacks it cannot predict a token. */
using TokenKey = std::array<uint8_t, 16>;

/* A CSPRNG key (libsodium's randombytes). */
TokenKey randomTokenKey();

/*
 * The token for `peer` (a link's id for one source address) in session
 * `session`: a DTLS cookie / QUIC Retry token in 8 bytes. Stateless: the
 * same inputs give the same token, so a sender keeps nothing per unproven
 * address. Never 0, since 0 on the wire means "no challenge".
 */
uint64_t pathToken(const TokenKey &key, uint64_t peer, uint32_t session);

} /* namespace facewire::protocol */
