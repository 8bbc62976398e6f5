/* SPDX-License-Identifier: MIT */
/* A keyframe as a shape-model record: pose, coefficients and a sparse residual, in a range-coded stream. */
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/int_model.h"
#include "facewire/protocol/int_prior.h"
#include "facewire/protocol/range_coder.h"
#include "facewire/protocol/result.h"

namespace facewire::protocol {

/* Most modes a record carries (the shape model's own bound). */
inline constexpr std::size_t kMaxRecordModes = 32;

/* One point the model misses by more than the session's bound: its correction, in coordinate steps. */
struct ResidualPoint {
	uint8_t index = 0;
	int32_t dx = 0, dy = 0;

	bool operator==(const ResidualPoint &) const = default;
};

/*
 * What a MODEL record carries: numbers only (what they mean, a pose and
 * shape coefficients predicted from a reference keyframe, is the sender's and
 * the receiver's business; docs/wire-v2.md).
 */
struct ModelRecordValues {
	/* a, b, tx, ty: differences to the reference's codes (or the codes themselves, intra). */
	std::array<int32_t, 4> pose{};
	/* One per mode, the same way. */
	std::vector<int32_t> coefficients;
	/* Increasing point indices, each below the point count, no point twice. */
	std::vector<ResidualPoint> residual;

	bool operator==(const ModelRecordValues &) const = default;
};

/* The starting probabilities of every field: the sender learns them and sends them with the model. */
struct ModelRecordPriors {
	std::array<IntPrior, 4> pose{};
	std::vector<IntPrior> coefficients;
	/* 0 bit: no residual (1/256). */
	uint8_t residualFlag = 128;
	IntPrior residualCount;	/* count - 1 */
	IntPrior residualGap;	/* index - previous index - 1 (the first: the index) */
	IntPrior residualDelta;	/* dx and dy */

	bool operator==(const ModelRecordPriors &) const = default;
};

/*
 * The contexts of every field for one message: started from the priors at
 * the start of each datagram (so each decodes alone) and adapting over the
 * records in it.
 */
class ModelRecordContexts
{
public:
	explicit ModelRecordContexts(const ModelRecordPriors &priors);

	std::size_t modes() const { return coefficients_.size(); }

private:
	friend bool encodeModelRecord(RangeEncoder &, ModelRecordContexts &, const ModelRecordValues &);
	friend Result<ModelRecordValues, DecodeError> decodeModelRecord(RangeDecoder &, ModelRecordContexts &, std::size_t);

	std::array<IntModel, 4> pose_;
	std::vector<IntModel> coefficients_;
	BitModel residualFlag_;
	IntModel residualCount_, residualGap_, residualDelta_;
};

/*
 * Writes the record: the four pose values, one value per mode (there must be
 * contexts.modes() of them), the residual flag, and when set the count - 1,
 * then per point the index gap, dx, dy (docs/wire-v2.md section 3). Returns
 * false, with the encoder's state undefined for this message, when a value is
 * out of the integer code's range, the coefficient count is wrong, or the
 * residual's indices are not increasing.
 */
[[nodiscard]] bool encodeModelRecord(RangeEncoder &enc, ModelRecordContexts &contexts, const ModelRecordValues &values);

/*
 * The inverse. pointCount bounds the residual: a count above it, or an index
 * at or past it, is BadValue; a value past the integer range BadValue;
 * reading past what any complete message implies Truncated.
 */
Result<ModelRecordValues, DecodeError> decodeModelRecord(RangeDecoder &dec, ModelRecordContexts &contexts,
							 std::size_t pointCount);

} /* namespace facewire::protocol */
