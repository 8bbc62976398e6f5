/* SPDX-License-Identifier: MIT */
/* ShapeModelStore: object -> fixed-point model, and a synthesis whose answer is worked out by hand. */
#include <gtest/gtest.h>

#include <vector>

#include "facewire/receiver/shape_model_store.h"

using namespace facewire;
using protocol::DecodeError;
using protocol::ShapeModelObject;

namespace {

constexpr int kDims = static_cast<int>(common::kShapeDims);

/*
 * K = 1. poseScaleStep 1024 (4 px per model-frame unit per step), so a = 256
 * steps is 1024 px per unit: a mean value m (2^-15 units) lands at m * 32 /
 * 1024 px. The mode has step 2^15 * 2^-20 = 1/32 unit, so c0 = 1 adds mode
 * value v (2^-15 units) * 1/32 * 1024 px = v / 1024 px. translationStep 1024:
 * tx codes are px.
 */
ShapeModelObject handModel()
{
	ShapeModelObject o;
	o.pointCount = 70;
	o.mean.resize(kDims);
	std::vector<int16_t> mode(kDims);
	for (int j = 0; j < kDims; j++) {
		o.mean[j] = static_cast<int16_t>(j % 2 == 0 ? 16 * (j / 2) : -16 * (j / 2));
		mode[j] = static_cast<int16_t>(512 * (j % 3));
	}
	o.modes = { mode };
	o.coefficientSteps = { 32768 };
	o.sd = { 100 };
	o.poseScaleStep = 1024;
	o.translationStep = 1024;
	o.priors.coefficients.resize(1);
	return o;
}

} /* namespace */

TEST(ShapeModelStore, SynthesisHasTheHandWorkedAnswer)
{
	receiver::ShapeModelStore store;
	ASSERT_TRUE(store.load(1, handModel(), 512));
	EXPECT_TRUE(store.holds(1));
	const std::vector<int32_t> codes = { 256, 0, 10, -5, 1 };
	auto got = store.synthesise(1, codes);
	ASSERT_TRUE(got);
	ASSERT_EQ(got->size(), static_cast<std::size_t>(kDims));
	for (int i = 0; i < kDims / 2; i++) {
		/* In 1/1024 px: mean * 32 + mode + t * 1024; in steps of 512 that is exact. */
		const int32_t x = 16 * i * 32 + 512 * ((2 * i) % 3) + 10 * 1024;
		const int32_t y = -16 * i * 32 + 512 * ((2 * i + 1) % 3) - 5 * 1024;
		EXPECT_EQ((*got)[2 * i], x / 512) << i;
		EXPECT_EQ((*got)[2 * i + 1], y / 512) << i;
	}
	/* The same codes as common's own synthesis and rounding give. */
	auto model = receiver::toQuantisedShapeModel(handModel());
	ASSERT_TRUE(model);
	common::QuantisedShape s{ 256, 0, 10, -5, { 1 } };
	auto coords = common::synthesiseQuantisedCoords(*model, s);
	ASSERT_TRUE(coords);
	EXPECT_EQ(*got, *common::toCoordinateCodes(*coords, 512));
}

TEST(ShapeModelStore, RotationByBTurnsThePoints)
{
	receiver::ShapeModelStore store;
	ASSERT_TRUE(store.load(2, handModel(), 1024));
	/*
	 * a = 0, b = 256: x' = -y, y' = x (1024 px per unit), no mode, no
	 * translation: both 512 i / 1024 px, in steps of 1024 i / 2, halves
	 * rounded away from zero.
	 */
	auto got = store.synthesise(2, std::vector<int32_t>{ 0, 256, 0, 0, 0 });
	ASSERT_TRUE(got);
	for (int i = 0; i < kDims / 2; i++) {
		EXPECT_EQ((*got)[2 * i], (i + 1) / 2) << i;
		EXPECT_EQ((*got)[2 * i + 1], (i + 1) / 2) << i;
	}
}

TEST(ShapeModelStore, ErrorsMapToUnknownModelAndBadValue)
{
	receiver::ShapeModelStore store;
	const std::vector<int32_t> codes = { 256, 0, 0, 0, 1 };
	EXPECT_EQ(store.synthesise(1, codes).error(), DecodeError::UnknownModel);
	ASSERT_TRUE(store.load(1, handModel(), 512));
	EXPECT_EQ(store.synthesise(0, codes).error(), DecodeError::UnknownModel);
	EXPECT_EQ(store.synthesise(7, codes).error(), DecodeError::UnknownModel);
	/* 4 + K codes, no other count. */
	EXPECT_EQ(store.synthesise(1, std::vector<int32_t>{ 256, 0, 0, 0 }).error(), DecodeError::BadValue);
	EXPECT_EQ(store.synthesise(1, std::vector<int32_t>{ 256, 0, 0, 0, 1, 1 }).error(), DecodeError::BadValue);
	/* A translation past common's coordinate range. */
	EXPECT_EQ(store.synthesise(1, std::vector<int32_t>{ 256, 0, common::kMaxTranslationCode + 1, 0, 0 }).error(),
		  DecodeError::BadValue);
	store.clear();
	EXPECT_FALSE(store.holds(1));
	EXPECT_EQ(store.synthesise(1, codes).error(), DecodeError::UnknownModel);
}

TEST(ShapeModelStore, RefusesWhatIsNotAModelOfTheScheme)
{
	receiver::ShapeModelStore store;
	ShapeModelObject fewer = handModel();
	fewer.pointCount = 68;
	fewer.mean.resize(136);
	fewer.modes[0].resize(136);
	EXPECT_FALSE(receiver::toQuantisedShapeModel(fewer));
	EXPECT_FALSE(store.load(1, fewer, 512));

	ShapeModelObject many = handModel();
	for (std::size_t k = 1; k <= common::kMaxShapeModes; k++) {
		many.modes.push_back(many.modes[0]);
		many.coefficientSteps.push_back(1);
		many.sd.push_back(0);
	}
	EXPECT_FALSE(receiver::toQuantisedShapeModel(many));

	ShapeModelObject steps = handModel();
	steps.coefficientSteps.push_back(1);
	EXPECT_FALSE(receiver::toQuantisedShapeModel(steps));

	/* A refused load empties the tag: what held it was replaced. */
	ASSERT_TRUE(store.load(3, handModel(), 512));
	EXPECT_FALSE(store.load(3, many, 512));
	EXPECT_FALSE(store.holds(3));
	EXPECT_FALSE(store.load(3, handModel(), 0));
	EXPECT_FALSE(store.load(4, handModel(), 512));
}
