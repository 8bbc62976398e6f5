/* SPDX-License-Identifier: MIT */
/* MODEL records through KeyframeEncoder/KeyframeDecoder: codes, prediction from codes, residuals, and what refuses. */
#include <gtest/gtest.h>

#include <vector>

#include "facewire/protocol/keyframe_coding.h"
#include "facewire/protocol/keyframe_decoder.h"
#include "facewire/protocol/keyframe_encoder.h"

namespace facewire::protocol {
namespace {

constexpr uint8_t kPoints = 4;

/* A stand-in shape model with a known answer: x_i = tx + a * i + c0 / 256, y_i = ty + b * i - c0 / 256 (tag 1 only). */
class LinearSynthesis : public ModelSynthesis
{
public:
	Result<std::vector<int32_t>, DecodeError> synthesise(uint8_t tag, std::span<const int32_t> codes) const override
	{
		calls++;
		if (tag != 1)
			return unexpected(DecodeError::UnknownModel);
		if (codes.size() != 5)
			return unexpected(DecodeError::BadValue);
		std::vector<int32_t> c(2 * kPoints);
		for (int i = 0; i < kPoints; i++) {
			c[2 * i] = codes[2] + codes[0] * i + (codes[4] >> 8);
			c[2 * i + 1] = codes[3] + codes[1] * i - (codes[4] >> 8);
		}
		return c;
	}
	mutable int calls = 0;
};

KeyframeRecord modelRecord(uint32_t frame, std::vector<int32_t> codes, std::vector<ResidualPoint> residual = {})
{
	LinearSynthesis s;
	KeyframeRecord r;
	r.frame = frame;
	r.coords = *s.synthesise(1, codes);
	for (const ResidualPoint &p : residual) {
		r.coords[2 * p.index] += p.dx;
		r.coords[2 * p.index + 1] += p.dy;
	}
	r.model = KeyframeModelCodes{ 1, std::move(codes), std::move(residual) };
	return r;
}

TEST(KeyframeModel, RoundTripPredictsFromTheCodes)
{
	KeyframeEncoder enc({ kPoints, 32, 2 });
	KeyframeDecoder dec(kPoints);
	LinearSynthesis synth;
	const std::vector<KeyframeRecord> sent = {
		modelRecord(10, { 3, 1, 100, 200, 5 }),
		modelRecord(13, { 3, 2, 104, 199, 6 }, { { 2, 7, -3 } }),
		modelRecord(17, { 4, 2, 110, 190, -6 }),
	};
	for (std::size_t i = 0; i < sent.size(); i++) {
		auto m = enc.encode(sent[i]);
		ASSERT_TRUE(m) << i;
		const CodedKeyframe &c = m->records.front();
		EXPECT_EQ(c.coding, i == 0 ? KeyframeCoding::ModelIntra : KeyframeCoding::ModelPredictive);
		EXPECT_TRUE(c.values.empty());
		if (i == 1) {
			/* Differences to frame 10's codes, not the codes. */
			EXPECT_EQ(c.reference, 10u);
			EXPECT_EQ(c.model.pose, (std::array<int32_t, 4>{ 0, 1, 4, -1 }));
			EXPECT_EQ(c.model.coefficients, std::vector<int32_t>{ 1 });
		}
		auto got = dec.decode(*m, &synth);
		ASSERT_TRUE(got) << i;
		ASSERT_EQ(got->size(), 1u);
		EXPECT_EQ(got->front(), sent[i]) << i;
	}
	EXPECT_EQ(dec.stats().duplicates, 2u);
}

TEST(KeyframeModel, RedundantCopyResolvesALostPredecessor)
{
	KeyframeEncoder enc({ kPoints, 32, 2 });
	KeyframeDecoder dec(kPoints);
	LinearSynthesis synth;
	auto first = enc.encode(modelRecord(1, { 2, 0, 50, 50, 0 }));
	auto second = enc.encode(modelRecord(2, { 2, 1, 52, 49, 1 }));
	auto third = enc.encode(modelRecord(3, { 2, 1, 53, 48, 2 }));
	ASSERT_TRUE(first && second && third);
	ASSERT_TRUE(dec.decode(*first, &synth));
	/* second is lost; third carries it as its redundant copy, resolved first. */
	auto got = dec.decode(*third, &synth);
	ASSERT_TRUE(got);
	ASSERT_EQ(got->size(), 2u);
	EXPECT_EQ((*got)[0].frame, 2u);
	EXPECT_EQ((*got)[1], modelRecord(3, { 2, 1, 53, 48, 2 }));
}

TEST(KeyframeModel, PointsAfterModelPredictFromWhatWasShown)
{
	KeyframeEncoder enc({ kPoints, 32, 1 });
	KeyframeDecoder dec(kPoints);
	LinearSynthesis synth;
	auto m1 = enc.encode(modelRecord(5, { 1, 1, 10, 10, 0 }, { { 0, 3, 3 } }));
	KeyframeRecord points{ 6, { 14, 11, 16, 13, 17, 14, 18, 15 } };
	auto m2 = enc.encode(points);
	ASSERT_TRUE(m1 && m2);
	EXPECT_EQ(m2->records.front().coding, KeyframeCoding::Predictive);
	EXPECT_EQ(m2->records.front().reference, 5u);
	ASSERT_TRUE(dec.decode(*m1, &synth));
	auto got = dec.decode(*m2, &synth);
	ASSERT_TRUE(got);
	EXPECT_EQ(got->front(), points);
	/* ... and a model record after POINTS is intra: the POINTS record has no codes. */
	auto m3 = enc.encode(modelRecord(7, { 1, 1, 12, 12, 1 }));
	ASSERT_TRUE(m3);
	EXPECT_EQ(m3->records.front().coding, KeyframeCoding::ModelIntra);
}

TEST(KeyframeModel, IntraPeriodAndForcedIntraRestartTheCodes)
{
	KeyframeEncoder enc({ kPoints, 2, 1 });
	std::vector<KeyframeCoding> codings;
	for (uint32_t f = 0; f < 4; f++) {
		if (f == 3)
			enc.forceIntra();
		auto m = enc.encode(modelRecord(f, { 1, 1, 10 + static_cast<int32_t>(f), 10, 0 }));
		ASSERT_TRUE(m);
		codings.push_back(m->records.front().coding);
	}
	EXPECT_EQ(codings, (std::vector<KeyframeCoding>{ KeyframeCoding::ModelIntra, KeyframeCoding::ModelPredictive,
							  KeyframeCoding::ModelIntra, KeyframeCoding::ModelIntra }));
}

TEST(KeyframeModel, CodesPastTheIntegerCodeGoAsPoints)
{
	KeyframeEncoder enc({ kPoints, 32, 1 });
	KeyframeDecoder dec(kPoints);
	LinearSynthesis synth;
	const int32_t big = static_cast<int32_t>(kIntMaxMagnitude) + 1;
	KeyframeRecord r = modelRecord(1, { 0, 0, big, 0, 0 });
	auto m = enc.encode(r);
	ASSERT_TRUE(m);
	EXPECT_EQ(m->records.front().coding, KeyframeCoding::Intra);
	auto got = dec.decode(*m, &synth);
	ASSERT_TRUE(got);
	EXPECT_EQ(got->front().coords, r.coords);
	EXPECT_FALSE(got->front().model);
	/* The next model record cannot predict from a record the receiver holds without codes. */
	auto next = enc.encode(modelRecord(2, { 0, 0, 5, 0, 0 }));
	ASSERT_TRUE(next);
	EXPECT_EQ(next->records.front().coding, KeyframeCoding::ModelIntra);
}

TEST(KeyframeModel, EncoderRefusesBadCodes)
{
	KeyframeEncoder enc({ kPoints, 32, 1 });
	KeyframeRecord r = modelRecord(1, { 1, 1, 1, 1, 1 });
	r.model->tag = kModelTags;
	EXPECT_EQ(enc.encode(r).error(), EncodeError::BadValue);
	r.model->tag = 1;
	r.model->codes = { 1, 1, 1 };
	EXPECT_EQ(enc.encode(r).error(), EncodeError::BadValue);
	r = modelRecord(1, { 1, 1, 1, 1, 1 });
	r.model->residual = { { 2, 1, 1 }, { 2, 1, 1 } };
	EXPECT_EQ(enc.encode(r).error(), EncodeError::BadValue);
	r.model->residual = { { kPoints, 1, 1 } };
	EXPECT_EQ(enc.encode(r).error(), EncodeError::BadValue);
}

TEST(KeyframeModel, DecoderRefusals)
{
	LinearSynthesis synth;
	KeyframeDecoder dec(kPoints);
	CodedKeyframe intra = codeModel(modelRecord(3, { 1, 1, 1, 1, 1 }), nullptr);
	/* No synthesis, or a model it lacks. */
	EXPECT_EQ(dec.decode(KeyframeMessage{ kPoints, { intra } }).error(), DecodeError::UnknownModel);
	CodedKeyframe other = intra;
	other.modelTag = 2;
	EXPECT_EQ(dec.decode(KeyframeMessage{ kPoints, { other } }, &synth).error(), DecodeError::UnknownModel);
	/* A reference it lacks, or one held without codes. */
	CodedKeyframe pred = codeModel(modelRecord(9, { 1, 1, 2, 2, 1 }), nullptr);
	pred.coding = KeyframeCoding::ModelPredictive;
	pred.reference = 8;
	EXPECT_EQ(dec.decode(KeyframeMessage{ kPoints, { pred } }, &synth).error(), DecodeError::MissingReference);
	ASSERT_TRUE(dec.decode(KeyframeMessage{ kPoints, { codeIntra(KeyframeRecord{ 8, std::vector<int32_t>(8, 0) }) } }));
	EXPECT_EQ(dec.decode(KeyframeMessage{ kPoints, { pred } }, &synth).error(), DecodeError::MissingReference);
	/* A residual that leaves the coordinate range. */
	CodedKeyframe far = codeModel(modelRecord(20, { 0, 0, kCoordMax, 0, 0 }), nullptr);
	far.model.residual = { { 0, 1, 0 } };
	EXPECT_EQ(dec.decode(KeyframeMessage{ kPoints, { far } }, &synth).error(), DecodeError::BadValue);
	/* A residual index past the points. */
	CodedKeyframe idx = codeModel(modelRecord(21, { 0, 0, 0, 0, 0 }), nullptr);
	idx.model.residual = { { kPoints, 1, 0 } };
	EXPECT_EQ(dec.decode(KeyframeMessage{ kPoints, { idx } }, &synth).error(), DecodeError::BadValue);
	/* A code sum past 32 bits. */
	ASSERT_TRUE(dec.decode(KeyframeMessage{ kPoints, { codeModel(modelRecord(30, { 0, 0, 0, 0, INT32_MAX - 1 }), nullptr) } }, &synth));
	CodedKeyframe wrap = codeModel(modelRecord(31, { 0, 0, 0, 0, 0 }), nullptr);
	wrap.coding = KeyframeCoding::ModelPredictive;
	wrap.reference = 30;
	wrap.model.coefficients = { 5 };
	EXPECT_EQ(dec.decode(KeyframeMessage{ kPoints, { wrap } }, &synth).error(), DecodeError::BadValue);
}

} /* namespace */
} /* namespace facewire::protocol */
