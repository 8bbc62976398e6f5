/* SPDX-License-Identifier: MIT */
/* What the KEYFRAME v2 codec must know of a session's shape models to read or write MODEL records. */
#pragma once

#include <array>
#include <optional>

#include "facewire/protocol/model_record_coding.h"
#include "facewire/protocol/wire_format.h"

namespace facewire::protocol {

/*
 * A MODEL record's length depends on its model's mode count, and its bits
 * on the model's priors, so a record can only be read with the model in
 * hand. Indexed by tag (model id mod kModelTags): a receiver holds at most
 * the current and the previous model, so two live ids never share a tag.
 * A MODEL record whose tag is empty here makes the datagram UnknownModel.
 */
struct ModelDirectory {
	std::array<std::optional<ModelRecordPriors>, kModelTags> byTag{};

	static constexpr uint8_t tagOf(uint8_t modelId) { return modelId & (kModelTags - 1); }
	const ModelRecordPriors *find(uint8_t tag) const
	{
		return tag < kModelTags && byTag[tag] ? &*byTag[tag] : nullptr;
	}
};

} /* namespace facewire::protocol */
