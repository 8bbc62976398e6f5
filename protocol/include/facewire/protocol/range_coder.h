/* SPDX-License-Identifier: MIT */
/* Binary adaptive range coder in the LZMA style, with a flush trimmed to the fewest bytes. */
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "facewire/protocol/errors.h"

namespace facewire::protocol {

/*
 * docs/range-coder.md is the specification; these constants are its numbers.
 * 12-bit probabilities rather than LZMA's 11: a model that has seen a run of
 * one symbol then costs 0.011 bits per symbol instead of 0.022, and the shift
 * of 5 keeps LZMA's adaptation rate (a per-message model sees few symbols, so
 * a faster rate would mostly add noise to a good initial probability).
 */
inline constexpr unsigned kRangeProbBits = 12;
inline constexpr uint16_t kRangeProbOne = 1u << kRangeProbBits;	/* probability 1.0 */
inline constexpr unsigned kRangeMoveBits = 5;
inline constexpr uint16_t kRangeProbInit = kRangeProbOne / 2;
/* Renormalise below this, so a probability of 1/4096 still splits the range. */
inline constexpr uint32_t kRangeTop = 1u << 24;
/*
 * A decoder reads 0x00 for every byte past the end of its input. The encoder
 * drops up to this many trailing zero bytes of its flush (always at least
 * kRangeMinImpliedBytes, which a range of at least kRangeTop guarantees).
 */
inline constexpr std::size_t kRangeMaxImpliedBytes = 4;
inline constexpr std::size_t kRangeMinImpliedBytes = 3;

/*
 * The adaptive probability that the next bit of one context is 0, in units of
 * 1/4096. Every value in 1..4095 is valid and the update keeps it there; a
 * constructor argument outside is clamped into it.
 */
class BitModel
{
public:
	constexpr BitModel() = default;
	constexpr explicit BitModel(uint16_t probZero)
		: p_(probZero < 1 ? 1 : probZero >= kRangeProbOne ? kRangeProbOne - 1 : probZero)
	{
	}

	constexpr uint16_t probZero() const { return p_; }
	constexpr bool operator==(const BitModel &) const = default;

private:
	friend class RangeEncoder;
	friend class RangeDecoder;

	constexpr uint32_t bound(uint32_t range) const { return (range >> kRangeProbBits) * p_; }
	constexpr void update(unsigned bit)
	{
		if (bit)
			p_ = static_cast<uint16_t>(p_ - (p_ >> kRangeMoveBits));
		else
			p_ = static_cast<uint16_t>(p_ + ((kRangeProbOne - p_) >> kRangeMoveBits));
	}

	uint16_t p_ = kRangeProbInit;
};

/*
 * Codes one message. finish() returns its bytes and leaves the encoder ready
 * for the next message (models are the caller's: reset them too if the
 * messages must decode independently).
 */
class RangeEncoder
{
public:
	RangeEncoder() { out_.reserve(32); }

	/* bit is 0 or 1 (any non-zero value counts as 1). */
	void encodeBit(BitModel &model, unsigned bit)
	{
		const uint32_t bound = model.bound(range_);
		if (bit) {
			low_ += bound;
			range_ -= bound;
		} else {
			range_ = bound;
		}
		model.update(bit);
		normalise();
	}

	/* The low `bits` bits of value (bits <= 32), most significant first, each at p = 1/2. */
	void encodeDirect(uint32_t value, unsigned bits);

	/* The shortest bytes that decode to everything encoded (docs/range-coder.md, "Flush"). */
	std::vector<uint8_t> finish();

private:
	void normalise()
	{
		while (range_ < kRangeTop) {
			range_ <<= 8;
			shiftLow();
		}
	}
	void shiftLow();

	/* 33 bits: bit 32 is a carry not yet added to the bytes held back. */
	uint64_t low_ = 0;
	uint32_t range_ = 0xFFFFFFFF;
	/* The byte held back and, after it, pendingFF_ bytes of 0xFF: a carry may still reach them. */
	uint8_t cache_ = 0;
	uint64_t pendingFF_ = 0;
	std::vector<uint8_t> out_;
};

/*
 * Decodes what RangeEncoder wrote, given the same sequence of calls with
 * models in the same state. It never reads outside `data` (bytes past the end
 * read as 0x00) and cannot fail mid-stream; instead it keeps count of the
 * bytes it has taken in, so that a caller learns whether the input could have
 * been a complete message:
 *   - exhausted(): more bytes taken than the input plus kRangeMaxImpliedBytes.
 *     No complete message gets there, so a caller decoding in a loop can stop.
 *   - checkEnd(), after the caller's last symbol: the input must be exactly
 *     the encoder's output for what was decoded (docs/range-coder.md, "End
 *     check"). A range-coded message carries no redundancy, so a truncated one
 *     is often a valid encoding of other values; the datagram's length and CRC
 *     are what catch truncation. This check catches the rest: input left over,
 *     a tail the encoder would not have written, or reading past the end.
 */
class RangeDecoder
{
public:
	explicit RangeDecoder(std::span<const uint8_t> data);

	unsigned decodeBit(BitModel &model)
	{
		const uint32_t bound = model.bound(range_);
		unsigned bit;
		if (code_ < bound) {
			range_ = bound;
			bit = 0;
		} else {
			code_ -= bound;
			range_ -= bound;
			bit = 1;
		}
		model.update(bit);
		normalise();
		return bit;
	}

	/* bits <= 32; the inverse of encodeDirect. */
	uint32_t decodeDirect(unsigned bits);

	/* Input bytes taken in so far, those past the end (read as 0x00) included. */
	std::size_t bytesConsumed() const { return pos_; }
	bool exhausted() const { return pos_ > data_.size() + kRangeMaxImpliedBytes; }
	/*
	 * After the last symbol: nullopt when the input is byte for byte what the
	 * encoder writes for the symbols decoded. Otherwise BadValue (the input
	 * starts with FF FF FF FF, which no encoder writes, or its tail is not the
	 * encoder's flush), Truncated (fewer bytes than the encoder writes) or
	 * LengthMismatch (more).
	 */
	std::optional<DecodeError> checkEnd() const;

private:
	void normalise()
	{
		while (range_ < kRangeTop) {
			range_ <<= 8;
			code_ = (code_ << 8) | nextByte();
		}
	}
	uint32_t nextByte()
	{
		const uint8_t b = pos_ < data_.size() ? data_[pos_] : 0;
		pos_++;
		window_ = (window_ << 8) | b;
		return b;
	}

	std::span<const uint8_t> data_;
	std::size_t pos_ = 0;
	uint32_t range_ = 0xFFFFFFFF;
	/* The input minus the interval's low end, at the current scale; below range_ for any encoder's output. */
	uint32_t code_ = 0;
	/* The last four bytes taken in: with code_ it gives the interval's low end for checkEnd(). */
	uint32_t window_ = 0;
	/* The input starts with FF FF FF FF: code_ is not below range_, every symbol is meaningless. */
	bool malformed_ = false;
};

} /* namespace facewire::protocol */
