/* SPDX-License-Identifier: MIT */
/* The receiver's shape models by tag: model objects from the wire made into common's fixed-point model. */
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "facewire/common/shape_model.h"
#include "facewire/protocol/model_synthesis.h"
#include "facewire/protocol/shape_model_object.h"
#include "facewire/protocol/wire_format.h"

namespace facewire::receiver {

/*
 * Converts a ShapeModelObject (protocol/'s numbers) into the
 * QuantisedShapeModel the synthesis reads. Empty when the object is not a
 * model of this scheme: a point count other than common::kFeaturePointCount,
 * K outside 1..common::kMaxShapeModes, or sizes that disagree.
 */
std::optional<common::QuantisedShapeModel> toQuantisedShapeModel(const protocol::ShapeModelObject &object);

/*
 * What the receiver session's ModelStore is: at most one model per tag
 * (the session keeps two live ids, never of one tag), each with the
 * SESSION's coordinate step it answers in. The synthesis is common's
 * integer one, so the codes it returns are bit for bit the sender's.
 */
class ShapeModelStore : public protocol::ModelStore
{
public:
	ShapeModelStore() = default;
	ShapeModelStore(const ShapeModelStore &) = delete;
	ShapeModelStore &operator=(const ShapeModelStore &) = delete;

	bool load(uint8_t tag, const protocol::ShapeModelObject &object, uint16_t quantStep) override;
	void clear() override;

	/*
	 * codes: a, b, tx, ty, c0..cK-1. UnknownModel when nothing is held under
	 * tag; BadValue for a code count other than 4 + K, or a shape whose
	 * synthesis leaves common's ranges.
	 */
	protocol::Result<std::vector<int32_t>, protocol::DecodeError> synthesise(
		uint8_t tag, std::span<const int32_t> codes) const override;

	bool holds(uint8_t tag) const { return tag < byTag_.size() && byTag_[tag].has_value(); }

private:
	struct Entry {
		common::QuantisedShapeModel model;
		uint16_t quantStep = 0;
	};

	std::array<std::optional<Entry>, protocol::kModelTags> byTag_{};
};

} /* namespace facewire::receiver */
