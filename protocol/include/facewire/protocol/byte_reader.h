/* SPDX-License-Identifier: MIT */
/* Bounds-checked big-endian reader: every field checks what remains first. */
#pragma once

#include <cstdint>
#include <span>

namespace facewire::protocol {

/*
 * Each read returns false, consumes nothing and leaves the output untouched
 * when the field does not fit in what remains; the caller maps that to
 * DecodeError::Truncated.
 */
class ByteReader
{
public:
	explicit ByteReader(std::span<const uint8_t> data) : data_(data) {}

	std::size_t remaining() const { return data_.size() - pos_; }

	bool u8(uint8_t &v)
	{
		if (remaining() < 1)
			return false;
		v = data_[pos_++];
		return true;
	}
	bool u16(uint16_t &v)
	{
		if (remaining() < 2)
			return false;
		v = static_cast<uint16_t>((data_[pos_] << 8) | data_[pos_ + 1]);
		pos_ += 2;
		return true;
	}
	bool u32(uint32_t &v)
	{
		if (remaining() < 4)
			return false;
		v = (static_cast<uint32_t>(data_[pos_]) << 24) |
		    (static_cast<uint32_t>(data_[pos_ + 1]) << 16) |
		    (static_cast<uint32_t>(data_[pos_ + 2]) << 8) |
		    static_cast<uint32_t>(data_[pos_ + 3]);
		pos_ += 4;
		return true;
	}
	bool u64(uint64_t &v)
	{
		uint32_t hi = 0, lo = 0;
		if (remaining() < 8 || !u32(hi) || !u32(lo))
			return false;
		v = (static_cast<uint64_t>(hi) << 32) | lo;
		return true;
	}
	/* A view of the next n bytes; nothing is copied or allocated. */
	bool bytes(std::size_t n, std::span<const uint8_t> &out)
	{
		if (remaining() < n)
			return false;
		out = data_.subspan(pos_, n);
		pos_ += n;
		return true;
	}
	std::span<const uint8_t> rest() const { return data_.subspan(pos_); }

private:
	std::span<const uint8_t> data_;
	std::size_t pos_ = 0;
};

} /* namespace facewire::protocol */
