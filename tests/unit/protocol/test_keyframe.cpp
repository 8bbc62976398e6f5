/* SPDX-License-Identifier: MIT */
/* Keyframe coding: exact round trips, loss tolerance, and the size on synthetic faces. */
#include <gtest/gtest.h>

#include <cstdio>

#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_coding.h"
#include "facewire/protocol/keyframe_decoder.h"
#include "facewire/protocol/keyframe_encoder.h"

#include "real_keyframes.h"
#include "synthetic_face.h"

using namespace facewire::protocol;
using facewire::protocol::testing::syntheticSequence;

namespace {

/* Through the real bytes, as a receiver sees them. */
KeyframeMessage overTheWire(const KeyframeMessage &m, uint32_t seq = 0)
{
	auto bytes = encodeDatagram(DatagramHeader{ 0, 42, seq }, m);
	EXPECT_TRUE(bytes.ok());
	auto d = decodeDatagram(*bytes);
	EXPECT_TRUE(d.ok()) << toString(d.error());
	return std::get<KeyframeMessage>(d->message);
}

std::size_t datagramSize(const KeyframeMessage &m)
{
	auto bytes = encodeDatagram(DatagramHeader{ 0, 42, 0 }, m);
	EXPECT_TRUE(bytes.ok());
	return bytes ? bytes->size() : 0;
}

} /* namespace */

TEST(KeyframeCoding, MeanTranslationRoundsHalfUp)
{
	KeyframeRecord ref{ 1, { 0, 0, 0, 0 } };
	/* dx = 1, 2: mean 1.5 -> 2; dy = -1, -2: mean -1.5 -> -1. */
	KeyframeRecord cur{ 2, { 1, -1, 2, -2 } };
	CodedKeyframe c = codePredictive(cur, ref);
	EXPECT_EQ(c.coding, KeyframeCoding::Predictive);
	EXPECT_EQ(c.reference, 1u);
	EXPECT_EQ(c.tx, 2);
	EXPECT_EQ(c.ty, -1);
	/* Residuals r = (-1, 0), (0, -1); chained per axis: x -1, 0 - -1 = 1; y 0, -1 - 0 = -1. */
	EXPECT_EQ(c.values, (std::vector<int32_t>{ -1, 0, 1, -1 }));
	auto r = resolveKeyframe(c, &ref);
	ASSERT_TRUE(r.ok());
	EXPECT_EQ(*r, cur);
}

TEST(KeyframeCoding, ExtremeCoordinatesRoundTrip)
{
	KeyframeRecord a{ 5, { kCoordMin, kCoordMax, kCoordMax, kCoordMin, 0, 0 } };
	KeyframeRecord b{ 9, { kCoordMax, kCoordMin, kCoordMin, kCoordMax, kCoordMin, kCoordMax } };
	KeyframeMessage m;
	m.pointCount = 3;
	m.records = { codePredictive(b, a), codeIntra(a) };
	KeyframeMessage got = overTheWire(m);
	EXPECT_EQ(got, m);
	auto ra = resolveKeyframe(got.records[1], nullptr);
	ASSERT_TRUE(ra.ok());
	EXPECT_EQ(*ra, a);
	auto rb = resolveKeyframe(got.records[0], &*ra);
	ASSERT_TRUE(rb.ok());
	EXPECT_EQ(*rb, b);
}

TEST(KeyframeCoding, ResolveErrors)
{
	KeyframeRecord ref{ 1, { 0, 0 } };
	CodedKeyframe c{ 2, KeyframeCoding::Predictive, 1, 0, 0, { 1, 1 } };
	EXPECT_EQ(resolveKeyframe(c, nullptr).error(), DecodeError::MissingReference);
	KeyframeRecord other{ 0, { 0, 0 } };
	EXPECT_EQ(resolveKeyframe(c, &other).error(), DecodeError::MissingReference);
	KeyframeRecord wrongSize{ 1, { 0, 0, 0, 0 } };
	EXPECT_EQ(resolveKeyframe(c, &wrongSize).error(), DecodeError::BadValue);
	KeyframeRecord edge{ 1, { kCoordMax, 0 } };
	EXPECT_EQ(resolveKeyframe(c, &edge).error(), DecodeError::BadValue);
}

TEST(KeyframeCodec, SequenceRoundTripsExactly)
{
	const auto seq = syntheticSequence(200, 1.0, 3, 11);
	for (unsigned redundancy : { 1u, 3u })
		for (unsigned intraPeriod : { 0u, 7u }) {
			KeyframeEncoder enc({ 70, intraPeriod, redundancy });
			KeyframeDecoder dec;
			std::size_t intra = 0;
			for (const KeyframeRecord &r : seq) {
				auto m = enc.encode(r);
				ASSERT_TRUE(m.ok());
				ASSERT_EQ(m->records.size(), std::min<std::size_t>(redundancy, r.frame / 3 + 1));
				intra += m->records.front().coding == KeyframeCoding::Intra;
				auto out = dec.decode(overTheWire(*m));
				ASSERT_TRUE(out.ok()) << toString(out.error());
				ASSERT_EQ(out->size(), 1u);
				EXPECT_EQ(out->front(), r);
			}
			EXPECT_EQ(intra, intraPeriod ? (seq.size() + intraPeriod - 1) / intraPeriod : 1);
			EXPECT_EQ(dec.stats().decoded, seq.size());
			EXPECT_EQ(dec.stats().duplicates, redundancy == 1 ? 0 : 2 * seq.size() - 3);
		}
}

