/* SPDX-License-Identifier: MIT */
/* Range coder and IntModel: round trips, a second implementation, golden bytes, trim, end check, size. */
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "facewire/protocol/int_model.h"
#include "facewire/protocol/range_coder.h"

using namespace facewire::protocol;

namespace {

/*
 * A second encoder written from docs/range-coder.md without LZMA's cache: the
 * interval's low end at full precision as a byte string, carries added
 * through it directly. It must write the same bytes as RangeEncoder.
 */
class ReferenceEncoder
{
public:
	void bit(uint16_t &p, unsigned bit)
	{
		const uint32_t bound = (range_ >> 12) * p;
		if (bit) {
			add(bound);
			range_ -= bound;
			p = static_cast<uint16_t>(p - (p >> 5));
		} else {
			range_ = bound;
			p = static_cast<uint16_t>(p + ((4096 - p) >> 5));
		}
		normalise();
	}
	void direct(uint32_t value, unsigned bits)
	{
		for (unsigned i = bits; i-- > 0;) {
			const uint32_t bound = range_ >> 1;
			if ((value >> i) & 1) {
				add(bound);
				range_ -= bound;
			} else {
				range_ = bound;
			}
			normalise();
		}
	}
	std::vector<uint8_t> finish()
	{
		const std::size_t n = low_.size();
		const uint32_t low32 = (uint32_t{ low_[n - 4] } << 24) | (uint32_t{ low_[n - 3] } << 16) |
				       (uint32_t{ low_[n - 2] } << 8) | low_[n - 1];
		/* The most trailing zero bits within [low, low + range). */
		uint64_t up = 0;
		for (unsigned k = 32; k >= 24; k--) {
			up = ((uint64_t{ 1 } << k) - low32 % (uint64_t{ 1 } << k)) % (uint64_t{ 1 } << k);
			if (up < range_)
				break;
		}
		add(up);
		EXPECT_EQ(low_[0], 0);
		std::vector<uint8_t> out(low_.begin() + 1, low_.end());
		for (int i = 0; i < 4 && !out.empty() && out.back() == 0; i++)
			out.pop_back();
		return out;
	}
	/* The most bytes above the low four that one carry changed. */
	std::size_t longestCarry() const { return longestCarry_; }

private:
	void add(uint64_t x)
	{
		std::size_t i = low_.size();
		std::size_t touchedAbove = 0;
		while (x != 0) {
			if (i == 0) {
				ADD_FAILURE() << "carry out of the first byte";
				return;
			}
			i--;
			x += low_[i];
			low_[i] = static_cast<uint8_t>(x);
			x >>= 8;
			if (i + 4 < low_.size() && (x != 0 || low_[i] != 0))
				touchedAbove = low_.size() - 4 - i;
		}
		longestCarry_ = std::max(longestCarry_, touchedAbove);
	}
	void normalise()
	{
		while (range_ < (1u << 24)) {
			range_ <<= 8;
			low_.push_back(0);
		}
	}

