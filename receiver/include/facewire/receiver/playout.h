/* SPDX-License-Identifier: MIT */
/* The receiver's frame clock: which frame numbers are due, each exactly once, in order. */
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace facewire::receiver {

using PlayoutTime = std::chrono::steady_clock::time_point;

struct PlayoutConfig {
	double fps = 30.0;
	/*
	 * How far playout runs behind the sender's capture clock. It must cover
	 * the selector's lookahead (a frame can only be interpolated once the
	 * next keyframe, up to N frames later, has arrived) plus network jitter:
	 * N / fps + a jitter allowance.
	 */
	std::chrono::microseconds delay{ 250000 };
	/* After this long without any keyframe the clock stops: nothing is due until one arrives. */
	std::chrono::microseconds idleStop{ 2000000 };
	/* More than this much of due frames behind: skip to it (a frame number far ahead cannot make us render millions). */
	std::chrono::microseconds maxBacklog{ 10000000 };
};

/*
 * Frame f of the sender was captured at capture0 + f / fps. The receiver
 * cannot read the sender's clock, so it estimates capture0 from arrivals:
 * the earliest (arrival - f / fps) seen, since a datagram can be late but
 * never early. Frame f is due at capture0 + f / fps + delay.
 *
 * due() hands out every frame number from the first keyframe on exactly
 * once and in order, however late the call: a late or lost keyframe never
 * stalls playout (the caller renders what the feature track has: an
 * interpolation, or the last keyframe held) and never makes it skip
 * (short of a backlog beyond maxBacklog, which only a frame number far
 * ahead of the stream, or an outage that long, can make).
 * reset() starts over, e.g. for a new session.
 */
class Playout
{
public:
	explicit Playout(const PlayoutConfig &config);

	void onKeyframe(int64_t frame, PlayoutTime arrival);

	/*
	 * Frame numbers due at `now` and not handed out yet, oldest first, none
	 * beyond upTo: the caller's horizon (the receiver's is its newest
	 * keyframe: frames past it wait for the next one instead of being
	 * invented). At most maxCount of them: the rest are due at the next
	 * call, so a backlog drains over several calls. A backlog longer than
	 * maxBacklog is skipped down to it first (skipped() counts those).
	 */
	std::vector<int64_t> due(PlayoutTime now, int64_t upTo = INT64_MAX, std::size_t maxCount = SIZE_MAX);

	/* When the next frame falls due (to sleep until), if the clock runs. */
	std::optional<PlayoutTime> nextDue() const;

	void reset();

	/* The next frame number due() will hand out; -1 before the first keyframe. */
	int64_t nextFrame() const { return next_; }
	double fps() const { return config_.fps; }
	uint64_t skipped() const { return skipped_; }

private:
	PlayoutTime dueTime(int64_t frame) const;

	PlayoutConfig config_;
	std::optional<PlayoutTime> capture0_;
	PlayoutTime lastArrival_{};
	int64_t next_ = -1;
	uint64_t skipped_ = 0;
};

} /* namespace facewire::receiver */
