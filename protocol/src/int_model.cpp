/* SPDX-License-Identifier: MIT */
/* Integers as zero flag, sign, unary bucket and mantissa, each decision with its own context. */
#include "facewire/protocol/int_model.h"

#include <algorithm>
#include <bit>

namespace facewire::protocol {

void IntModel::encodeMagnitude(RangeEncoder &enc, uint32_t m)
{
	const unsigned bucket = static_cast<unsigned>(std::bit_width(m)) - 1;
	for (unsigned i = 0; i < bucket; i++)
		enc.encodeBit(bucket_[i], 1);
	/* Sent even for the last bucket, so that a decoder can tell a corrupt prefix. */
	enc.encodeBit(bucket_[bucket], 0);

	/*
	 * Within a bucket small magnitudes are the likelier, most for the bit
	 * below the leading one; the low bits are close to uniform and go direct.
	 */
	const unsigned modelled = std::min(bucket, kIntModelledMantissaBits);
	auto &tree = mantissa_[bucket];
	unsigned node = 0;
	for (unsigned j = 0; j < modelled; j++) {
		const unsigned bit = (m >> (bucket - 1 - j)) & 1;
		enc.encodeBit(tree[node], bit);
		node = 1 + bit;
	}
	enc.encodeDirect(m, bucket - modelled);
}

Result<uint32_t, DecodeError> IntModel::decodeMagnitude(RangeDecoder &dec)
{
	unsigned bucket = 0;
	while (dec.decodeBit(bucket_[bucket]))
		if (++bucket == kIntBuckets)
			return unexpected(DecodeError::BadValue);

	const unsigned modelled = std::min(bucket, kIntModelledMantissaBits);
	auto &tree = mantissa_[bucket];
	uint32_t m = 1;
	unsigned node = 0;
	for (unsigned j = 0; j < modelled; j++) {
		const unsigned bit = dec.decodeBit(tree[node]);
		m = (m << 1) | bit;
		node = 1 + bit;
	}
	const unsigned direct = bucket - modelled;
	m = (m << direct) | dec.decodeDirect(direct);
	if (dec.exhausted())
		return unexpected(DecodeError::Truncated);
	return m;
}

bool encodeInt(RangeEncoder &enc, IntModel &model, int32_t v)
{
	if (v < -static_cast<int32_t>(kIntMaxMagnitude) || v > static_cast<int32_t>(kIntMaxMagnitude))
		return false;
	enc.encodeBit(model.zero_, v != 0);
	if (v == 0)
		return true;
	enc.encodeBit(model.sign_, v < 0);
	model.encodeMagnitude(enc, static_cast<uint32_t>(v < 0 ? -v : v));
	return true;
}

Result<int32_t, DecodeError> decodeInt(RangeDecoder &dec, IntModel &model)
{
	if (!dec.decodeBit(model.zero_)) {
		if (dec.exhausted())
			return unexpected(DecodeError::Truncated);
		return 0;
	}
	const bool negative = dec.decodeBit(model.sign_) != 0;
	auto m = model.decodeMagnitude(dec);
	if (!m)
		return unexpected(m.error());
	/* m <= kIntMaxMagnitude < 2^31: both signs fit. */
	const int32_t magnitude = static_cast<int32_t>(*m);
	return negative ? -magnitude : magnitude;
}

bool encodeUnsigned(RangeEncoder &enc, IntModel &model, uint32_t u)
{
	if (u > kIntMaxMagnitude)
		return false;
	enc.encodeBit(model.zero_, u != 0);
	if (u != 0)
		model.encodeMagnitude(enc, u);
	return true;
}

Result<uint32_t, DecodeError> decodeUnsigned(RangeDecoder &dec, IntModel &model)
{
	if (!dec.decodeBit(model.zero_)) {
		if (dec.exhausted())
			return unexpected(DecodeError::Truncated);
		return 0u;
	}
	return model.decodeMagnitude(dec);
}

} /* namespace facewire::protocol */
