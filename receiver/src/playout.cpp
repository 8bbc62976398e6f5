/* SPDX-License-Identifier: MIT */
/* Playout clock anchored on the earliest keyframe arrival. */
#include "facewire/receiver/playout.h"

#include <algorithm>
#include <cmath>

namespace facewire::receiver {

namespace {

std::chrono::microseconds framesToTime(int64_t frames, double fps)
{
	return std::chrono::microseconds(static_cast<int64_t>(std::llround(static_cast<double>(frames) * 1e6 / fps)));
}

} /* namespace */

Playout::Playout(const PlayoutConfig &config)
	: config_(config)
{
	if (!(config_.fps > 0))
		config_.fps = 30.0;
}

void Playout::onKeyframe(int64_t frame, PlayoutTime arrival)
{
	const PlayoutTime capture0 = arrival - framesToTime(frame, config_.fps);
	if (!capture0_ || capture0 < *capture0_)
		capture0_ = capture0;
	if (next_ < 0)
		next_ = frame;
	lastArrival_ = std::max(lastArrival_, arrival);
}

PlayoutTime Playout::dueTime(int64_t frame) const
{
	return *capture0_ + framesToTime(frame, config_.fps) + config_.delay;
}

std::vector<int64_t> Playout::due(PlayoutTime now, int64_t upTo, std::size_t maxCount)
{
	std::vector<int64_t> out;
	if (!capture0_ || next_ < 0 || maxCount == 0)
		return out;
	/* A sender gone quiet (or paused) must not make the receiver invent frames forever. */
	const PlayoutTime stopAt = lastArrival_ + config_.idleStop + config_.delay;
	const PlayoutTime until = std::min(now, stopAt);
	/*
	 * The newest frame due: found by arithmetic, not by walking there, so
	 * a frame number far ahead costs nothing. A backlog beyond maxBacklog
	 * is skipped (counted): showing it late would take longer than it lasts.
	 */
	if (until < dueTime(next_))
		return out;
	const double ahead = std::chrono::duration<double>(until - dueTime(next_)).count() * config_.fps;
	const int64_t lastDue = std::min(upTo, next_ + static_cast<int64_t>(std::min(ahead, 9.0e15)));
	const int64_t backlog = static_cast<int64_t>(std::ceil(config_.maxBacklog.count() * config_.fps / 1e6));
	if (lastDue - next_ > backlog) {
		skipped_ += static_cast<uint64_t>(lastDue - backlog - next_);
		next_ = lastDue - backlog;
	}
	while (next_ <= upTo && out.size() < maxCount && dueTime(next_) <= until)
		out.push_back(next_++);
	return out;
}

std::optional<PlayoutTime> Playout::nextDue() const
{
	if (!capture0_ || next_ < 0)
		return std::nullopt;
	const PlayoutTime t = dueTime(next_);
	if (t > lastArrival_ + config_.idleStop + config_.delay)
		return std::nullopt;
	return t;
}

void Playout::reset()
{
	capture0_.reset();
	lastArrival_ = {};
	next_ = -1;
}

} /* namespace facewire::receiver */
