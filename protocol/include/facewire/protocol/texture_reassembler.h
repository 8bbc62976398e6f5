/* SPDX-License-Identifier: MIT */
/* Rebuilds the base texture from fragments in any order, bounded by a maximum size. */
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/result.h"

namespace facewire::protocol {

enum class ReassemblyStatus : uint8_t {
	Incomplete,	/* accepted, more to come */
	Duplicate,	/* already held (same bytes); nothing changed */
	Complete,	/* every fragment is in and the CRC matched */
};

class TextureReassembler
{
public:
	explicit TextureReassembler(uint32_t maxTextureSize = kDefaultMaxTextureSize);

	/*
	 * Starts (or keeps, if identical to the current one) a texture described
	 * by a SESSION. TooLarge beyond the maximum, BadValue for texture fields
	 * that do not add up. Memory is allocated here, after those checks.
	 */
	Result<ReassemblyStatus, DecodeError> begin(const SessionParams &session);

	/*
	 * NoSession before begin(); Inconsistent when index, count or length do
	 * not match the SESSION, or the bytes differ from an earlier copy of the
	 * same fragment; BadChecksum when the last fragment completes a texture
	 * whose CRC is wrong (all fragments are then dropped, to be sent again).
	 */
	Result<ReassemblyStatus, DecodeError> add(const TextureFragment &fragment);

	bool complete() const { return complete_; }
	uint16_t receivedCount() const { return received_; }
	/* The texture; only meaningful once complete(). */
	std::span<const uint8_t> bytes() const { return bytes_; }

private:
	std::size_t expectedLength(uint16_t index) const;

	uint32_t maxTextureSize_;
	bool started_ = false;
	bool complete_ = false;
	SessionParams session_;
	std::vector<uint8_t> bytes_;
	std::vector<bool> have_;
	uint16_t received_ = 0;
};

} /* namespace facewire::protocol */
