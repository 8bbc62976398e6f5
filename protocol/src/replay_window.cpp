/* SPDX-License-Identifier: MIT */
/* Sliding-window replay check, per stream and over a bounded set of streams. */
#include "facewire/protocol/replay_window.h"

namespace facewire::protocol {

namespace {

constexpr unsigned kWords = ReplayWindow::kSize / 64;
static_assert(ReplayWindow::kSize % 64 == 0);

/* Serial number arithmetic: b is ahead of a when the forward distance is under 2^31. */
constexpr uint32_t kHalfRange = 1u << 31;

} /* namespace */

bool ReplayWindow::test(uint32_t back) const
{
	return (mask_[back / 64] >> (back % 64)) & 1;
}

void ReplayWindow::set(uint32_t back)
{
	mask_[back / 64] |= uint64_t{ 1 } << (back % 64);
}

/* Moving highest_ forward by `by` moves every seen bit `by` places up. */
void ReplayWindow::shift(uint32_t by)
{
	if (by >= kSize) {
		for (uint64_t &w : mask_)
			w = 0;
		return;
	}
	const unsigned words = by / 64, bits = by % 64;
	for (unsigned i = kWords; i-- > 0;) {
		uint64_t v = i >= words ? mask_[i - words] << bits : 0;
		if (bits != 0 && i >= words + 1)
			v |= mask_[i - words - 1] >> (64 - bits);
		mask_[i] = v;
	}
}

bool ReplayWindow::accept(uint32_t sequence)
{
	if (!started_) {
		started_ = true;
		highest_ = sequence;
		set(0);
		return true;
	}
	const uint32_t ahead = sequence - highest_;
	if (ahead != 0 && ahead < kHalfRange) {
		shift(ahead);
		highest_ = sequence;
		set(0);
		return true;
	}
	const uint32_t back = highest_ - sequence;
	if (back >= kSize || test(back))
		return false;
	set(back);
	return true;
}

ReplayTracker::ReplayTracker(std::size_t maxStreams)
	: maxStreams_(maxStreams > 0 ? maxStreams : 1)
{
}

bool ReplayTracker::accept(uint64_t endpoint, uint32_t session, uint32_t sequence)
{
	const StreamKey key{ endpoint, session };
	auto it = streams_.find(key);
	if (it != streams_.end()) {
		if (!it->second.window.accept(sequence))
			return false;
		lru_.splice(lru_.begin(), lru_, it->second.lru);
		return true;
	}

	if (streams_.size() >= maxStreams_) {
		streams_.erase(lru_.back());
		lru_.pop_back();
		evictions_++;
	}
	lru_.push_front(key);
	Stream &s = streams_[key];
	s.lru = lru_.begin();
	return s.window.accept(sequence);
}

} /* namespace facewire::protocol */
