/* SPDX-License-Identifier: MIT */
/* Receiver-side view of one sender's sequence numbers: duplicates, late arrivals, losses. */
#pragma once

#include <cstdint>
#include <vector>

namespace facewire::protocol {

enum class SequenceVerdict : uint8_t {
	Ahead,		/* newer than any seen: accepted */
	Late,		/* older than the newest but not seen yet: accepted (reordered) */
	Duplicate,	/* seen before: drop */
	TooOld,		/* further behind the newest than the window reaches: drop */
	TooFar,		/* further ahead than maxJump: drop (not a step a sender takes) */
};

/*
 * A bitmap of the last span sequence numbers below the newest one seen.
 * Sequence numbers wrap modulo 2^32; distances are taken as signed 32-bit.
 * A number that leaves the window without having been seen is counted lost.
 */
class SequenceWindow
{
public:
	explicit SequenceWindow(uint32_t span = 1024, uint32_t maxJump = 4096);

	/* Classifies and, when accepted, records sequence. The first one anchors the window. */
	SequenceVerdict accept(uint32_t sequence);

	/* Forget everything; the next accept() anchors again. */
	void reset();

	bool anchored() const { return anchored_; }
	uint32_t newest() const { return newest_; }
	/* Numbers that left the window unseen, plus the gaps still in it. */
	uint64_t lost() const { return lost_ + missingInWindow_; }

private:
	bool seen(uint32_t sequence) const { return bits_[sequence % span_]; }

	uint32_t span_;
	uint32_t maxJump_;
	bool anchored_ = false;
	uint32_t newest_ = 0;
	uint64_t lost_ = 0;
	uint64_t missingInWindow_ = 0;
	/* Slot s % span holds whether s was seen, for s in (newest - span, newest]. */
	std::vector<bool> bits_;
	/* Numbers (newest - filled, newest] belong to this anchor; other slots are false. */
	uint32_t filled_ = 0;
};

} /* namespace facewire::protocol */
