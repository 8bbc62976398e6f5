/* SPDX-License-Identifier: MIT */
/* Playout: every frame once, in order, on the sender's clock, never stalled by loss. */
#include <gtest/gtest.h>

#include "facewire/receiver/playout.h"

using namespace facewire::receiver;
using namespace std::chrono_literals;

namespace {

const PlayoutTime t0{ std::chrono::seconds(1000) };

PlayoutConfig config()
{
	PlayoutConfig c;
	c.fps = 25.0; /* 40 ms a frame */
	c.delay = 200ms;
	c.idleStop = 1s;
	return c;
}

} /* namespace */

TEST(Playout, NothingBeforeTheFirstKeyframe)
{
	Playout p(config());
	EXPECT_TRUE(p.due(t0 + 10s).empty());
	EXPECT_FALSE(p.nextDue());
}

TEST(Playout, FramesFallDueOnTheSendersClockPlusDelay)
{
	Playout p(config());
	p.onKeyframe(0, t0);
	EXPECT_TRUE(p.due(t0 + 199ms).empty());
	EXPECT_EQ(p.due(t0 + 200ms), (std::vector<int64_t>{ 0 }));
	p.onKeyframe(5, t0 + 200ms);
	/* Frames 1..3 are due at 240, 280, 320 ms. */
	EXPECT_EQ(p.due(t0 + 330ms), (std::vector<int64_t>{ 1, 2, 3 }));
	EXPECT_EQ(*p.nextDue(), t0 + 360ms);
}

TEST(Playout, ALateCallCatchesUpWithoutSkipping)
{
	Playout p(config());
	p.onKeyframe(0, t0);
	p.onKeyframe(4, t0 + 160ms);
	const auto frames = p.due(t0 + 400ms);
	EXPECT_EQ(frames, (std::vector<int64_t>{ 0, 1, 2, 3, 4, 5 }));
	EXPECT_TRUE(p.due(t0 + 400ms).empty()); /* each once */
}

TEST(Playout, EarliestArrivalAnchorsTheClock)
{
	Playout p(config());
	p.onKeyframe(10, t0 + 500ms); /* a late first datagram: anchor t0 + 100 ms */
	p.onKeyframe(12, t0 + 480ms); /* frame 12 arrived 'early': anchor t0 */
	EXPECT_EQ(p.nextFrame(), 10);
	EXPECT_EQ(*p.nextDue(), t0 + 400ms + 200ms);
}

TEST(Playout, LostKeyframesDoNotStallAndSilenceStopsTheClock)
{
	Playout p(config());
	p.onKeyframe(0, t0);
	/* Nothing else arrives: frames keep falling due until idleStop. */
	const auto frames = p.due(t0 + 10s);
	ASSERT_FALSE(frames.empty());
	EXPECT_EQ(frames.front(), 0);
	/* 1 s idle + 200 ms delay after the last arrival: frames 0..25. */
	EXPECT_EQ(frames.back(), 25);
	EXPECT_FALSE(p.nextDue());
	/* A keyframe later on restarts it where it stopped (the gap is within maxBacklog). */
	p.onKeyframe(200, t0 + 8s);
	const auto more = p.due(t0 + 8s);
	ASSERT_FALSE(more.empty());
	EXPECT_EQ(more.front(), 26);
	EXPECT_EQ(p.skipped(), 0u);
}

TEST(Playout, ABacklogBeyondMaxBacklogIsSkippedAndCountedNotWalked)
{
	Playout p(config());
	p.onKeyframe(0, t0);
	EXPECT_EQ(p.due(t0 + 200ms), (std::vector<int64_t>{ 0 }));
	/* One keyframe two billion frames on (issue 8, item 3): no walk to it, no allocation for it. */
	p.onKeyframe(2'000'000'000, t0 + 300ms);
	const auto burst = p.due(t0 + 300ms, INT64_MAX, 16);
	ASSERT_EQ(burst.size(), 16u);
	/* Skipped to 10 s (250 frames) short of the newest due; the rest comes 16 a call. */
	EXPECT_GT(p.skipped(), 1'000'000'000u);
	EXPECT_EQ(burst.back() - burst.front(), 15);
	const auto next = p.due(t0 + 300ms, INT64_MAX, 16);
	ASSERT_EQ(next.size(), 16u);
	EXPECT_EQ(next.front(), burst.back() + 1);
}

TEST(Playout, MaxCountSpreadsABacklogOverCalls)
{
	Playout p(config());
	p.onKeyframe(0, t0);
	p.onKeyframe(124, t0 + 5s);
	/* 125 frames due at once (a texture that came late), 16 a call, in order, none lost. */
	std::vector<int64_t> all;
	for (int i = 0; i < 10; i++) {
		auto f = p.due(t0 + 5s + 200ms, 124, 16);
		all.insert(all.end(), f.begin(), f.end());
	}
	ASSERT_EQ(all.size(), 125u);
	for (std::size_t i = 0; i < all.size(); i++)
		EXPECT_EQ(all[i], static_cast<int64_t>(i));
	EXPECT_EQ(p.skipped(), 0u);
}

TEST(Playout, ResetStartsOver)
{
	Playout p(config());
	p.onKeyframe(0, t0);
	p.due(t0 + 1s);
	p.reset();
	EXPECT_EQ(p.nextFrame(), -1);
	p.onKeyframe(7, t0 + 2s);
	EXPECT_EQ(p.due(t0 + 2s + 200ms), (std::vector<int64_t>{ 7 }));
}

TEST(Playout, NothingBeyondTheCallersHorizon)
{
	Playout p(config());
	p.onKeyframe(0, t0);
	EXPECT_EQ(p.due(t0 + 10s, 2), (std::vector<int64_t>{ 0, 1, 2 }));
	/* The horizon moves on (a keyframe arrived): the waiting frames come out, in order. */
	EXPECT_EQ(p.due(t0 + 10s, 4), (std::vector<int64_t>{ 3, 4 }));
}
