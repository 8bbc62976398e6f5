/* SPDX-License-Identifier: MIT */
/* The --selector / --max-error parser the daemon and the eval tool share. */
#include <gtest/gtest.h>

#include "facewire/sender/stream_settings.h"

using namespace facewire;
using namespace facewire::sender;

TEST(StreamSettings, SelectorFlagsParseKindAndBound)
{
	StreamSettings s;
	s.quantStep = 0.5f;
	auto sel = selectorFromFlags(s, "error-bounded", "2%iod");
	ASSERT_TRUE(sel) << sel.error();
	EXPECT_EQ(sel->kind, common::SelectorKind::ErrorBounded);
	EXPECT_FLOAT_EQ(sel->maxError, 0.02f);
	EXPECT_EQ(sel->errorUnit, common::ThresholdMode::InterOcular);
	/* The selector must model the stream's own rounding. */
	EXPECT_FLOAT_EQ(sel->quantStep, 0.5f);
	EXPECT_EQ(sel->lookahead, s.selector.lookahead);

	sel = selectorFromFlags(s, "error-bounded", "1.25px");
	ASSERT_TRUE(sel);
	EXPECT_FLOAT_EQ(sel->maxError, 1.25f);
	EXPECT_EQ(sel->errorUnit, common::ThresholdMode::Pixels);
	sel = selectorFromFlags(s, "error-bounded", "3");
	ASSERT_TRUE(sel);
	EXPECT_FLOAT_EQ(sel->maxError, 3.0f);
	sel = selectorFromFlags(s, "even", "");
	ASSERT_TRUE(sel);
	EXPECT_EQ(sel->kind, common::SelectorKind::Even);
	EXPECT_STREQ(selectorKindName(sel->kind), "even");
	sel = selectorFromFlags(s, "paper", "");
	ASSERT_TRUE(sel);
	EXPECT_EQ(sel->kind, common::SelectorKind::Paper);
	EXPECT_FLOAT_EQ(sel->threshold, s.selector.threshold);
}

TEST(StreamSettings, SelectorFlagsRejectWhatTheyCannotRead)
{
	const StreamSettings s;
	for (const char *bad : { "0", "-1px", "1.5cm", "px", "2%%", "nan", "1.5 px", "inf" })
		EXPECT_FALSE(selectorFromFlags(s, "error-bounded", bad)) << bad;
	const auto r = selectorFromFlags(s, "adaptive", "");
	ASSERT_FALSE(r);
	EXPECT_NE(r.error().find("--selector"), std::string::npos);
}

TEST(StreamSettings, AutoTakesTheThinPointOnAThinLinkOnly)
{
	EXPECT_EQ(*operatingPointFromFlag("auto", 0), OperatingPoint::Paper);
	EXPECT_EQ(*operatingPointFromFlag("auto", 4), OperatingPoint::Thin);
	EXPECT_EQ(*operatingPointFromFlag("auto", kThinPointBelowKbps - 0.5), OperatingPoint::Thin);
	EXPECT_EQ(*operatingPointFromFlag("auto", kThinPointBelowKbps), OperatingPoint::Paper);
	EXPECT_EQ(*operatingPointFromFlag("auto", 64), OperatingPoint::Paper);
	EXPECT_EQ(*operatingPointFromFlag("thin", 0), OperatingPoint::Thin);
	EXPECT_EQ(*operatingPointFromFlag("paper", 4), OperatingPoint::Paper);
	const auto bad = operatingPointFromFlag("fast", 4);
	ASSERT_FALSE(bad);
	EXPECT_NE(bad.error().find("--operating-point"), std::string::npos);
	EXPECT_STREQ(operatingPointName(OperatingPoint::Thin), "thin");
}

TEST(StreamSettings, TheOperatingPointFillsOnlyWhatWasNotGiven)
{
	/* The paper's point is the defaults as they are. */
	{
		const StreamSettings defaults;
		StreamSettings s;
		std::string kind = "x", bound = "x";
		fillFromOperatingPoint(OperatingPoint::Paper, {}, s, kind, bound);
		EXPECT_EQ(s.selector.lookahead, defaults.selector.lookahead);
		EXPECT_FLOAT_EQ(s.quantStep, defaults.quantStep);
		EXPECT_FLOAT_EQ(s.coordTolerance, defaults.coordTolerance);
		EXPECT_EQ(kind, "paper");
		EXPECT_EQ(bound, "");
	}
	/* The thin one, and what it makes of the selector flags. */
	StreamSettings s;
	std::string kind, bound;
	fillFromOperatingPoint(OperatingPoint::Thin, {}, s, kind, bound);
	EXPECT_EQ(s.selector.lookahead, 7);
	EXPECT_FLOAT_EQ(s.quantStep, 1.5f);
	EXPECT_FLOAT_EQ(s.coordTolerance, 1.0f);
	auto sel = selectorFromFlags(s, kind, bound);
	ASSERT_TRUE(sel) << sel.error();
	EXPECT_EQ(sel->kind, common::SelectorKind::ErrorBounded);
	EXPECT_FLOAT_EQ(sel->maxError, 14.0f);
	EXPECT_EQ(sel->errorUnit, common::ThresholdMode::Pixels);
	EXPECT_FLOAT_EQ(sel->quantStep, 1.5f);
	/* Each flag given by hand keeps its value. */
	StreamSettings mine;
	mine.selector.lookahead = 9;
	mine.quantStep = 0.5f;
	mine.coordTolerance = 0.25f;
	std::string myKind = "even", myBound = "3px";
	GivenFlags all;
	all.lookahead = all.selector = all.maxError = all.quantStep = all.coordTolerance = true;
	fillFromOperatingPoint(OperatingPoint::Thin, all, mine, myKind, myBound);
	EXPECT_EQ(mine.selector.lookahead, 9);
	EXPECT_FLOAT_EQ(mine.quantStep, 0.5f);
	EXPECT_FLOAT_EQ(mine.coordTolerance, 0.25f);
	EXPECT_EQ(myKind, "even");
	EXPECT_EQ(myBound, "3px");
	/* One given, the rest from the point. */
	StreamSettings some;
	std::string someKind = "paper", someBound;
	GivenFlags selectorOnly;
	selectorOnly.selector = true;
	fillFromOperatingPoint(OperatingPoint::Thin, selectorOnly, some, someKind, someBound);
	EXPECT_EQ(someKind, "paper");
	EXPECT_EQ(some.selector.lookahead, 7);
	EXPECT_FLOAT_EQ(some.quantStep, 1.5f);
}