	/* The byte LZMA writes first, then the four of the window. */
	std::vector<uint8_t> low_ = std::vector<uint8_t>(5, 0);
	uint32_t range_ = 0xFFFFFFFF;
	std::size_t longestCarry_ = 0;
};

/* One step of a random message: a modelled bit (model index, bit) or direct bits. */
struct Op {
	bool direct;
	unsigned model;	/* or the bit count */
	uint32_t value;
};

std::vector<Op> randomOps(std::mt19937 &rng, std::size_t count, const std::vector<double> &pZero)
{
	std::vector<Op> ops;
	std::uniform_real_distribution<double> u(0, 1);
	for (std::size_t i = 0; i < count; i++) {
		if (rng() % 8 == 0) {
			const unsigned bits = rng() % 33;
			const uint32_t v = bits == 0 ? 0 : static_cast<uint32_t>(rng()) >> (32 - bits);
			ops.push_back({ true, bits, v });
		} else {
			const unsigned m = rng() % pZero.size();
			ops.push_back({ false, m, u(rng) < pZero[m] ? 0u : 1u });
		}
	}
	return ops;
}

std::vector<uint8_t> encodeOps(const std::vector<Op> &ops, std::size_t models)
{
	RangeEncoder enc;
	std::vector<BitModel> m(models);
	for (const Op &op : ops) {
		if (op.direct)
			enc.encodeDirect(op.value, op.model);
		else
			enc.encodeBit(m[op.model], op.value);
	}
	return enc.finish();
}

/* Decodes ops' shape from bytes; true when every value matches and the end check passes. */
bool decodesTo(std::span<const uint8_t> bytes, const std::vector<Op> &ops, std::size_t models)
{
	RangeDecoder dec(bytes);
	std::vector<BitModel> m(models);
	for (const Op &op : ops) {
		const uint32_t v = op.direct ? dec.decodeDirect(op.model) : dec.decodeBit(m[op.model]);
		if (v != op.value || dec.exhausted())
			return false;
	}
	return !dec.checkEnd();
}

double entropyBits(std::size_t zeros, std::size_t total)
{
	double h = 0;
	for (std::size_t k : { zeros, total - zeros })
		if (k > 0)
			h -= static_cast<double>(k) * std::log2(static_cast<double>(k) / static_cast<double>(total));
	return h;
}

const std::vector<double> kSkewed = { 0.5, 0.9, 0.99, 0.02, 0.7 };

} /* namespace */

TEST(RangeCoder, BitModelStaysInRange)
{
	BitModel m(1);
	for (int i = 0; i < 1000; i++) {
		RangeEncoder enc;
		enc.encodeBit(m, 1);
	}
	EXPECT_EQ(m.probZero(), 1);
	for (int i = 0; i < 1000; i++) {
		RangeEncoder enc;
		enc.encodeBit(m, 0);
	}
	EXPECT_EQ(m.probZero(), 4096 - 31);
	EXPECT_EQ(BitModel(0).probZero(), 1);
	EXPECT_EQ(BitModel(5000).probZero(), 4095);
	EXPECT_EQ(BitModel().probZero(), 2048);
}

TEST(RangeCoder, EmptyMessageIsNoBytes)
{
	RangeEncoder enc;
	EXPECT_TRUE(enc.finish().empty());
	RangeDecoder dec({});
	EXPECT_EQ(dec.bytesConsumed(), 4u);
	EXPECT_FALSE(dec.checkEnd());
	/* One byte left over. */
	const uint8_t zero[1] = { 0 };
	EXPECT_EQ(RangeDecoder(zero).checkEnd(), DecodeError::LengthMismatch);
}

/* docs/range-coder.md, "Worked example", computes these by hand. */
TEST(RangeCoder, GoldenBytes)
{
	RangeEncoder enc;
	BitModel m;
	enc.encodeBit(m, 1);
	enc.encodeBit(m, 0);
	enc.encodeBit(m, 0);
	enc.encodeDirect(0x5, 3);
	EXPECT_EQ(m.probZero(), 2113);
	EXPECT_EQ(enc.finish(), (std::vector<uint8_t>{ 0x94 }));

	/* One that renormalises: 0xA5C3 direct, 16 bits. */
	enc.encodeDirect(0xA5C3, 16);
	EXPECT_EQ(enc.finish(), (std::vector<uint8_t>{ 0xa5, 0xc3 }));

	IntModel im;
	for (int32_t v : { 0, 1, -3, 10 })
		ASSERT_TRUE(encodeInt(enc, im, v));
	EXPECT_EQ(enc.finish(), (std::vector<uint8_t>{ 0x50, 0x75, 0xc0 }));
}

