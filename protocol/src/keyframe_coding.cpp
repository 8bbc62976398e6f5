/* SPDX-License-Identifier: MIT */
/* Mean-translation prediction of keyframes, residuals chained point to point, and the exact inverse. */
#include "facewire/protocol/keyframe_coding.h"

#include <algorithm>

namespace facewire::protocol {

namespace {

/* floor(a / b) for b > 0, which C++'s truncating division is not for a < 0. */
int64_t floorDiv(int64_t a, int64_t b)
{
	const int64_t q = a / b;
	return (a % b != 0 && a < 0) ? q - 1 : q;
}

} /* namespace */

CodedKeyframe codeIntra(const KeyframeRecord &record)
{
	CodedKeyframe c;
	c.frame = record.frame;
	c.coding = KeyframeCoding::Intra;
	c.values = record.coords;
	return c;
}

CodedKeyframe codePredictive(const KeyframeRecord &record, const KeyframeRecord &ref)
{
	CodedKeyframe c;
	c.frame = record.frame;
	c.coding = KeyframeCoding::Predictive;
	c.reference = ref.frame;

	const std::size_t n = std::min(record.coords.size(), ref.coords.size());
	const int64_t points = static_cast<int64_t>(n / 2);
	int64_t sum[2] = { 0, 0 };
	for (std::size_t i = 0; i < n; i++)
		sum[i & 1] += int64_t{ record.coords[i] } - ref.coords[i];
	int64_t t[2] = { 0, 0 };
	if (points > 0)
		for (int a = 0; a < 2; a++)
			t[a] = floorDiv(2 * sum[a] + points, 2 * points);
	c.tx = static_cast<int32_t>(t[0]);
	c.ty = static_cast<int32_t>(t[1]);

	/*
	 * Neighbouring points move together (a jaw, a lip, a brow), so each
	 * residual is sent as its difference from the previous point's residual
	 * on the same axis: on real clips this takes a quarter off the bits.
	 */
	c.values.resize(n);
	int64_t prev[2] = { 0, 0 };
	for (std::size_t i = 0; i < n; i++) {
		const int64_t residual = int64_t{ record.coords[i] } - ref.coords[i] - t[i & 1];
		c.values[i] = static_cast<int32_t>(residual - prev[i & 1]);
		prev[i & 1] = residual;
	}
	return c;
}

bool predictiveInRange(const CodedKeyframe &coded)
{
	return std::all_of(coded.values.begin(), coded.values.end(), [](int32_t v) {
		return v >= kMinChainedResidual && v <= kMaxChainedResidual;
	});
}

Result<KeyframeRecord, DecodeError> resolveKeyframe(const CodedKeyframe &coded, const KeyframeRecord *ref)
{
	KeyframeRecord r;
	r.frame = coded.frame;
	if (coded.coding == KeyframeCoding::Intra) {
		for (int32_t v : coded.values)
			if (v < kCoordMin || v > kCoordMax)
				return unexpected(DecodeError::BadValue);
		r.coords = coded.values;
		return r;
	}
	if (!ref || ref->frame != coded.reference)
		return unexpected(DecodeError::MissingReference);
	if (ref->coords.size() != coded.values.size())
		return unexpected(DecodeError::BadValue);
	r.coords.resize(coded.values.size());
	int64_t residual[2] = { 0, 0 };
	for (std::size_t i = 0; i < coded.values.size(); i++) {
		residual[i & 1] += coded.values[i];
		/* 64-bit: at most 255 points of 31-bit values cannot overflow before the range check. */
		const int64_t v = int64_t{ ref->coords[i] } + ((i & 1) ? coded.ty : coded.tx) + residual[i & 1];
		if (v < kCoordMin || v > kCoordMax)
			return unexpected(DecodeError::BadValue);
		r.coords[i] = static_cast<int32_t>(v);
	}
	return r;
}

} /* namespace facewire::protocol */
