/* SPDX-License-Identifier: MIT */
/* LogRateLimiter: a burst per window, then silence, then a line that counts the silence. */
#include <gtest/gtest.h>

#include "facewire/common/log_rate_limiter.h"

using facewire::common::LogRateLimiter;
using namespace std::chrono_literals;

TEST(LogRateLimiter, BurstThenSuppressedThenCounted)
{
	LogRateLimiter limiter(3, 10s);
	const auto t0 = LogRateLimiter::Clock::time_point{} + 100s;
	uint64_t suppressed = 99;
	for (int i = 0; i < 3; i++) {
		ASSERT_TRUE(limiter.allow(t0 + std::chrono::milliseconds(i), suppressed));
		EXPECT_EQ(suppressed, 0u);
	}
	for (int i = 0; i < 1000; i++)
		EXPECT_FALSE(limiter.allow(t0 + 1s, suppressed));
	EXPECT_EQ(limiter.pending(), 1000u);
	/* Next window: the first line says how many were held back. */
	ASSERT_TRUE(limiter.allow(t0 + 10s, suppressed));
	EXPECT_EQ(suppressed, 1000u);
	EXPECT_EQ(limiter.pending(), 0u);
	ASSERT_TRUE(limiter.allow(t0 + 10s, suppressed));
	EXPECT_EQ(suppressed, 0u);
}

TEST(LogRateLimiter, FloodOfAMillionCostsALinePerWindow)
{
	LogRateLimiter limiter(5, 10s);
	const auto t0 = LogRateLimiter::Clock::time_point{};
	uint64_t suppressed = 0, allowed = 0;
	/* A million events over 100 s: 10 windows, 5 lines each. */
	for (int i = 0; i < 1'000'000; i++)
		allowed += limiter.allow(t0 + std::chrono::microseconds(i * 100), suppressed);
	EXPECT_EQ(allowed, 50u);
}