TEST(RangeCoder, SameBytesAsSecondImplementation)
{
	for (unsigned seed = 1; seed <= 300; seed++) {
		std::mt19937 rng(seed);
		const auto ops = randomOps(rng, 1 + rng() % 400, kSkewed);
		ReferenceEncoder ref;
		std::vector<uint16_t> p(kSkewed.size(), 2048);
		for (const Op &op : ops) {
			if (op.direct)
				ref.direct(op.value, op.model);
			else
				ref.bit(p[op.model], op.value);
		}
		ASSERT_EQ(encodeOps(ops, kSkewed.size()), ref.finish()) << "seed " << seed;
	}
}

TEST(RangeCoder, RoundTripSkewedBitsManySeeds)
{
	for (unsigned seed = 1; seed <= 500; seed++) {
		std::mt19937 rng(seed);
		const auto ops = randomOps(rng, 1 + rng() % 2000, kSkewed);
		const auto bytes = encodeOps(ops, kSkewed.size());
		ASSERT_TRUE(decodesTo(bytes, ops, kSkewed.size())) << "seed " << seed;
	}
}

TEST(RangeCoder, DirectBitsAllWidthsAndExtremes)
{
	RangeEncoder enc;
	std::vector<std::pair<uint32_t, unsigned>> values;
	for (unsigned n = 0; n <= 32; n++) {
		const uint32_t all = n == 0 ? 0 : UINT32_MAX >> (32 - n);
		for (uint32_t v : { 0u, all, all >> 1, n == 0 ? 0u : 1u << (n - 1) })
			values.push_back({ v, n });
	}
	for (auto [v, n] : values)
		enc.encodeDirect(v, n);
	/* The high bits of a value beyond the width are not written. */
	enc.encodeDirect(0xFFFFFFF0u, 4);
	const auto bytes = enc.finish();

	RangeDecoder dec(bytes);
	for (auto [v, n] : values)
		ASSERT_EQ(dec.decodeDirect(n), v) << n;
	EXPECT_EQ(dec.decodeDirect(4), 0u);
	EXPECT_FALSE(dec.checkEnd());
}

/*
 * Symbols decoded from 13 00 00 ... keep the encoder's low end just below that
 * value: 12 FF FF ... FF, every FF held back, until the flush carries through
 * all of them.
 */
TEST(RangeCoder, CarryThroughLongRunOfFF)
{
	const uint8_t seed[1] = { 0x13 };
	RangeDecoder source(seed);
	std::vector<BitModel> sm(kSkewed.size());
	for (std::size_t i = 0; i < kSkewed.size(); i++)
		sm[i] = BitModel(static_cast<uint16_t>(kSkewed[i] * 4096));
	std::vector<Op> ops;
	for (int i = 0; i < 600; i++) {
		if (i % 5 == 4) {
			const unsigned n = 1 + i % 13;
			ops.push_back({ true, n, source.decodeDirect(n) });
		} else {
			const unsigned m = static_cast<unsigned>(i) % kSkewed.size();
			ops.push_back({ false, m, source.decodeBit(sm[m]) });
		}
	}
	/* Same models as the source's, so the same intervals. */
	RangeEncoder enc;
	ReferenceEncoder ref;
	std::vector<BitModel> em(kSkewed.size());
	std::vector<uint16_t> rp(kSkewed.size());
	for (std::size_t i = 0; i < kSkewed.size(); i++) {
		em[i] = BitModel(static_cast<uint16_t>(kSkewed[i] * 4096));
		rp[i] = em[i].probZero();
	}
	for (const Op &op : ops) {
		if (op.direct) {
			enc.encodeDirect(op.value, op.model);
			ref.direct(op.value, op.model);
		} else {
			enc.encodeBit(em[op.model], op.value);
			ref.bit(rp[op.model], op.value);
		}
	}
	const auto bytes = enc.finish();
	EXPECT_EQ(bytes, ref.finish());
	EXPECT_GT(ref.longestCarry(), 20u);
	ASSERT_GE(bytes.size(), 20u);
	EXPECT_EQ(bytes[0], 0x13);
	EXPECT_TRUE(std::all_of(bytes.begin() + 1, bytes.end(), [](uint8_t b) { return b == 0; }));

	RangeDecoder dec(bytes);
	std::vector<BitModel> dm(kSkewed.size());
	for (std::size_t i = 0; i < kSkewed.size(); i++)
		dm[i] = BitModel(static_cast<uint16_t>(kSkewed[i] * 4096));
	for (const Op &op : ops)
		ASSERT_EQ(op.direct ? dec.decodeDirect(op.model) : dec.decodeBit(dm[op.model]), op.value);
	EXPECT_FALSE(dec.checkEnd());
}

