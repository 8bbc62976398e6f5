/* SPDX-License-Identifier: MIT */
/* The sender's shape model stage on synthetic faces whose motions are known. */
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "facewire/common/quantization.h"
#include "facewire/protocol/shape_model_object.h"
#include "facewire/sender/shape_model_coder.h"

namespace facewire::sender {
namespace {

constexpr uint16_t kStep = 512; /* half a pixel */

/* A face-sized cloud of 70 points that opens its "mouth" (points 48..67) by `open` and raises its "brows" (17..26) by `brow`. */
common::FeatureVector face(float open, float brow, float tx, float ty, float scale, std::mt19937 &noise, float jitter)
{
	std::normal_distribution<float> n(0.0f, jitter);
	common::FeatureVector f{};
	for (std::size_t i = 0; i < common::kFeaturePointCount; i++) {
		const float t = static_cast<float>(i) * 0.0898f * 3.0f;
		float x = 60.0f * std::cos(t) + 7.0f * std::sin(3.1f * t);
		float y = 75.0f * std::sin(t) + 5.0f * std::cos(2.3f * t);
		if (i >= 48 && i < 68)
			y += open * (i % 2 ? 1.0f : -1.0f);
		if (i >= 17 && i < 27)
			y -= brow;
		f[i] = { tx + scale * x + n(noise), ty + scale * y + n(noise) };
	}
	return f;
}

std::vector<common::FeatureVector> talk(std::size_t count, uint32_t seed, float jitter = 0.05f)
{
	std::mt19937 g(seed);
	std::vector<common::FeatureVector> out;
	for (std::size_t k = 0; k < count; k++) {
		const float s = static_cast<float>(k);
		out.push_back(face(6.0f * std::sin(0.7f * s), 3.0f * std::sin(0.31f * s + 1.0f), 320.0f + 10.0f * std::sin(0.05f * s),
				   240.0f + 4.0f * std::cos(0.07f * s), 1.0f + 0.05f * std::sin(0.03f * s), g, jitter));
	}
	return out;
}

ShapeModelCoderConfig smallConfig()
{
	ShapeModelCoderConfig c;
	c.learnAfter = 24;
	c.modes = 4;
	return c;
}

TEST(ShapeModelCoder, LearnsOnceEnoughKeyframesCame)
{
	ShapeModelCoder coder(smallConfig(), kStep);
	const auto frames = talk(40, 1);
	std::optional<LearnedShapeModel> learned;
	std::size_t at = 0;
	for (std::size_t i = 0; i < frames.size() && !learned; i++) {
		learned = coder.observe(frames[i]);
		at = i + 1;
	}
	ASSERT_TRUE(learned);
	EXPECT_EQ(at, 24u);
	EXPECT_EQ(learned->id, 1);
	EXPECT_EQ(coder.currentId(), 1);
	auto object = protocol::decodeShapeModelObject(learned->object);
	ASSERT_TRUE(object);
	EXPECT_EQ(object->modes.size(), 4u);
	EXPECT_EQ(object->priors, learned->priors);
	EXPECT_EQ(object->modeBits, 10);
}

TEST(ShapeModelCoder, CodesStayWithinTheBoundAndResidualPointsAreExact)
{
	ShapeModelCoder coder(smallConfig(), kStep);
	const auto frames = talk(60, 2);
	uint8_t id = 0;
	for (std::size_t i = 0; i < 30; i++)
		if (auto m = coder.observe(frames[i]))
			id = m->id;
	ASSERT_NE(id, 0);
	std::size_t withResidual = 0;
	for (std::size_t i = 30; i < frames.size(); i++) {
		const protocol::KeyframeRecord r = coder.code(static_cast<uint32_t>(i), frames[i], id);
		ASSERT_TRUE(r.model) << i;
		EXPECT_EQ(r.model->tag, id % protocol::kModelTags);
		EXPECT_EQ(r.model->codes.size(), 4u + 4u);
		const std::vector<int32_t> measured = common::quantise(frames[i], kStep / 1024.0f);
		ASSERT_EQ(r.coords.size(), measured.size());
		for (std::size_t c = 0; c < measured.size(); c++)
			EXPECT_LE(std::abs(r.coords[c] - measured[c]) * 0.5f, 1.5f) << i << " " << c;
		for (const protocol::ResidualPoint &p : r.model->residual) {
			EXPECT_EQ(r.coords[2 * p.index], measured[2 * p.index]);
			EXPECT_EQ(r.coords[2 * p.index + 1], measured[2 * p.index + 1]);
		}
		withResidual += !r.model->residual.empty();
	}
	/* The motions are the model's own: residuals are the exception. */
	EXPECT_LT(withResidual, 6u);
	EXPECT_EQ(coder.stats().modelRecords, 30u);
}

TEST(ShapeModelCoder, AMotionTheModelNeverSawBringsANewModel)
{
	ShapeModelCoderConfig cfg = smallConfig();
	cfg.modes = 2;
	cfg.relearnMinNew = 24;
	cfg.relearnWindow = 12;
	ShapeModelCoder coder(cfg, kStep);
	std::mt19937 g(3);
	uint8_t id = 0;
	/* First seconds: the mouth only. */
	for (int k = 0; k < 24; k++)
		if (auto m = coder.observe(face(6.0f * std::sin(0.7f * k), 0, 300, 200, 1, g, 0.05f)))
			id = m->id;
	ASSERT_EQ(id, 1);
	/* Then a head that leans its face (a motion outside the two modes): residuals, and a new model. */
	std::optional<LearnedShapeModel> next;
	for (int k = 0; k < 80 && !next; k++) {
		common::FeatureVector f = face(6.0f * std::sin(0.7f * k), 8.0f * std::sin(0.4f * k), 300, 200, 1, g, 0.05f);
		for (std::size_t i = 0; i < 17; i++)
			f[i].x += 6.0f * std::cos(0.9f * k);
		(void)coder.code(static_cast<uint32_t>(100 + k), f, id);
		next = coder.observe(f);
	}
	ASSERT_TRUE(next);
	EXPECT_EQ(next->id, 2);
	EXPECT_GT(coder.stats().residualRecords, 6u);
	/* The previous model still codes (records in flight), a forgotten one does not. */
	EXPECT_TRUE(coder.code(500, face(0, 0, 300, 200, 1, g, 0.0f), 1).model);
	EXPECT_FALSE(coder.code(501, face(0, 0, 300, 200, 1, g, 0.0f), 7).model);
}

TEST(ShapeModelCoder, NonFinitePointsAreNotLearnedFrom)
{
	ShapeModelCoder coder(smallConfig(), kStep);
	auto frames = talk(30, 4);
	frames[3][5].x = NAN;
	std::optional<LearnedShapeModel> learned;
	std::size_t at = 0;
	for (std::size_t i = 0; i < frames.size() && !learned; i++) {
		learned = coder.observe(frames[i]);
		at = i + 1;
	}
	ASSERT_TRUE(learned);
	EXPECT_EQ(at, 25u);
}

} /* namespace */
} /* namespace facewire::sender */

