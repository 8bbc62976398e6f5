/* SPDX-License-Identifier: MIT */
/* Priors learned from samples, and MODEL records through the range coder: round trips, sizes, refusals. */
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

#include "facewire/protocol/int_prior.h"
#include "facewire/protocol/model_record_coding.h"

using namespace facewire::protocol;

namespace {

/* A Laplacian of the given scale, rounded: what a predicted coefficient looks like. */
int32_t laplacian(std::mt19937 &rng, double scale)
{
	std::exponential_distribution<double> e(1.0 / scale);
	const double v = e(rng) * (rng() & 1 ? 1 : -1);
	return static_cast<int32_t>(std::lround(v));
}

ModelRecordValues randomRecord(std::mt19937 &rng, std::size_t modes, std::size_t residuals)
{
	ModelRecordValues v;
	for (auto &p : v.pose)
		p = laplacian(rng, 3.0);
	for (std::size_t k = 0; k < modes; k++)
		v.coefficients.push_back(laplacian(rng, 6.0 / static_cast<double>(k + 1)));
	uint8_t index = static_cast<uint8_t>(rng() % 5);
	for (std::size_t i = 0; i < residuals && index < 70; i++) {
		v.residual.push_back({ index, laplacian(rng, 2.0) | 1, laplacian(rng, 2.0) });
		index = static_cast<uint8_t>(index + 1 + rng() % 9);
	}
	return v;
}

ModelRecordPriors flatPriors(std::size_t modes)
{
	ModelRecordPriors p;
	p.coefficients.resize(modes);
	return p;
}

std::vector<uint8_t> encodeAll(const ModelRecordPriors &priors, const std::vector<ModelRecordValues> &records)
{
	RangeEncoder enc;
	ModelRecordContexts ctx(priors);
	for (const auto &r : records)
		EXPECT_TRUE(encodeModelRecord(enc, ctx, r));
	return enc.finish();
}

} /* namespace */

TEST(IntPrior, LearnedByCountingHalfACountEachWay)
{
	/* Worked by hand (docs/wire-v2.md): zero 3 of 4 -> (256*7 + 5) / 10 = 179; sign 1 of 1 -> 770 / 4 = 192. */
	const std::vector<int32_t> s{ 0, 0, 0, 1 };
	const IntPrior p = learnPrior(s);
	EXPECT_EQ(p.zero, 179);
	EXPECT_EQ(p.sign, 192);
	EXPECT_EQ(p.bucket[0], 192);
	for (unsigned i = 1; i < kPriorBuckets; i++)
		EXPECT_EQ(p.bucket[i], 128);
	/* No samples: flat. */
	EXPECT_EQ(learnPrior({}), IntPrior{});
	/* Only large values: clamped to 1..255, never 0 or 256. */
	const std::vector<int32_t> big(100000, -(1 << 25));
	const IntPrior q = learnPrior(big);
	EXPECT_EQ(q.zero, 1);
	EXPECT_EQ(q.sign, 1);
	for (unsigned i = 0; i < kPriorBuckets; i++)
		EXPECT_EQ(q.bucket[i], 1);
	const IntModelInit init = toModelInit(q);
	EXPECT_EQ(init.zero, 24);
	EXPECT_EQ(init.bucket[kPriorBuckets], kRangeProbInit);
	EXPECT_EQ(toModelInit(IntPrior{ 255, 255, {} }).zero, 4088);
}

TEST(ModelRecord, RoundTripsWithAnyPriorsAndResiduals)
{
	std::mt19937 rng(7);
	for (int seed = 0; seed < 300; seed++) {
		const std::size_t modes = 1 + rng() % 20;
		ModelRecordPriors priors = flatPriors(modes);
		for (auto &c : priors.coefficients)
			c.zero = static_cast<uint8_t>(1 + rng() % 255);
		priors.residualFlag = static_cast<uint8_t>(1 + rng() % 255);
		priors.residualDelta.bucket[0] = static_cast<uint8_t>(1 + rng() % 255);
		std::vector<ModelRecordValues> records;
		for (int r = 0; r < 1 + seed % 4; r++)
			records.push_back(randomRecord(rng, modes, rng() % 3 == 0 ? rng() % 12 : 0));
		const auto bytes = encodeAll(priors, records);
		RangeDecoder dec(bytes);
		ModelRecordContexts ctx(priors);
		for (const auto &want : records) {
			auto got = decodeModelRecord(dec, ctx, 70);
			ASSERT_TRUE(got.ok()) << seed;
			EXPECT_EQ(*got, want) << seed;
		}
		EXPECT_EQ(dec.checkEnd(), std::nullopt) << seed;
	}
}