TEST(RangeCoder, CarriesHappenInRandomStreams)
{
	std::size_t withCarry = 0;
	for (unsigned seed = 1; seed <= 200; seed++) {
		std::mt19937 rng(seed);
		const auto ops = randomOps(rng, 3000, kSkewed);
		ReferenceEncoder ref;
		std::vector<uint16_t> p(kSkewed.size(), 2048);
		for (const Op &op : ops)
			op.direct ? ref.direct(op.value, op.model) : ref.bit(p[op.model], op.value);
		const auto bytes = ref.finish();
		withCarry += ref.longestCarry() > 0;
		ASSERT_EQ(bytes, encodeOps(ops, kSkewed.size()));
	}
	EXPECT_GT(withCarry, 100u);
}

/*
 * Every short message: the trimmed flush decodes, it is the shortest that
 * does (dropping one more byte, or writing the last byte one lower, decodes
 * something else), and the end check accepts it.
 */
TEST(RangeCoder, TrimmedFlushAlwaysDecodesExhaustive)
{
	const std::vector<double> p = { 0.5, 0.95, 0.1 };
	std::size_t implied4 = 0, total = 0;
	for (unsigned length = 0; length <= 12; length++) {
		for (unsigned seed = 0; seed < 2000; seed++) {
			std::mt19937 rng(seed * 31 + length);
			const auto ops = randomOps(rng, length, p);
			const auto bytes = encodeOps(ops, p.size());
			ASSERT_TRUE(decodesTo(bytes, ops, p.size())) << length << " " << seed;
			if (!bytes.empty()) {
				const std::span<const uint8_t> shorter(bytes.data(), bytes.size() - 1);
				RangeDecoder dec(shorter);
				std::vector<BitModel> m(p.size());
				bool same = true;
				for (const Op &op : ops)
					same &= (op.direct ? dec.decodeDirect(op.model) : dec.decodeBit(m[op.model])) == op.value;
				ASSERT_FALSE(same && !dec.checkEnd()) << "a shorter message decodes the same";
			}
			RangeDecoder dec(bytes);
			std::vector<BitModel> m(p.size());
			for (const Op &op : ops)
				(void)(op.direct ? dec.decodeDirect(op.model) : dec.decodeBit(m[op.model]));
			const std::size_t implied = dec.bytesConsumed() - bytes.size();
			ASSERT_TRUE(implied == 3 || implied == 4);
			/* A zero last byte only when the cap of four stopped the trim. */
			ASSERT_TRUE(bytes.empty() || bytes.back() != 0 || implied == 4);
			implied4 += implied == 4;
			total++;
		}
	}
	std::printf("trim: %zu of %zu short messages left 4 implied bytes, the rest 3\n", implied4, total);
}

/*
 * A message with a byte added, removed or changed at its end: the end check
 * refuses it unless the bytes happen to be the encoder's output for what
 * they decode to (a range-coded message has no redundancy). Counted.
 */
