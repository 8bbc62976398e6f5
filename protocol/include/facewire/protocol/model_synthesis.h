/* SPDX-License-Identifier: MIT */
/* The shape model behind an interface: what a MODEL record's codes stand for, in coordinates. */
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/result.h"
#include "facewire/protocol/shape_model_object.h"

namespace facewire::protocol {

/*
 * protocol/ carries a MODEL record's numbers; turning them into points is
 * the shape model's work (common/shape_model.h), which the receiver (and the
 * sender, for its own prediction) plug in here. It must be bit-exact on
 * both ends: the next record is predicted from what this returns.
 */
class ModelSynthesis
{
public:
	virtual ~ModelSynthesis() = default;

	/*
	 * codes: a, b, tx, ty, then one per mode of the model with this tag.
	 * Returns 2 * point count coordinates in the session's steps.
	 * UnknownModel when no model has the tag, BadValue when the code count
	 * is not the model's or the shape leaves the coordinate range.
	 */
	virtual Result<std::vector<int32_t>, DecodeError> synthesise(uint8_t tag, std::span<const int32_t> codes) const = 0;
};

/*
 * What a receiver session plugs in: it hands over each model object it has
 * reassembled and checked (its CRC and layout), and the synthesis must then
 * answer for the object's tag. quantStep is the SESSION's coordinate step.
 */
class ModelStore : public ModelSynthesis
{
public:
	/*
	 * Holds the model under tag, replacing what held it. False (nothing
	 * held under tag then) when the numbers do not make a model the
	 * synthesis can use, e.g. a point count that is not the scheme's.
	 */
	virtual bool load(uint8_t tag, const ShapeModelObject &object, uint16_t quantStep) = 0;
	/* Forget every model: a new session. */
	virtual void clear() = 0;
};

} /* namespace facewire::protocol */
