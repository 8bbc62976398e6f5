/* SPDX-License-Identifier: MIT */
/* The rate sweep's pure pieces: which variant a system sends, the rate list, the ladder. */
#include <cmath>

#include <gtest/gtest.h>

#include "rate_sweep.h"

using namespace facewire::tools;

TEST(RateSweep, ChoosesTheBestPsnrWithinTheBudget)
{
	/* 8 kbit/s: 8.7 is within 10%, 9.0 is not however good it looks. */
	const std::vector<SweepCandidate> c = {
		{ 7.0, 28.0, true }, { 8.7, 30.0, true }, { 9.0, 35.0, true }, { 5.0, 26.0, true },
	};
	EXPECT_EQ(chooseVariant(c, 8.0), 1);
}

TEST(RateSweep, UnscoredVariantsAreNotChosenWhenOneFits)
{
	const std::vector<SweepCandidate> c = { { 2.0, 0.0, false }, { 3.0, 25.0, true } };
	EXPECT_EQ(chooseVariant(c, 4.0), 1);
}

TEST(RateSweep, NothingFitsTakesTheCheapest)
{
	const std::vector<SweepCandidate> c = { { 12.0, 0.0, false }, { 5.0, 0.0, false }, { 9.0, 0.0, false } };
	EXPECT_EQ(chooseVariant(c, 2.0), 1);
	EXPECT_EQ(chooseVariant({}, 2.0), -1);
}

TEST(RateSweep, ParsesRates)
{
	auto r = parseRates("2,4,8,16,32");
	ASSERT_TRUE(r);
	EXPECT_EQ(*r, (std::vector<double>{ 2, 4, 8, 16, 32 }));
	auto half = parseRates("0.5");
	ASSERT_TRUE(half);
	EXPECT_DOUBLE_EQ(half->front(), 0.5);
	for (const char *bad : { "", "2,,4", "2,x", "-1", "0", "4kbps", "nan" })
		EXPECT_FALSE(parseRates(bad)) << bad;
}

TEST(RateSweep, LadderStartsAtThePaperSettingsAndOnlyGetsCheaper)
{
	const auto l = facewireLadder();
	ASSERT_FALSE(l.empty());
	EXPECT_EQ(l.front().lookahead, 5);
	EXPECT_FLOAT_EQ(l.front().threshold, 4.0f);
	EXPECT_FLOAT_EQ(l.front().quantStep, 1.0f);
	for (std::size_t i = 1; i < l.size(); ++i) {
		EXPECT_GE(l[i].lookahead, l[i - 1].lookahead);
		EXPECT_GE(l[i].threshold, l[i - 1].threshold);
		EXPECT_GE(l[i].quantStep, l[i - 1].quantStep);
	}
}
