/* SPDX-License-Identifier: MIT */
/* Appends big-endian fields to a byte vector, written with shifts. */
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace facewire::protocol {

class ByteWriter
{
public:
	explicit ByteWriter(std::vector<uint8_t> &out) : out_(out) {}

	void u8(uint8_t v) { out_.push_back(v); }
	void u16(uint16_t v)
	{
		out_.push_back(static_cast<uint8_t>(v >> 8));
		out_.push_back(static_cast<uint8_t>(v));
	}
	void u32(uint32_t v)
	{
		out_.push_back(static_cast<uint8_t>(v >> 24));
		out_.push_back(static_cast<uint8_t>(v >> 16));
		out_.push_back(static_cast<uint8_t>(v >> 8));
		out_.push_back(static_cast<uint8_t>(v));
	}
	void u64(uint64_t v)
	{
		u32(static_cast<uint32_t>(v >> 32));
		u32(static_cast<uint32_t>(v));
	}
	void bytes(std::span<const uint8_t> data) { out_.insert(out_.end(), data.begin(), data.end()); }

	std::size_t size() const { return out_.size(); }

private:
	std::vector<uint8_t> &out_;
};

} /* namespace facewire::protocol */
