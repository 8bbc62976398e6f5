/* SPDX-License-Identifier: MIT */
/* FrameClock: frame numbers from driver timestamps or sequence numbers, gaps kept, continuing across a restart. */
#include <gtest/gtest.h>

#include "facewire/sender/frame_clock.h"

using namespace facewire::sender;
using namespace std::chrono_literals;

namespace {

const FrameClock::TimePoint kT0 = FrameClock::TimePoint() + 1000s;

int64_t us(double sec)
{
	return static_cast<int64_t>(sec * 1e6);
}

} /* namespace */

TEST(FrameClock, TimestampsRelativeToTheFirstFrame)
{
	FrameClock c(30);
	const int64_t base = 123'456'789;
	FrameClock::Stamp s = c.stamp(base, 7, kT0);
	EXPECT_EQ(s.index, 0);
	EXPECT_DOUBLE_EQ(s.timestampSec, 0);
	s = c.stamp(base + us(1 / 30.0), 8, kT0);
	EXPECT_EQ(s.index, 1);
	/* Two frames lost upstream: a gap, not a renumbering. */
	s = c.stamp(base + us(4 / 30.0), 9, kT0);
	EXPECT_EQ(s.index, 4);
	EXPECT_NEAR(s.timestampSec, 4 / 30.0, 1e-6);
	EXPECT_EQ(c.skippedFrames(), 2);
}

TEST(FrameClock, JitterNeitherRepeatsNorSkips)
{
	FrameClock c(30);
	const double jitter[] = { 0, 0.004, -0.004, 0.003, -0.002, 0.004, -0.004 };
	int64_t last = -1;
	for (int k = 0; k < 7; ++k) {
		const FrameClock::Stamp s = c.stamp(us(k / 30.0 + jitter[k]) + 1'000'000, 0, kT0);
		EXPECT_EQ(s.index, k);
		EXPECT_GT(s.index, last);
		last = s.index;
	}
	EXPECT_EQ(c.skippedFrames(), 0);
}

TEST(FrameClock, IndicesAlwaysIncrease)
{
	FrameClock c(30);
	EXPECT_EQ(c.stamp(1'000'000, 0, kT0).index, 0);
	/* Same timestamp twice, then one going back: still increasing. */
	EXPECT_EQ(c.stamp(1'000'000, 1, kT0).index, 1);
	EXPECT_EQ(c.stamp(900'000, 2, kT0).index, 2);
}

TEST(FrameClock, SequenceNumbersWithoutTimestamps)
{
	FrameClock c(15);
	EXPECT_EQ(c.stamp(std::nullopt, 100, kT0).index, 0);
	EXPECT_EQ(c.stamp(std::nullopt, 101, kT0).index, 1);
	const FrameClock::Stamp s = c.stamp(std::nullopt, 104, kT0);
	EXPECT_EQ(s.index, 4);
	EXPECT_DOUBLE_EQ(s.timestampSec, 4 / 15.0);
}

TEST(FrameClock, SequenceWrapsAround)
{
	FrameClock c(30);
	EXPECT_EQ(c.stamp(std::nullopt, 0xffffffffu, kT0).index, 0);
	EXPECT_EQ(c.stamp(std::nullopt, 0, kT0).index, 1);
}

TEST(FrameClock, RestartContinuesByTheWallTimeAway)
{
	FrameClock c(30);
	EXPECT_EQ(c.stamp(5'000'000, 10, kT0).index, 0);
	EXPECT_EQ(c.stamp(5'000'000 + us(1 / 30.0), 11, kT0 + 33ms).index, 1);
	c.restart();
	/* Back 2 s later with timestamps and sequence from scratch. */
	FrameClock::Stamp s = c.stamp(42, 0, kT0 + 33ms + 2s);
	EXPECT_EQ(s.index, 1 + 60);
	EXPECT_NEAR(s.timestampSec, 1 / 30.0 + 2.0, 1e-6);
	s = c.stamp(42 + us(1 / 30.0), 1, kT0 + 66ms + 2s);
	EXPECT_EQ(s.index, 62);
}

TEST(FrameClock, RestartRightAwayStillAdvances)
{
	FrameClock c(30);
	EXPECT_EQ(c.stamp(1, 0, kT0).index, 0);
	c.restart();
	EXPECT_EQ(c.stamp(1, 0, kT0).index, 1);
}

TEST(FrameClock, NonPositiveRateFallsBackTo30)
{
	EXPECT_DOUBLE_EQ(FrameClock(0).nominalFps(), 30);
	EXPECT_DOUBLE_EQ(FrameClock(-5).nominalFps(), 30);
}
