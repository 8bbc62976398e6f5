/* SPDX-License-Identifier: MIT */
/* Replay window: duplicates, age, reordering, wrap-around, and the bounded tracker. */
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "facewire/protocol/replay_window.h"

using namespace facewire::protocol;

namespace {

TEST(ReplayWindow, DuplicateRejectedAfterTheFirst)
{
	ReplayWindow w;
	EXPECT_TRUE(w.empty());
	EXPECT_TRUE(w.accept(42));
	EXPECT_FALSE(w.empty());
	EXPECT_FALSE(w.accept(42));
	EXPECT_TRUE(w.accept(43));
	EXPECT_FALSE(w.accept(43));
	EXPECT_FALSE(w.accept(42));
}

TEST(ReplayWindow, InWindowReorderingAccepted)
{
	ReplayWindow w;
	for (uint32_t s : { 100u, 95u, 99u, 97u, 101u, 96u, 98u })
		EXPECT_TRUE(w.accept(s)) << s;
	for (uint32_t s : { 95u, 96u, 97u, 98u, 99u, 100u, 101u })
		EXPECT_FALSE(w.accept(s)) << s;
	EXPECT_EQ(w.highest(), 101u);
}

TEST(ReplayWindow, OlderThanTheWindowRejected)
{
	ReplayWindow w;
	EXPECT_TRUE(w.accept(1000));
	EXPECT_FALSE(w.accept(1000 - ReplayWindow::kSize));
	EXPECT_TRUE(w.accept(1000 - ReplayWindow::kSize + 1));
	EXPECT_FALSE(w.accept(0));
	/* A jump ahead forgets everything behind the new window. */
	EXPECT_TRUE(w.accept(5000));
	EXPECT_FALSE(w.accept(1001));
	EXPECT_TRUE(w.accept(4999));
}

TEST(ReplayWindow, WrapsModulo2To32)
{
	ReplayWindow w;
	EXPECT_TRUE(w.accept(0xfffffff0u));
	EXPECT_TRUE(w.accept(5));	/* 21 ahead, across the wrap */
	EXPECT_EQ(w.highest(), 5u);
	EXPECT_TRUE(w.accept(0xfffffff8u));
	EXPECT_FALSE(w.accept(0xfffffff0u));
	EXPECT_TRUE(w.accept(0));
	/* Half the sequence space away is behind, hence far too old. */
	EXPECT_FALSE(w.accept(5 + 0x80000000u));
}

/* Against a plain model: highest seen, and the set of seen numbers within kSize. */
TEST(ReplayWindow, MatchesAReferenceModelOnRandomTraffic)
{
	std::mt19937 rng(7);
	for (int run = 0; run < 20; run++) {
		ReplayWindow w;
		std::set<int64_t> seen;
		int64_t highest = -1;
		int64_t base = 1000;
		for (int i = 0; i < 3000; i++) {
			/* Mostly forward, with reordering, duplicates and jumps over word boundaries. */
			const int step = std::uniform_int_distribution<int>(-140, 70)(rng);
			base += (i % 97 == 0) ? std::uniform_int_distribution<int>(60, 200)(rng) : 1;
			const int64_t s = std::max<int64_t>(0, base + step);
			bool expect;
			if (highest < 0 || s > highest)
				expect = true;
			else
				expect = highest - s < ReplayWindow::kSize && !seen.count(s);
			ASSERT_EQ(w.accept(static_cast<uint32_t>(s)), expect) << "run " << run << " i " << i << " s " << s;
			if (expect) {
				seen.insert(s);
				highest = std::max(highest, s);
			}
		}
	}
}

TEST(ReplayTracker, KeepsStreamsApart)
{
	ReplayTracker t;
	EXPECT_TRUE(t.accept(0, 1, 10));
	EXPECT_TRUE(t.accept(0, 2, 10));	/* another session */
	EXPECT_TRUE(t.accept(7, 1, 10));	/* another endpoint */
	EXPECT_FALSE(t.accept(0, 1, 10));
	EXPECT_FALSE(t.accept(7, 1, 10));
	EXPECT_EQ(t.size(), 3u);
}

TEST(ReplayTracker, BoundedWithLeastRecentlyUsedEviction)
{
	ReplayTracker t(4);
	for (uint32_t s = 1; s <= 4; s++)
		EXPECT_TRUE(t.accept(0, s, 0));
	/* Session 1 is used again, so session 2 is now the oldest. */
	EXPECT_TRUE(t.accept(0, 1, 1));
	EXPECT_TRUE(t.accept(0, 5, 0));
	EXPECT_EQ(t.size(), 4u);
	EXPECT_EQ(t.evictions(), 1u);
	EXPECT_FALSE(t.accept(0, 1, 1));	/* still tracked */
	EXPECT_FALSE(t.accept(0, 3, 0));
	/* Session 2 was forgotten: the documented cost of a bound. */
	EXPECT_TRUE(t.accept(0, 2, 0));
	for (uint32_t s = 100; s < 1100; s++)
		(void)t.accept(0, s, 0);
	EXPECT_EQ(t.size(), 4u);
}

} /* namespace */
