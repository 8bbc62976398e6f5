/* SPDX-License-Identifier: MIT */
/* Rebuilds a SESSION's shape model object from SHAPE_MODEL fragments in any order, bounded by kMaxModelSize. */
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/result.h"
#include "facewire/protocol/texture_reassembler.h"

namespace facewire::protocol {

/* The texture's rules (texture_reassembler.h) for the model object of docs/protocol.md 11.10. */
class ModelReassembler
{
public:
	/*
	 * Starts (or keeps, if the SESSION names the same model) the object the
	 * SESSION names: modelId, modelSize, modelFragments, modelCrc, cut at its
	 * fragmentSize. BadValue for modelId 0 or fields that do not add up,
	 * TooLarge beyond kMaxModelSize. Allocated here, after those checks.
	 */
	Result<ReassemblyStatus, DecodeError> begin(const SessionParams &session);
	/* Forget the object (a SESSION without a model). */
	void reset();

	/*
	 * NoSession before begin(); Inconsistent for another model id, a count
	 * other than modelFragments, a length other than the index's, or bytes
	 * that differ from an earlier copy; BadChecksum when the last fragment
	 * completes an object whose CRC is not modelCrc (every fragment is then
	 * dropped, to be sent again).
	 */
	Result<ReassemblyStatus, DecodeError> add(const ShapeModelFragment &fragment);

	bool started() const { return started_; }
	bool complete() const { return complete_; }
	uint8_t modelId() const { return modelId_; }
	uint16_t receivedCount() const { return received_; }
	/* The object; only meaningful once complete(). */
	std::span<const uint8_t> bytes() const { return bytes_; }

private:
	std::size_t expectedLength(uint16_t index) const;

	bool started_ = false;
	bool complete_ = false;
	uint8_t modelId_ = 0;
	uint16_t size_ = 0;
	uint16_t fragments_ = 0;
	uint16_t fragmentSize_ = 0;
	uint32_t crc_ = 0;
	std::vector<uint8_t> bytes_;
	std::vector<bool> have_;
	uint16_t received_ = 0;
};

} /* namespace facewire::protocol */
