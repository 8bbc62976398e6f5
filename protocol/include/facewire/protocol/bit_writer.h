/* SPDX-License-Identifier: MIT */
/* MSB-first bit packer with the Exp-Golomb and Rice codes KEYFRAME uses. */
#pragma once

#include <cstdint>
#include <vector>

#include "facewire/protocol/wire_format.h"
#include "facewire/protocol/zigzag.h"

namespace facewire::protocol {

/* Length in bits of rice(u, k), for the encoder's choice of k. */
constexpr unsigned riceLength(uint32_t u, unsigned k)
{
	const uint32_t q = u >> k;
	return q < kRiceEscapePrefix ? q + 1 + k : kRiceEscapePrefix + kRiceEscapeBits;
}

/*
 * The codes KEYFRAME's records use, over any sink of raw bits (a byte
 * buffer here, the range coder's direct bits in v2): Derived provides
 * bits(v, n).
 */
template<typename Derived>
class BitCodeWriter
{
public:
	void bit(bool b) { self().bits(b ? 1 : 0, 1); }

	/* Unsigned Exp-Golomb order 0: n zeros, then v + 1 in n + 1 bits. v < 2^32 - 1. */
	void expGolomb(uint32_t v)
	{
		const uint64_t x = static_cast<uint64_t>(v) + 1;
		unsigned n = 0;
		while ((x >> (n + 1)) != 0)
			n++;
		self().bits(0, n);
		/* n + 1 may be 32, which bits() takes in one piece. */
		self().bits(static_cast<uint32_t>(x), n + 1);
	}
	void signedExpGolomb(int32_t v) { expGolomb(zigzag(v)); }

	/*
	 * Rice code of parameter k: q = u >> k as q one bits and a zero, then the
	 * low k bits of u. A quotient of kRiceEscapePrefix or more is sent as that
	 * many one bits and u in kRiceEscapeBits raw bits (u < 2^31).
	 */
	void rice(uint32_t u, unsigned k)
	{
		const uint32_t q = u >> k;
		if (q < kRiceEscapePrefix) {
			self().bits((uint32_t{ 1 } << (q + 1)) - 2, q + 1);
			self().bits(u, k);
		} else {
			self().bits((uint32_t{ 1 } << kRiceEscapePrefix) - 1, kRiceEscapePrefix);
			self().bits(u, kRiceEscapeBits);
		}
	}

private:
	Derived &self() { return static_cast<Derived &>(*this); }
};

/*
 * Appends to a byte vector. Bits fill each byte from its most significant
 * bit down; finish() pads the last byte with zero bits.
 */
class BitWriter : public BitCodeWriter<BitWriter>
{
public:
	explicit BitWriter(std::vector<uint8_t> &out) : out_(out) {}

	/* The low n bits of v, most significant first; n <= 32. */
	void bits(uint32_t v, unsigned n)
	{
		if (n == 0)
			return;
		acc_ = (acc_ << n) | (static_cast<uint64_t>(v) & ((uint64_t{ 1 } << n) - 1));
		count_ += n;
		while (count_ >= 8) {
			count_ -= 8;
			out_.push_back(static_cast<uint8_t>(acc_ >> count_));
		}
	}

	/* Pads with zero bits to the next byte boundary. */
	void finish()
	{
		if (count_ > 0)
			bits(0, 8 - count_);
	}

private:
	std::vector<uint8_t> &out_;
	uint64_t acc_ = 0;
	unsigned count_ = 0;
};

} /* namespace facewire::protocol */
