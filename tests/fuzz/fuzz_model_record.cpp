/* SPDX-License-Identifier: MIT */
/* libFuzzer target: MODEL records decoded from arbitrary bytes under arbitrary priors, each result re-encoded. */
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "facewire/protocol/model_record_coding.h"

using namespace facewire::protocol;

/*
 * Input: byte 0: modes (mod 33), byte 1: point count (any, 0 included),
 * byte 2: records to decode (mod 8, plus 1), byte 3 onwards: kIntPriorBytes of
 * priors for every field (missing ones flat), then the range-coded records.
 */
extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	if (size < 3)
		return 0;
	const std::size_t modes = data[0] % 33, points = data[1], records = data[2] % 8 + 1;
	std::size_t pos = 3;
	auto prior = [&](IntPrior &p) {
		if (size - pos < kIntPriorBytes)
			return;
		p.zero = data[pos];
		p.sign = data[pos + 1];
		for (unsigned i = 0; i < kPriorBuckets; i++)
			p.bucket[i] = data[pos + 2 + i];
		pos += kIntPriorBytes;
	};
	ModelRecordPriors priors;
	priors.coefficients.resize(modes);
	for (auto &p : priors.pose)
		prior(p);
	for (auto &p : priors.coefficients)
		prior(p);
	prior(priors.residualCount);
	prior(priors.residualGap);
	prior(priors.residualDelta);
	if (pos < size)
		priors.residualFlag = data[pos++];

	const std::span<const uint8_t> payload(data + pos, size - pos);
	RangeDecoder dec(payload);
	ModelRecordContexts ctx(priors);
	std::vector<ModelRecordValues> got;
	for (std::size_t i = 0; i < records; i++) {
		auto r = decodeModelRecord(dec, ctx, points);
		if (!r)
			break;
		if (r->coefficients.size() != modes || r->residual.size() > points)
			__builtin_trap();
		for (std::size_t j = 0; j < r->residual.size(); j++)
			if (r->residual[j].index >= points || (j > 0 && r->residual[j].index <= r->residual[j - 1].index))
				__builtin_trap();
		got.push_back(std::move(*r));
	}
	/* Whatever decoded is codeable, and codes back to values that decode the same. */
	RangeEncoder enc;
	ModelRecordContexts ectx(priors);
	for (const auto &r : got)
		if (!encodeModelRecord(enc, ectx, r))
			__builtin_trap();
	const std::vector<uint8_t> bytes = enc.finish();
	RangeDecoder again(bytes);
	ModelRecordContexts dctx(priors);
	for (const auto &want : got) {
		auto r = decodeModelRecord(again, dctx, points);
		if (!r || *r != want)
			__builtin_trap();
	}
	if (again.checkEnd())
		__builtin_trap();
	/* Input that passes the end check is the encoder's own output for what it decoded: one encoding per message. */
	if (got.size() == records && !dec.checkEnd() &&
	    !std::equal(payload.begin(), payload.end(), bytes.begin(), bytes.end()))
		__builtin_trap();
	return 0;
}
