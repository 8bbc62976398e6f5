/* SPDX-License-Identifier: MIT */
/* Adaptive Exp-Golomb-like binarisation of integers over the range coder. */
#pragma once

#include <array>
#include <cstdint>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/range_coder.h"
#include "facewire/protocol/result.h"

namespace facewire::protocol {

/*
 * A magnitude m >= 1 falls in bucket b = floor(log2 m), 0..20, so |v| < 2^21:
 * beyond the ~2^20 quantised coefficients and residuals need, small enough
 * that a corrupt unary prefix is caught after 21 bits.
 */
inline constexpr unsigned kIntBuckets = 21;
inline constexpr uint32_t kIntMaxMagnitude = (1u << kIntBuckets) - 1;
/* Mantissa bits below the leading one coded with a model; the rest are direct. */
inline constexpr unsigned kIntModelledMantissaBits = 2;
/* The models of those bits form a binary tree per bucket: 1 + 2 nodes. */
inline constexpr unsigned kIntMantissaNodes = (1u << kIntModelledMantissaBits) - 1;

/*
 * Initial probabilities of a 0 bit, in 1/4096 (1..4095), of every context of
 * an IntModel. Messages decode independently, so a model starts from these in
 * every message and mostly codes from them: priors measured on real streams
 * are worth more than adaptation. Both ends must use the same table.
 */
struct IntModelInit {
	uint16_t zero = kRangeProbInit;		/* 0: the value is zero */
	uint16_t sign = kRangeProbInit;		/* 0: positive */
	/* bucket[i], 0: the bucket is i; 1: it is above i. bucket[20] must always be 0. */
	std::array<uint16_t, kIntBuckets> bucket = filled();
	/* mantissa[b][0]: the first bit below the leading one; [b][1 + first]: the second. */
	std::array<std::array<uint16_t, kIntMantissaNodes>, kIntBuckets> mantissa = filledTree();

	constexpr bool operator==(const IntModelInit &) const = default;

private:
	static constexpr std::array<uint16_t, kIntBuckets> filled()
	{
		std::array<uint16_t, kIntBuckets> a{};
		a.fill(kRangeProbInit);
		return a;
	}
	static constexpr std::array<std::array<uint16_t, kIntMantissaNodes>, kIntBuckets> filledTree()
	{
		std::array<std::array<uint16_t, kIntMantissaNodes>, kIntBuckets> a{};
		for (auto &t : a)
			t.fill(kRangeProbInit);
		return a;
	}
};

/* Every probability 1/2: without a prior, 0 costs 1 bit, +-1 3, +-2 and +-3 5, like se(v). */
inline constexpr IntModelInit kIntModelFlat{};

/*
 * The contexts of one integer field, a plain value: keep one per field that
 * has its own statistics (e.g. per shape coefficient) and copy it from its
 * initial state at the start of every message.
 */
class IntModel
{
public:
	constexpr IntModel() : IntModel(kIntModelFlat) {}
	constexpr explicit IntModel(const IntModelInit &init) : zero_(init.zero), sign_(init.sign)
	{
		for (unsigned i = 0; i < kIntBuckets; i++) {
			bucket_[i] = BitModel(init.bucket[i]);
			for (unsigned j = 0; j < kIntMantissaNodes; j++)
				mantissa_[i][j] = BitModel(init.mantissa[i][j]);
		}
	}

	constexpr bool operator==(const IntModel &) const = default;

private:
	friend bool encodeInt(RangeEncoder &, IntModel &, int32_t);
	friend Result<int32_t, DecodeError> decodeInt(RangeDecoder &, IntModel &);
	friend bool encodeUnsigned(RangeEncoder &, IntModel &, uint32_t);
	friend Result<uint32_t, DecodeError> decodeUnsigned(RangeDecoder &, IntModel &);

	/* m in [1, kIntMaxMagnitude]: bucket and mantissa, shared by both signednesses. */
	void encodeMagnitude(RangeEncoder &enc, uint32_t m);
	Result<uint32_t, DecodeError> decodeMagnitude(RangeDecoder &dec);

	BitModel zero_;
	BitModel sign_;
	std::array<BitModel, kIntBuckets> bucket_{};
	std::array<std::array<BitModel, kIntMantissaNodes>, kIntBuckets> mantissa_{};
};

/*
 * v in [-kIntMaxMagnitude, kIntMaxMagnitude]: zero flag, sign, bucket in unary
 * (each position its own model), the top mantissa bits with models, the rest
 * direct (docs/range-coder.md, "Integers"). Returns false, having written
 * nothing, for a value out of range.
 */
[[nodiscard]] bool encodeInt(RangeEncoder &enc, IntModel &model, int32_t v);
/*
 * BadValue for a bucket above the last (corrupt input); Truncated once the
 * decoder is exhausted(): input past its end that no complete message implies.
 */
Result<int32_t, DecodeError> decodeInt(RangeDecoder &dec, IntModel &model);

/* The same without the sign, u in [0, kIntMaxMagnitude]; the sign model is left untouched. */
[[nodiscard]] bool encodeUnsigned(RangeEncoder &enc, IntModel &model, uint32_t u);
Result<uint32_t, DecodeError> decodeUnsigned(RangeDecoder &dec, IntModel &model);

} /* namespace facewire::protocol */
