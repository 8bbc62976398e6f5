/* SPDX-License-Identifier: MIT */
/* The eleven criteria on hand-placed points. */
#include <gtest/gtest.h>

#include "facewire/common/criteria.h"

using namespace facewire::common;

namespace {

/* A level face: eyes at y = 100, brows at y = 80, mouth at y = 200. */
FeatureVector levelFace()
{
	FeatureVector fv{};
	for (auto &p : fv)
		p = Point(150.0f, 150.0f);
	/* Image-left eye 36..41: corners at x 100 and 130, lids at y 95 / 105. */
	fv[36] = { 100, 100 }; fv[37] = { 110, 95 }; fv[38] = { 120, 95 };
	fv[39] = { 130, 100 }; fv[40] = { 120, 105 }; fv[41] = { 110, 105 };
	/* Image-right eye 42..47: corners at x 170 and 200. */
	fv[42] = { 170, 100 }; fv[43] = { 180, 95 }; fv[44] = { 190, 95 };
	fv[45] = { 200, 100 }; fv[46] = { 190, 105 }; fv[47] = { 180, 105 };
	fv[18] = { 105, 80 }; fv[19] = { 115, 80 }; fv[20] = { 125, 80 };
	fv[23] = { 175, 80 }; fv[24] = { 185, 80 }; fv[25] = { 195, 80 };
	fv[kIrisLeft] = { 115, 100 };
	fv[kIrisRight] = { 186, 101 };
	fv[48] = { 120, 200 }; fv[54] = { 180, 200 };
	fv[62] = { 150, 195 }; fv[66] = { 150, 207 };
	fv[31] = { 140, 150 }; fv[35] = { 160, 150 };
	return fv;
}

} /* namespace */

TEST(Criteria, HandPlacedDistances)
{
	const Criteria c = computeCriteria(levelFace());
	EXPECT_FLOAT_EQ(c[0], 15.0f);  /* (115,95) to (115,80) */
	EXPECT_FLOAT_EQ(c[1], 15.0f);  /* (185,95) to (185,80) */
	EXPECT_FLOAT_EQ(c[2], 10.0f);  /* lids 95 to 105 */
	EXPECT_FLOAT_EQ(c[3], 10.0f);
	EXPECT_FLOAT_EQ(c[4], 15.0f);  /* iris (115,100) to corner (100,100) */
	EXPECT_NEAR(c[5], std::hypot(16.0f, 1.0f), 1e-4);  /* (186,101) to (170,100) */
	EXPECT_FLOAT_EQ(c[6], 5.0f);   /* iris to lower lid mean (115,105) */
	EXPECT_NEAR(c[7], std::hypot(1.0f, 4.0f), 1e-4);   /* (186,101) to (185,105) */
	EXPECT_FLOAT_EQ(c[8], 12.0f);
	EXPECT_FLOAT_EQ(c[9], 60.0f);
	EXPECT_FLOAT_EQ(c[10], 50.0f); /* nostrils y 150, eye midline y 100 */
}

TEST(Criteria, InvariantToTranslationAndRotation)
{
	const FeatureVector base = levelFace();
	FeatureVector moved;
	const float a = 0.3f, ca = std::cos(a), sa = std::sin(a);
	for (std::size_t i = 0; i < base.size(); ++i)
		moved[i] = Point(ca * base[i].x - sa * base[i].y + 40.0f,
				 sa * base[i].x + ca * base[i].y - 25.0f);
	const Criteria c0 = computeCriteria(base), c1 = computeCriteria(moved);
	for (std::size_t j = 0; j < kCriteriaCount; ++j)
		EXPECT_NEAR(c0[j], c1[j], 1e-3) << "criterion " << j + 1;
}

TEST(Criteria, MouthOpeningMovesOnlyMouthCriteria)
{
	FeatureVector fv = levelFace();
	const Criteria before = computeCriteria(fv);
	fv[66].y += 8.0f;
	const Criteria after = computeCriteria(fv);
	for (std::size_t j = 0; j < kCriteriaCount; ++j) {
		if (j == 8)
			EXPECT_FLOAT_EQ(after[j] - before[j], 8.0f);
		else
			EXPECT_FLOAT_EQ(after[j], before[j]) << "criterion " << j + 1;
	}
}
