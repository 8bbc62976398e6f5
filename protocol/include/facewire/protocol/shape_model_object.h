/* SPDX-License-Identifier: MIT */
/* The shape model object SHAPE_MODEL carries: numbers only, bounds-checked both ways. */
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/model_record_coding.h"
#include "facewire/protocol/result.h"
#include "facewire/protocol/wire_format.h"

namespace facewire::protocol {

/*
 * A point distribution model as integers (common::QuantisedShapeModel is
 * what it stands for; docs/shape-model.md), with the priors its MODEL
 * records are coded from. The object is reassembled from SHAPE_MODEL
 * fragments and checked against the SESSION's modelSize and modelCrc
 * before it is decoded. Layout: docs/protocol.md 11.10.
 */
struct ShapeModelObject {
	uint8_t pointCount = kSchemeDlib68Iris2Points;
	/* Bits per mode value, 8..16: every mode value is a multiple of 2^(16 - modeBits). */
	uint8_t modeBits = 16;
	std::vector<int16_t> mean;			/* 2 * pointCount */
	std::vector<std::vector<int16_t>> modes;	/* K (1..kMaxRecordModes) of 2 * pointCount */
	std::vector<uint16_t> coefficientSteps;		/* K, each > 0 */
	std::vector<uint16_t> sd;			/* K */
	uint16_t poseScaleStep = 256;			/* > 0 */
	uint16_t translationStep = 1024;		/* > 0 */
	ModelRecordPriors priors;			/* coefficients: K */

	bool operator==(const ShapeModelObject &) const = default;
};

/* BadValue for anything outside the bounds above; the object is at most kMaxModelSize bytes (TooLarge). */
Result<std::vector<uint8_t>, EncodeError> encodeShapeModelObject(const ShapeModelObject &object);

/* Strict: Truncated, LengthMismatch (bytes over), BadValue (a field out of bounds), TooLarge. */
Result<ShapeModelObject, DecodeError> decodeShapeModelObject(std::span<const uint8_t> bytes);

} /* namespace facewire::protocol */