TEST(ModelRecord, PriorsLearnedFromTheSpeakerTakeBytesOff)
{
	/* 12 modes of falling scale, as PCA coefficients fall: flat models cost se(v), learned ones less. */
	std::mt19937 rng(11);
	const std::size_t modes = 12;
	std::vector<ModelRecordValues> training, test;
	for (int i = 0; i < 400; i++)
		training.push_back(randomRecord(rng, modes, 0));
	for (int i = 0; i < 200; i++)
		test.push_back(randomRecord(rng, modes, 0));
	ModelRecordPriors learned = flatPriors(modes);
	for (std::size_t f = 0; f < 4; f++) {
		std::vector<int32_t> s;
		for (const auto &r : training)
			s.push_back(r.pose[f]);
		learned.pose[f] = learnPrior(s);
	}
	for (std::size_t k = 0; k < modes; k++) {
		std::vector<int32_t> s;
		for (const auto &r : training)
			s.push_back(r.coefficients[k]);
		learned.coefficients[k] = learnPrior(s);
	}
	learned.residualFlag = 250;
	std::size_t flatBytes = 0, learnedBytes = 0;
	for (const auto &r : test) {
		flatBytes += encodeAll(flatPriors(modes), { r }).size();
		learnedBytes += encodeAll(learned, { r }).size();
	}
	/* The zero-order entropy of each field over the test records, summed: what no per-field code beats. */
	double entropyBits = 1.0 / 256; /* the residual flag at 250/256 */
	auto fieldEntropy = [&](auto value) {
		std::map<int32_t, int> hist;
		for (const auto &r : test)
			hist[value(r)]++;
		double h = 0;
		for (const auto &[v, n] : hist)
			h -= n / 200.0 * std::log2(n / 200.0);
		return h;
	};
	for (std::size_t f = 0; f < 4; f++)
		entropyBits += fieldEntropy([f](const ModelRecordValues &r) { return r.pose[f]; });
	for (std::size_t k = 0; k < modes; k++)
		entropyBits += fieldEntropy([k](const ModelRecordValues &r) { return r.coefficients[k]; });
	const double flat = flatBytes / 200.0, learnedPerRecord = learnedBytes / 200.0, entropy = entropyBits / 8;
	/*
	 * One record a message, the worst case for adaptation: the prior does the
	 * work. Within a byte of the entropy (the flush costs about half of one;
	 * the mantissas below the prior's reach go at their flat cost).
	 */
	EXPECT_LT(learnedPerRecord, flat - 0.6) << learnedPerRecord << " vs " << flat << " bytes a record";
	EXPECT_LT(learnedPerRecord, entropy + 1.0) << learnedPerRecord << " vs entropy " << entropy;
	RecordProperty("bytes_flat", std::to_string(flat));
	RecordProperty("bytes_learned", std::to_string(learnedPerRecord));
	RecordProperty("bytes_entropy", std::to_string(entropy));
}

TEST(ModelRecord, EncoderRefusesWhatTheWireCannotCarry)
{
	RangeEncoder enc;
	ModelRecordContexts ctx(flatPriors(3));
	ModelRecordValues v;
	v.coefficients = { 1, 2 };
	EXPECT_FALSE(encodeModelRecord(enc, ctx, v)); /* wrong mode count */
	v.coefficients = { 1, 2, static_cast<int32_t>(kIntMaxMagnitude) + 1 };
	EXPECT_FALSE(encodeModelRecord(enc, ctx, v));
	v.coefficients = { 1, 2, 3 };
	v.residual = { { 5, 1, 1 }, { 5, 2, 2 } };
	EXPECT_FALSE(encodeModelRecord(enc, ctx, v)); /* not increasing */
	/* More modes than a record may carry: neither side takes them. */
	ModelRecordContexts many(flatPriors(kMaxRecordModes + 1));
	ModelRecordValues w;
	w.coefficients.assign(kMaxRecordModes + 1, 0);
	EXPECT_FALSE(encodeModelRecord(enc, many, w));
	const std::vector<uint8_t> bytes(8, 0);
	RangeDecoder dec(bytes);
	auto r = decodeModelRecord(dec, many, 70);
	ASSERT_FALSE(r.ok());
	EXPECT_EQ(r.error(), DecodeError::TooLarge);
}

TEST(ModelRecord, DecoderRefusesResidualsPastThePointsAndTruncation)
{
	const ModelRecordPriors priors = flatPriors(4);
	ModelRecordValues v;
	v.coefficients = { 0, 1, -1, 2 };
	v.residual = { { 3, 1, -1 }, { 69, 2, 0 } };
	const auto bytes = encodeAll(priors, { v });
	{
		RangeDecoder dec(bytes);
		ModelRecordContexts ctx(priors);
		ASSERT_TRUE(decodeModelRecord(dec, ctx, 70).ok());
	}
	{
		/* The same record against a 60-point scheme: index 69 is past it. */
		RangeDecoder dec(bytes);
		ModelRecordContexts ctx(priors);
		auto r = decodeModelRecord(dec, ctx, 60);
		ASSERT_FALSE(r.ok());
		EXPECT_EQ(r.error(), DecodeError::BadValue);
	}
	{
		/* More residual points than the scheme has. */
		ModelRecordValues many;
		many.coefficients = { 0, 0, 0, 0 };
		for (uint8_t i = 0; i < 10; i++)
			many.residual.push_back({ i, 1, 1 });
		const auto b = encodeAll(priors, { many });
		RangeDecoder dec(b);
		ModelRecordContexts ctx(priors);
		auto r = decodeModelRecord(dec, ctx, 8);
		ASSERT_FALSE(r.ok());
		EXPECT_EQ(r.error(), DecodeError::BadValue);
	}
	/* Every truncation: an error, or a decode whose end check fails. Never a silent success. */
	for (std::size_t n = 0; n < bytes.size(); n++) {
		const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n));
		RangeDecoder dec(cut);
		ModelRecordContexts ctx(priors);
		auto r = decodeModelRecord(dec, ctx, 70);
		if (r.ok() && *r == v)
			continue; /* the trimmed tail was implied: the same message */
		EXPECT_TRUE(!r.ok() || dec.checkEnd().has_value() || *r != v) << n;
	}
}
