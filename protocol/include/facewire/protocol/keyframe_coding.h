/* SPDX-License-Identifier: MIT */
/* Keyframe records <-> their coded forms: intra, or predictive against a reference. */
#pragma once

#include "facewire/protocol/errors.h"
#include "facewire/protocol/messages.h"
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
 */
CodedKeyframe codePredictive(const KeyframeRecord &record, const KeyframeRecord &ref);

bool predictiveInRange(const CodedKeyframe &coded);

/*
 * The absolute record of a coded one. ref is the record the predictive form
 * names (nullptr: MissingReference); BadValue when the point count differs or
 * a coordinate leaves [kCoordMin, kCoordMax].
 */
Result<KeyframeRecord, DecodeError> resolveKeyframe(const CodedKeyframe &coded, const KeyframeRecord *ref);

} /* namespace facewire::protocol */