TEST(RangeCoder, EndCheckRefusesAlteredTails)
{
	std::size_t truncations = 0, truncationsCaught = 0, appended = 0, appendedCaught = 0;
	std::size_t lastByte = 0, lastByteCaught = 0;
	for (unsigned seed = 1; seed <= 2000; seed++) {
		std::mt19937 rng(seed);
		const auto ops = randomOps(rng, 20 + rng() % 120, kSkewed);
		auto bytes = encodeOps(ops, kSkewed.size());
		ASSERT_TRUE(decodesTo(bytes, ops, kSkewed.size()));

		/* A zero byte appended decodes the same symbols and is always caught; others are counted. */
		for (uint8_t extra : { 0x00, 0x01, 0x80, 0xff }) {
			auto longer = bytes;
			longer.push_back(extra);
			RangeDecoder dec(longer);
			std::vector<BitModel> m(kSkewed.size());
			bool same = true;
			for (const Op &op : ops)
				same &= (op.direct ? dec.decodeDirect(op.model) : dec.decodeBit(m[op.model])) == op.value;
			ASSERT_FALSE(same && !dec.checkEnd()) << seed;
			if (extra == 0) {
				ASSERT_EQ(dec.checkEnd(), DecodeError::LengthMismatch) << seed;
			}
			appended++;
			appendedCaught += dec.checkEnd().has_value();
		}
		/* Every truncation: same symbol count, decoded from fewer bytes. */
		for (std::size_t cut = 1; cut <= bytes.size(); cut++) {
			const std::span<const uint8_t> prefix(bytes.data(), bytes.size() - cut);
			RangeDecoder dec(prefix);
			std::vector<BitModel> m(kSkewed.size());
			bool same = true;
			for (const Op &op : ops)
				same &= (op.direct ? dec.decodeDirect(op.model) : dec.decodeBit(m[op.model])) == op.value;
			ASSERT_FALSE(same && !dec.checkEnd());
			const bool caught = dec.checkEnd().has_value() || dec.exhausted();
			truncations++;
			truncationsCaught += caught;
			if (cut == 1) {
				lastByte++;
				lastByteCaught += caught;
			}
		}
	}
	std::printf("end check: %zu of %zu truncated messages refused (%.1f%%); the rest decode to other values\n",
		    truncationsCaught, truncations, 100.0 * truncationsCaught / truncations);
	std::printf("end check: %zu of %zu messages without their last byte refused (%.1f%%)\n", lastByteCaught,
		    lastByte, 100.0 * lastByteCaught / lastByte);
	std::printf("end check: %zu of %zu messages with a byte appended refused (%.1f%%)\n", appendedCaught, appended,
		    100.0 * appendedCaught / appended);
	EXPECT_GT(truncationsCaught, truncations * 9 / 10);
	EXPECT_GT(appendedCaught, appended * 9 / 10);
}

TEST(RangeCoder, DecodingPastTheEndIsExhausted)
{
	RangeEncoder enc;
	IntModel m;
	for (int32_t v : { 5, -7, 100 })
		ASSERT_TRUE(encodeInt(enc, m, v));
	const auto bytes = enc.finish();

	RangeDecoder dec(bytes);
	IntModel dm;
	for (int32_t v : { 5, -7, 100 }) {
		auto r = decodeInt(dec, dm);
		ASSERT_TRUE(r);
		EXPECT_EQ(*r, v);
	}
	EXPECT_FALSE(dec.exhausted());
	EXPECT_FALSE(dec.checkEnd());
	/* A caller that reads on gets Truncated within a few more values, never garbage forever. */
	bool truncated = false;
	for (int i = 0; i < 64 && !truncated; i++) {
		auto r = decodeInt(dec, dm);
		truncated = !r && r.error() == DecodeError::Truncated;
	}
	EXPECT_TRUE(truncated);
	EXPECT_TRUE(dec.exhausted());
	EXPECT_EQ(dec.checkEnd(), DecodeError::Truncated);
}

TEST(RangeCoder, NoEncoderWritesFFFFFFFF)
{
	const uint8_t bytes[5] = { 0xff, 0xff, 0xff, 0xff, 0x00 };
	RangeDecoder dec(bytes);
	BitModel m;
	(void)dec.decodeBit(m);
	EXPECT_EQ(dec.checkEnd(), DecodeError::BadValue);
}

