/* SPDX-License-Identifier: MIT */
/* Receiver-side keyframe state: resolves predictive records from a bounded history. */
#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/model_synthesis.h"
#include "facewire/protocol/result.h"

namespace facewire::protocol {

struct KeyframeDecoderStats {
	uint64_t decoded = 0;		/* records added to the history */
	uint64_t duplicates = 0;	/* records already held (redundancy, replays) */
	uint64_t missingReference = 0;	/* predictive records whose reference was unknown */
};

class KeyframeDecoder
{
public:
	/* history: how many decoded records are kept to serve as references. */
	explicit KeyframeDecoder(uint8_t pointCount = kSchemeDlib68Iris2Points, std::size_t history = 16);

	/*
	 * Resolves the records of one message oldest first, so a redundant older
	 * record can serve as the reference of a newer one in the same message.
	 * Returns the records not seen before, oldest first. Fails with
	 * MissingReference when nothing new resolved because a reference was
	 * unknown, BadValue when the point count is not this decoder's.
	 * MODEL records resolve through synthesis (UnknownModel without it, or
	 * for a model it lacks); the records returned carry their codes.
	 */
	Result<std::vector<KeyframeRecord>, DecodeError> decode(const KeyframeMessage &message,
								const ModelSynthesis *synthesis = nullptr);

	/* The held record of this frame, or nullptr. Valid until the next decode(). */
	const KeyframeRecord *find(uint32_t frame) const;
	/* The newest frame held; false when nothing is. */
	bool newestFrame(uint32_t &frame) const;

	const KeyframeDecoderStats &stats() const { return stats_; }
	void reset();

private:
	void insert(KeyframeRecord record);

	uint8_t pointCount_;
	std::size_t history_;
	std::deque<KeyframeRecord> held_;	/* sorted by frame, oldest first */
	KeyframeDecoderStats stats_;
};

} /* namespace facewire::protocol */
