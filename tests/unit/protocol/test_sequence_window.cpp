/* SPDX-License-Identifier: MIT */
/* SequenceWindow: duplicates, late arrivals, window edges, wrap-around and loss counts. */
#include <gtest/gtest.h>

#include "facewire/protocol/sequence_window.h"

using namespace facewire::protocol;

TEST(SequenceWindow, ClassifiesAndCountsLoss)
{
	SequenceWindow w(8, 100);
	EXPECT_EQ(w.accept(10), SequenceVerdict::Ahead);
	EXPECT_EQ(w.accept(10), SequenceVerdict::Duplicate);
	EXPECT_EQ(w.accept(13), SequenceVerdict::Ahead);
	EXPECT_EQ(w.lost(), 2u); /* 11 and 12, so far */
	EXPECT_EQ(w.accept(11), SequenceVerdict::Late);
	EXPECT_EQ(w.accept(11), SequenceVerdict::Duplicate);
	EXPECT_EQ(w.lost(), 1u);
	/* Before the anchor, within the window: accepted once. */
	EXPECT_EQ(w.accept(8), SequenceVerdict::Late);
	EXPECT_EQ(w.accept(8), SequenceVerdict::Duplicate);
	EXPECT_EQ(w.accept(5), SequenceVerdict::TooOld);
	EXPECT_EQ(w.accept(200), SequenceVerdict::TooFar);
	EXPECT_EQ(w.newest(), 13u);
	/* Sliding past 9 and 12 (never seen) counts them for good. */
	EXPECT_EQ(w.accept(30), SequenceVerdict::Ahead);
	EXPECT_EQ(w.accept(12), SequenceVerdict::TooOld);
	EXPECT_EQ(w.lost(), 2u + (30 - 13 - 1));
}

TEST(SequenceWindow, WrapsModulo32Bits)
{
	SequenceWindow w(16, 100);
	EXPECT_EQ(w.accept(0xfffffffeu), SequenceVerdict::Ahead);
	EXPECT_EQ(w.accept(1), SequenceVerdict::Ahead);
	EXPECT_EQ(w.accept(0xffffffffu), SequenceVerdict::Late);
	EXPECT_EQ(w.accept(0), SequenceVerdict::Late);
	EXPECT_EQ(w.accept(0), SequenceVerdict::Duplicate);
	EXPECT_EQ(w.lost(), 0u);
	w.reset();
	EXPECT_FALSE(w.anchored());
	EXPECT_EQ(w.accept(0), SequenceVerdict::Ahead);
}
