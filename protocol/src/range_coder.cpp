/* SPDX-License-Identifier: MIT */
/* The range coder's byte output, its trimmed flush, and the decoder's end check. */
#include "facewire/protocol/range_coder.h"

namespace facewire::protocol {

namespace {

/*
 * What the flush adds to the interval's low end: the value in [low, low + range)
 * with the most trailing zero bits, tried from 32 down. Only the low 32 bits of
 * low matter, so the decoder can recompute it from what it read. A range of at
 * least 2^24 always holds a multiple of 2^24, so the loop ends by k = 24.
 */
uint32_t flushOffset(uint32_t low, uint32_t range)
{
	for (unsigned k = 32; k > 24; k--) {
		const uint32_t mask = k == 32 ? 0xFFFFFFFFu : (1u << k) - 1;
		const uint32_t up = (0u - low) & mask;
		if (up < range)
			return up;
	}
	return (0u - low) & ((1u << 24) - 1);
}

/* How many trailing bytes the encoder drops after that offset: 4 when the low 32 bits are all zero. */
std::size_t impliedBytes(uint32_t flushedLow)
{
	return flushedLow == 0 ? kRangeMaxImpliedBytes : kRangeMinImpliedBytes;
}

} /* namespace */

void RangeEncoder::encodeDirect(uint32_t value, unsigned bits)
{
	if (bits > 32)
		bits = 32;
	/* Half the range each, not LZMA's range >>= 1: no sliver is lost, so every code stays below range. */
	for (unsigned i = bits; i-- > 0;) {
		const uint32_t bound = range_ >> 1;
		if ((value >> i) & 1) {
			low_ += bound;
			range_ -= bound;
		} else {
			range_ = bound;
		}
		normalise();
	}
}

void RangeEncoder::shiftLow()
{
	/*
	 * The top byte of low can go out once no carry can change it: it is not
	 * 0xFF, or the carry has just arrived. A 0xFF waits, as do all before it.
	 */
	if (static_cast<uint32_t>(low_) < 0xFF000000u || (low_ >> 32) != 0) {
		const uint8_t carry = static_cast<uint8_t>(low_ >> 32);
		out_.push_back(static_cast<uint8_t>(cache_ + carry));
		for (; pendingFF_ > 0; pendingFF_--)
			out_.push_back(static_cast<uint8_t>(0xFF + carry));
		cache_ = static_cast<uint8_t>(low_ >> 24);
	} else {
		pendingFF_++;
	}
	low_ = (low_ & 0x00FFFFFFu) << 8;
}

std::vector<uint8_t> RangeEncoder::finish()
{
	const uint32_t up = flushOffset(static_cast<uint32_t>(low_), range_);
	const std::size_t drop = impliedBytes(static_cast<uint32_t>(low_) + up);
	low_ += up;
	/* Four shifts take the low bytes into cache_, the fifth writes them out. */
	for (int i = 0; i < 5; i++)
		shiftLow();

	/*
	 * The first byte is the initial cache_, 0: the interval starts inside
	 * [0, 2^32 - 1), so no carry ever reaches it. The decoder starts one byte
	 * later instead. The last `drop` bytes are zero (the flush chose them so)
	 * and the decoder reads zeros past the end.
	 */
	std::vector<uint8_t> bytes(out_.begin() + 1, out_.end() - static_cast<std::ptrdiff_t>(drop));

	low_ = 0;
	range_ = 0xFFFFFFFF;
	cache_ = 0;
	pendingFF_ = 0;
	out_.clear();
	return bytes;
}

RangeDecoder::RangeDecoder(std::span<const uint8_t> data) : data_(data)
{
	for (int i = 0; i < 4; i++)
		code_ = (code_ << 8) | nextByte();
	malformed_ = code_ >= range_;
}

uint32_t RangeDecoder::decodeDirect(unsigned bits)
{
	if (bits > 32)
		bits = 32;
	uint32_t value = 0;
	for (unsigned i = 0; i < bits; i++) {
		const uint32_t bound = range_ >> 1;
		unsigned bit = 0;
		if (code_ < bound) {
			range_ = bound;
		} else {
			code_ -= bound;
			range_ -= bound;
			bit = 1;
		}
		value = (value << 1) | bit;
		normalise();
	}
	return value;
}

std::optional<DecodeError> RangeDecoder::checkEnd() const
{
	if (malformed_)
		return DecodeError::BadValue;
	if (pos_ < data_.size() + kRangeMinImpliedBytes)
		return DecodeError::LengthMismatch;
	if (pos_ > data_.size() + kRangeMaxImpliedBytes)
		return DecodeError::Truncated;
	/* code_ is the input minus the interval's low end; the encoder's flush put the input at low + up. */
	const uint32_t low = window_ - code_;
	const uint32_t up = flushOffset(low, range_);
	if (code_ != up)
		return DecodeError::BadValue;
	const std::size_t implied = pos_ - data_.size();
	const std::size_t expected = impliedBytes(low + up);
	if (implied < expected)
		return DecodeError::LengthMismatch;
	if (implied > expected)
		return DecodeError::Truncated;
	return std::nullopt;
}

} /* namespace facewire::protocol */
