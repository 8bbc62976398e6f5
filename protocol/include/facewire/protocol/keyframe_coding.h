/* SPDX-License-Identifier: MIT */
/* Keyframe records <-> their coded forms: intra, or predictive against a reference. */
#pragma once

#include <array>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/model_synthesis.h"
#include "facewire/protocol/result.h"

namespace facewire::protocol {

/* The record as is; the bit stream does the anchor + deltas part. */
CodedKeyframe codeIntra(const KeyframeRecord &record);

/*
 * Residuals r against ref after removing the mean translation
 * t = floor((2 * sum(d) + P) / (2 * P)) per axis, d = record - ref
 * (the mean rounded half up), chained: value i = r_i - r_{i-2} (the same
 * axis of the previous point; r_{-2} = r_{-1} = 0). Both must hold the same
 * number of coordinates. predictiveInRange() tells whether the values fit
 * the wire; absurd coordinates may not, and are then sent intra.
 *
 * With PointPrediction::Tree (70 points only; otherwise the chain is used)
 * point p's residual is taken against its parent's in kPredictionTree, the
 * root's against 0: neighbours on the face that move together, not those
 * next in the numbering (docs/protocol.md 11.17).
 */
CodedKeyframe codePredictive(const KeyframeRecord &record, const KeyframeRecord &ref,
			     PointPrediction prediction = PointPrediction::Chain);

/*
 * The codes a PREDICTIVE record against ref sends for a record with slack
 * (KeyframeRecord::low, high): in the order a decoder resolves them, each
 * coordinate takes the code in [low, high] nearest to its prediction (the
 * reference plus the mean translation of record.coords plus its parent's,
 * or the previous point's, residual), so that most values come out 0. With
 * no slack, or sizes that differ, record.coords as they are.
 */
std::vector<int32_t> chooseWithinSlack(const KeyframeRecord &record, const KeyframeRecord &ref,
				       PointPrediction prediction);

/*
 * The prediction tree of scheme 1's 70 points: each point's parent, -1 for
 * the root (point 33). Every parent comes before its children in
 * kPredictionOrder, the order a decoder adds the residuals up in.
 */
extern const std::array<int8_t, kSchemeDlib68Iris2Points> kPredictionParent;
extern const std::array<uint8_t, kSchemeDlib68Iris2Points> kPredictionOrder;

bool predictiveInRange(const CodedKeyframe &coded);

/*
 * A record with model codes as a MODEL record: ModelPredictive against ref
 * when ref has codes of the same model (same tag and count) and every
 * difference fits the integer code, else ModelIntra. The record's
 * coordinates do not travel.
 */
CodedKeyframe codeModel(const KeyframeRecord &record, const KeyframeRecord *ref);

/* Whether a MODEL record's values fit the integer code (|v| <= kIntMaxMagnitude). */
bool modelInRange(const CodedKeyframe &coded);

/*
 * The absolute record of a coded one. ref is the record the predictive form
 * names (nullptr: MissingReference); BadValue when the point count differs,
 * a tree-predicted record has other than 70 points, or a coordinate leaves
 * [kCoordMin, kCoordMax].
 */
Result<KeyframeRecord, DecodeError> resolveKeyframe(const CodedKeyframe &coded, const KeyframeRecord *ref);

/*
 * The same for a MODEL record: the codes (the reference's plus the
 * differences, for ModelPredictive), synthesised, plus the residual.
 * MissingReference as above, and when ref has no codes of this record's
 * model (a sender predicts only from those); UnknownModel without
 * synthesis or a model for the tag; BadValue for a code sum past 32 bits,
 * a wrong coordinate count or a coordinate out of range.
 */
Result<KeyframeRecord, DecodeError> resolveModelKeyframe(const CodedKeyframe &coded, const KeyframeRecord *ref,
							 const ModelSynthesis *synthesis, std::size_t pointCount);

} /* namespace facewire::protocol */