TEST(KeyframeCodec, RedundancyChangesMidStreamStayDecodable)
{
	const auto seq = syntheticSequence(30, 1.0, 3, 12);
	KeyframeEncoder enc({ 70, 0, 3 });
	KeyframeDecoder dec;
	for (std::size_t i = 0; i < seq.size(); i++) {
		const unsigned r = i < 10 ? 3 : i < 20 ? 2 : 5; /* 5 is clamped to the configured 3 */
		enc.setRedundancy(r);
		auto m = enc.encode(seq[i]);
		ASSERT_TRUE(m.ok());
		EXPECT_EQ(m->records.size(), std::min<std::size_t>(std::min(r, 3u), i + 1));
		if (i == 15)
			continue; /* one loss at two records: the next datagram carries it */
		auto out = dec.decode(overTheWire(*m));
		ASSERT_TRUE(out.ok()) << i;
		EXPECT_EQ(out->back(), seq[i]);
	}
	EXPECT_EQ(dec.stats().decoded, seq.size());
	enc.setRedundancy(0);
	EXPECT_EQ(enc.redundancy(), 1u);
}

TEST(KeyframeCodec, LossWithoutRedundancyNeedsIntra)
{
	const auto seq = syntheticSequence(12);
	KeyframeEncoder enc({ 70, 0, 1 });
	KeyframeDecoder dec;
	for (std::size_t i = 0; i < seq.size(); i++) {
		auto m = enc.encode(seq[i]);
		ASSERT_TRUE(m.ok());
		if (i == 4)
			continue;	/* lost */
		if (i == 8)
			enc.forceIntra();	/* as a NACK would */
		auto out = dec.decode(*m);
		if (i == 5 || i == 6 || i == 7 || i == 8) {
			ASSERT_FALSE(out.ok()) << i;
			EXPECT_EQ(out.error(), DecodeError::MissingReference);
		} else {
			ASSERT_TRUE(out.ok()) << i;
			ASSERT_EQ(out->size(), 1u);
			EXPECT_EQ(out->front(), seq[i]);
		}
	}
	EXPECT_EQ(dec.stats().missingReference, 4u);
}

TEST(KeyframeCodec, ForceIntraTakesEffectOnNextRecord)
{
	const auto seq = syntheticSequence(3);
	KeyframeEncoder enc({ 70, 0, 1 });
	ASSERT_EQ(enc.encode(seq[0])->records[0].coding, KeyframeCoding::Intra);
	ASSERT_EQ(enc.encode(seq[1])->records[0].coding, KeyframeCoding::Predictive);
	enc.forceIntra();
	EXPECT_EQ(enc.encode(seq[2])->records[0].coding, KeyframeCoding::Intra);
}

TEST(KeyframeCodec, RedundancyCoversSingleLosses)
{
	const auto seq = syntheticSequence(40, 1.0, 3, 5);
	KeyframeEncoder enc({ 70, 0, 2 });
	KeyframeDecoder dec;
	std::vector<uint32_t> got;
	for (std::size_t i = 0; i < seq.size(); i++) {
		auto m = enc.encode(seq[i]);
		ASSERT_TRUE(m.ok());
		if (i % 3 == 1)
			continue;	/* every third datagram lost */
		auto out = dec.decode(overTheWire(*m));
		ASSERT_TRUE(out.ok()) << i << " " << toString(out.error());
		for (const KeyframeRecord &r : *out) {
			EXPECT_EQ(r, seq[r.frame / 3]);
			got.push_back(r.frame);
		}
	}
	/* Everything but nothing lost: each lost record came with the next datagram. */
	ASSERT_EQ(got.size(), seq.size());
	for (std::size_t i = 0; i < got.size(); i++)
		EXPECT_EQ(got[i], 3 * i);
}