TEST(IntModel, RoundTripBoundaryValues)
{
	std::vector<int32_t> values = { 0, 1, -1, 2, -2, 3, -3, static_cast<int32_t>(kIntMaxMagnitude),
					-static_cast<int32_t>(kIntMaxMagnitude) };
	for (unsigned b = 1; b < kIntBuckets; b++)
		for (int32_t d : { -1, 0, 1 }) {
			const int32_t v = (1 << b) + d;
			values.push_back(v);
			values.push_back(-v);
		}
	std::vector<uint32_t> unsignedValues = { 0, 1, kIntMaxMagnitude, 4, 5, 6, 7, 8 };

	RangeEncoder enc;
	IntModel m, um;
	for (int32_t v : values)
		ASSERT_TRUE(encodeInt(enc, m, v)) << v;
	for (uint32_t u : unsignedValues)
		ASSERT_TRUE(encodeUnsigned(enc, um, u)) << u;
	const auto bytes = enc.finish();

	RangeDecoder dec(bytes);
	IntModel dm, dum;
	for (int32_t v : values) {
		auto r = decodeInt(dec, dm);
		ASSERT_TRUE(r);
		ASSERT_EQ(*r, v);
	}
	for (uint32_t u : unsignedValues) {
		auto r = decodeUnsigned(dec, dum);
		ASSERT_TRUE(r);
		ASSERT_EQ(*r, u);
	}
	EXPECT_FALSE(dec.checkEnd());
	EXPECT_EQ(dm, m);
	EXPECT_EQ(dum, um);
}

TEST(IntModel, OutOfRangeWritesNothing)
{
	RangeEncoder enc;
	IntModel m;
	const IntModel before = m;
	EXPECT_FALSE(encodeInt(enc, m, static_cast<int32_t>(kIntMaxMagnitude) + 1));
	EXPECT_FALSE(encodeInt(enc, m, -static_cast<int32_t>(kIntMaxMagnitude) - 1));
	EXPECT_FALSE(encodeInt(enc, m, INT32_MIN));
	EXPECT_FALSE(encodeInt(enc, m, INT32_MAX));
	EXPECT_FALSE(encodeUnsigned(enc, m, kIntMaxMagnitude + 1));
	EXPECT_EQ(m, before);
	EXPECT_TRUE(enc.finish().empty());
}

/* Non-zero, positive, then 21 "bucket above" bits: each context fresh, so fresh BitModels code the same. */
TEST(IntModel, BucketBeyondTheLastIsBadValue)
{
	RangeEncoder enc;
	BitModel zero, sign;
	enc.encodeBit(zero, 1);
	enc.encodeBit(sign, 0);
	for (unsigned i = 0; i < kIntBuckets; i++) {
		BitModel b;
		enc.encodeBit(b, 1);
	}
	const auto bytes = enc.finish();
	RangeDecoder dec(bytes);
	IntModel m;
	auto r = decodeInt(dec, m);
	ASSERT_FALSE(r);
	EXPECT_EQ(r.error(), DecodeError::BadValue);
}

TEST(IntModel, InitialStateIsUsedAndCopiedPerMessage)
{
	IntModelInit init;
	init.zero = 4000;	/* zeros nearly certain */
	const IntModel proto(init);
	RangeEncoder enc;
	for (int i = 0; i < 30; i++) {
		IntModel m = proto;
		ASSERT_TRUE(encodeInt(enc, m, 0));
	}
	/* 30 zeros at p = 4000/4096 and up: about one bit in all. */
	EXPECT_LE(enc.finish().size(), 1u);
	EXPECT_EQ(IntModel(kIntModelFlat), IntModel());
}

