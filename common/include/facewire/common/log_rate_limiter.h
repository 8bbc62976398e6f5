/* SPDX-License-Identifier: MIT */
/* LogRateLimiter: per-packet warnings at most `burst` per window, with a count of the rest. */
#pragma once

#include <chrono>
#include <cstdint>

namespace facewire::common {

/*
 * Whoever can send datagrams can make a daemon log: each per-packet message
 * goes through one of these, so a flood costs a line per window, not a line
 * per datagram. The time is passed in (no clock here); the caller logs.
 */
class LogRateLimiter
{
public:
	using Clock = std::chrono::steady_clock;

	LogRateLimiter(unsigned burst = 5, Clock::duration window = std::chrono::seconds(10))
		: burst_(burst), window_(window)
	{
	}

	/*
	 * True when this event may be logged now; suppressed then says how many
	 * events were held back since the last one that was (to say so in the line).
	 */
	bool allow(Clock::time_point now, uint64_t &suppressed)
	{
		if (!started_ || now - windowStart_ >= window_) {
			started_ = true;
			windowStart_ = now;
			inWindow_ = 0;
		}
		if (inWindow_ >= burst_) {
			++suppressed_;
			return false;
		}
		++inWindow_;
		suppressed = suppressed_;
		suppressed_ = 0;
		return true;
	}

	uint64_t pending() const { return suppressed_; }

private:
	unsigned burst_;
	Clock::duration window_;
	bool started_ = false;
	Clock::time_point windowStart_{};
	unsigned inWindow_ = 0;
	uint64_t suppressed_ = 0;
};

} /* namespace facewire::common */