#include "../protocol/real_keyframes.h"

namespace facewire::sender {
namespace {

/*
 * 48 real keyframes of talk_d3: a model that has seen them codes them with
 * a residual for a point now and then (docs/shape-model.md, in-sample).
 */
TEST(ShapeModelCoder, RealKeyframesTheModelHasSeenNeedFewResiduals)
{
	ShapeModelCoderConfig cfg;
	cfg.learnAfter = protocol::testing::kRealKeyframeCount;
	ShapeModelCoder coder(cfg, 1024);
	std::vector<common::FeatureVector> frames;
	for (const auto &k : protocol::testing::kRealKeyframes) {
		common::FeatureVector f{};
		for (std::size_t i = 0; i < common::kFeaturePointCount; i++)
			f[i] = { static_cast<float>(k[1 + 2 * i]), static_cast<float>(k[2 + 2 * i]) };
		frames.push_back(f);
	}
	std::optional<LearnedShapeModel> m;
	for (const auto &f : frames)
		if (auto l = coder.observe(f))
			m = l;
	ASSERT_TRUE(m);
	EXPECT_EQ(m->trainingFrames, frames.size());
	std::size_t points = 0, records = 0;
	for (std::size_t i = 0; i < frames.size(); i++) {
		auto r = coder.code(static_cast<uint32_t>(i), frames[i], m->id);
		ASSERT_TRUE(r.model);
		points += r.model->residual.size();
		records += !r.model->residual.empty();
	}
	EXPECT_LT(points, 48u);
	EXPECT_LT(records, 24u);
}

} /* namespace */
} /* namespace facewire::sender */
