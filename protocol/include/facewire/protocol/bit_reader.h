/* SPDX-License-Identifier: MIT */
/* MSB-first bit reader, bounds-checked on every read; the inverse of BitWriter. */
#pragma once

#include <bit>
#include <cstdint>
#include <span>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/wire_format.h"
#include "facewire/protocol/zigzag.h"

namespace facewire::protocol {

/*
 * The codes built on raw bits, over any source of them (a byte buffer here,
 * the range coder's direct bits in v2): Derived provides bits(n, v) and
 * fail(e), which records why and returns false.
 */
template<typename Derived>
class BitCodeReader
{
public:
	bool bit(bool &b)
	{
		uint32_t v;
		if (!self().bits(1, v))
			return false;
		b = v != 0;
		return true;
	}

	bool expGolomb(uint32_t &v)
	{
		/* Up to 31 zeros, a one, and the 31 bits after it. */
		unsigned zeros = 0;
		for (;;) {
			uint32_t b;
			if (!self().bits(1, b))
				return false;
			if (b)
				break;
			if (++zeros > 31)
				return self().fail(DecodeError::BadValue);
		}
		uint32_t tail = 0;
		if (!self().bits(zeros, tail))
			return false;
		v = static_cast<uint32_t>(((uint64_t{ 1 } << zeros) | tail) - 1);
		return true;
	}
	bool signedExpGolomb(int32_t &v)
	{
		uint32_t u;
		if (!expGolomb(u))
			return false;
		v = unzigzag(u);
		return true;
	}

private:
	Derived &self() { return static_cast<Derived &>(*this); }
};

/*
 * A failed read returns false and records why (Truncated when the bits ran
 * out, BadValue for an over-long Exp-Golomb prefix); later reads keep failing.
 */
class BitReader : public BitCodeReader<BitReader>
{
public:
	explicit BitReader(std::span<const uint8_t> data) : data_(data) {}

	std::size_t remainingBits() const { return data_.size() * 8 - pos_; }
	DecodeError error() const { return error_; }

	bool bits(unsigned n, uint32_t &v)
	{
		if (failed_ || n > remainingBits())
			return fail(DecodeError::Truncated);
		v = static_cast<uint32_t>(peek(n));
		pos_ += n;
		return true;
	}
	bool rice(unsigned k, uint32_t &u)
	{
		if (failed_)
			return false;
		/* Count the prefix a window at a time rather than bit by bit. */
		const std::size_t avail = remainingBits();
		const unsigned window = avail < kRiceEscapePrefix + 1 ? static_cast<unsigned>(avail)
								      : kRiceEscapePrefix + 1;
		if (window == 0)
			return fail(DecodeError::Truncated);
		/* Bits past the window are zero, so at most window ones are counted. */
		const uint64_t w = peek(window) << (64 - window);
		const unsigned q = static_cast<unsigned>(std::countl_one(w));
		if (q >= kRiceEscapePrefix) {
			pos_ += kRiceEscapePrefix;
			return bits(kRiceEscapeBits, u);
		}
		if (q == window)
			return fail(DecodeError::Truncated);
		pos_ += q + 1;
		uint32_t low = 0;
		if (!bits(k, low))
			return false;
		u = (static_cast<uint32_t>(q) << k) | low;
		return true;
	}

	/* Public for BitCodeReader: records the first error, returns false. */
	bool fail(DecodeError e)
	{
		if (!failed_)
			error_ = e;
		failed_ = true;
		return false;
	}

private:
	/* The next n <= 32 bits; the caller has checked they exist. */
	uint64_t peek(unsigned n) const
	{
		if (n == 0)
			return 0;
		std::size_t byte = pos_ >> 3;
		const unsigned skip = pos_ & 7;
		const unsigned need = (skip + n + 7) / 8;
		uint64_t acc = 0;
		for (unsigned i = 0; i < need; i++)
			acc = (acc << 8) | data_[byte + i];
		acc >>= need * 8 - skip - n;
		return acc & ((uint64_t{ 1 } << n) - 1);
	}

	std::span<const uint8_t> data_;
	std::size_t pos_ = 0;
	bool failed_ = false;
	DecodeError error_ = DecodeError::Truncated;
};

} /* namespace facewire::protocol */