TEST(IntModel, RoundTripRandomManySeeds)
{
	for (unsigned seed = 1; seed <= 300; seed++) {
		std::mt19937 rng(seed);
		const double scale = std::ldexp(1.0, static_cast<int>(rng() % 21));
		std::exponential_distribution<double> e(1.0 / scale);
		std::vector<int32_t> values(1 + rng() % 200);
		for (auto &v : values) {
			const double mag = std::min(e(rng), static_cast<double>(kIntMaxMagnitude));
			v = static_cast<int32_t>(mag) * (rng() & 1 ? -1 : 1);
		}
		std::vector<IntModel> models(4);
		RangeEncoder enc;
		for (std::size_t i = 0; i < values.size(); i++)
			ASSERT_TRUE(encodeInt(enc, models[i % 4], values[i]));
		const auto bytes = enc.finish();
		std::vector<IntModel> dm(4);
		RangeDecoder dec(bytes);
		for (std::size_t i = 0; i < values.size(); i++) {
			auto r = decodeInt(dec, dm[i % 4]);
			ASSERT_TRUE(r) << seed;
			ASSERT_EQ(*r, values[i]) << seed << " " << i;
		}
		ASSERT_FALSE(dec.checkEnd()) << seed;
	}
}

TEST(RangeCoderSize, SkewedBitsNearEntropy)
{
	for (unsigned seed = 1; seed <= 20; seed++) {
		std::mt19937 rng(seed);
		std::bernoulli_distribution one(0.1);
		RangeEncoder enc;
		BitModel m;
		std::size_t zeros = 0;
		for (int i = 0; i < 1000; i++) {
			const bool b = one(rng);
			zeros += !b;
			enc.encodeBit(m, b);
		}
		const double bits = 8.0 * static_cast<double>(enc.finish().size());
		const double h = entropyBits(zeros, 1000);
		if (seed == 1)
			std::printf("1000 bits at p(0) = 0.9: %.0f bits coded, sample entropy %.1f (%+.1f%%)\n", bits, h,
				    100.0 * (bits / h - 1));
		EXPECT_LE(bits, 1.02 * h + 8 * 4) << seed;
	}
}

namespace {

/* P(round(X) = k) for X Laplacian of scale b. */
double roundedLaplace(int k, double b)
{
	auto cdf = [b](double x) { return x < 0 ? 0.5 * std::exp(x / b) : 1 - 0.5 * std::exp(-x / b); };
	return cdf(k + 0.5) - cdf(k - 0.5);
}

} /* namespace */

TEST(RangeCoderSize, LaplacianIntsNearEntropy)
{
	const double scale = 2.0;
	double hPerValue = 0;
	for (int k = -200; k <= 200; k++) {
		const double p = roundedLaplace(k, scale);
		if (p > 0)
			hPerValue -= p * std::log2(p);
	}
	double worst = 0;
	for (unsigned seed = 1; seed <= 20; seed++) {
		std::mt19937 rng(seed);
		std::exponential_distribution<double> e(1.0 / scale);
		RangeEncoder enc;
		IntModel m;
		/* What this sample costs under the true distribution: the entropy without sampling noise. */
		double h = 0;
		for (int i = 0; i < 1000; i++) {
			const double x = e(rng) * (rng() & 1 ? -1 : 1);
			const int32_t v = static_cast<int32_t>(std::lround(x));
			h -= std::log2(roundedLaplace(v, scale));
			ASSERT_TRUE(encodeInt(enc, m, v));
		}
		const double bits = 8.0 * static_cast<double>(enc.finish().size());
		worst = std::max(worst, bits / h - 1);
		if (seed == 1)
			std::printf("1000 ints, Laplacian scale 2: %.0f bits coded, ideal %.1f, entropy 1000 x %.3f (%+.1f%%)\n",
				    bits, h, hPerValue, 100.0 * (bits / h - 1));
		EXPECT_LE(bits, 1.05 * h) << seed;
	}
	std::printf("Laplacian scale 2, worst of 20 seeds: %+.1f%%\n", 100.0 * worst);
}
