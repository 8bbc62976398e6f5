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