TEST(KeyframeCodec, LaterRecordWithKnownReferenceDecodes)
{
	const auto seq = syntheticSequence(4);
	KeyframeDecoder dec;
	/* Record 2 predicted from 0 (not from the lost 1) decodes. */
	auto r0 = dec.decode(KeyframeMessage{ 70, { codeIntra(seq[0]) } });
	ASSERT_TRUE(r0.ok());
	auto r2 = dec.decode(KeyframeMessage{ 70, { codePredictive(seq[2], seq[0]) } });
	ASSERT_TRUE(r2.ok());
	EXPECT_EQ(r2->front(), seq[2]);
	auto r3 = dec.decode(KeyframeMessage{ 70, { codePredictive(seq[3], seq[1]) } });
	EXPECT_EQ(r3.error(), DecodeError::MissingReference);
	EXPECT_NE(dec.find(seq[2].frame), nullptr);
	EXPECT_EQ(dec.find(seq[1].frame), nullptr);
	uint32_t newest = 0;
	ASSERT_TRUE(dec.newestFrame(newest));
	EXPECT_EQ(newest, seq[2].frame);
	/* A duplicate is not returned again. */
	auto again = dec.decode(KeyframeMessage{ 70, { codeIntra(seq[0]) } });
	ASSERT_TRUE(again.ok());
	EXPECT_TRUE(again->empty());
	/* Wrong point count. */
	EXPECT_EQ(dec.decode(KeyframeMessage{ 2, { codeIntra(KeyframeRecord{ 99, { 1, 2, 3, 4 } }) } }).error(),
		  DecodeError::BadValue);
}

TEST(KeyframeCodec, HistoryIsBounded)
{
	const auto seq = syntheticSequence(10);
	KeyframeEncoder enc({ 70, 0, 1 });
	KeyframeDecoder dec(70, 3);
	for (const auto &r : seq)
		ASSERT_TRUE(dec.decode(*enc.encode(r)).ok());
	EXPECT_EQ(dec.find(seq[6].frame), nullptr);
	EXPECT_NE(dec.find(seq[7].frame), nullptr);
	EXPECT_NE(dec.find(seq[9].frame), nullptr);
}

TEST(KeyframeCodec, EncoderRejectsBadInput)
{
	const auto seq = syntheticSequence(2);
	KeyframeEncoder enc;
	ASSERT_TRUE(enc.encode(seq[1]).ok());
	EXPECT_EQ(enc.encode(seq[0]).error(), EncodeError::BadOrder);
	EXPECT_EQ(enc.encode(seq[1]).error(), EncodeError::BadOrder);
	KeyframeRecord r = seq[1];
	r.frame = 100;
	r.coords.pop_back();
	EXPECT_EQ(enc.encode(r).error(), EncodeError::BadValue);
	r = seq[1];
	r.frame = 100;
	r.coords[7] = kCoordMin - 1;
	EXPECT_EQ(enc.encode(r).error(), EncodeError::BadValue);
	KeyframeEncoder bad({ 70, 0, kMaxRecords + 1 });
	EXPECT_EQ(bad.encode(seq[0]).error(), EncodeError::BadValue);
	enc.reset();
	EXPECT_TRUE(enc.encode(seq[0]).ok());
}

/*
 * The size budget: every byte of a KEYFRAME datagram is ~0.07 kbit/s at
 * 9 keyframes/s. Printed for the record; the bounds catch regressions.
 * Independent per-point noise is the chained residuals' worst case (it
 * doubles their variance); real motion is correlated, see the next test.
 */
TEST(KeyframeCodec, SizeOnSyntheticFaces)
{
	struct Case {
		double sigma;
		int shift;
		double maxMean;
	} cases[] = { { 0.5, 3, 58 }, { 1.0, 3, 74 }, { 1.0, 0, 74 }, { 2.0, 3, 90 } };
	for (const Case &c : cases) {
		const auto seq = syntheticSequence(300, c.sigma, c.shift, 3);
		KeyframeEncoder enc({ 70, 0, 1 });
		std::size_t total = 0, n = 0, intra = 0;
		for (const auto &r : seq) {
			auto m = enc.encode(r);
			ASSERT_TRUE(m.ok());
			const std::size_t size = datagramSize(*m);
			if (m->records[0].coding == KeyframeCoding::Intra) {
				intra = size;
				continue;
			}
			total += size;
			n++;
		}
		const double mean = static_cast<double>(total) / n;
		std::printf("sigma %.1f shift +-%d: predictive KEYFRAME %.2f bytes/datagram (intra %zu), "
			    "%.2f kbit/s at 9/s with UDP/IPv4\n",
			    c.sigma, c.shift, mean, intra, (mean + 28) * 8 * 9 / 1000);
		EXPECT_LE(mean, c.maxMean);
		EXPECT_LE(intra, 180u);
	}
}

/* Real landmark motion between keyframes: where the chained residuals earn their keep. */
TEST(KeyframeCodec, SizeOnRealKeyframes)
{
	KeyframeEncoder enc({ 70, 0, 1 });
	std::size_t total = 0, n = 0;
	for (const auto &k : facewire::protocol::testing::kRealKeyframes) {
		KeyframeRecord r{ static_cast<uint32_t>(k[0]), std::vector<int32_t>(k.begin() + 1, k.end()) };
		auto m = enc.encode(r);
		ASSERT_TRUE(m.ok());
		if (m->records[0].coding == KeyframeCoding::Intra)
			continue;
		total += datagramSize(*m);
		n++;
	}
	const double mean = static_cast<double>(total) / n;
	std::printf("talk_d3 keyframes at 1 px: predictive KEYFRAME %.2f bytes/datagram\n", mean);
	EXPECT_LE(mean, 70.0);
}
