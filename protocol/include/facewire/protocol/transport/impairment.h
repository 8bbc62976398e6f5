/* SPDX-License-Identifier: MIT */
/* Impairment: the loss/duplicate/reorder/delay/corrupt decisions of the relay, with no sockets and no clock. */
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

namespace facewire::protocol::transport {

struct ImpairmentConfig {
	/* Probabilities per datagram, each in [0, 1], drawn independently. */
	double loss = 0.0;
	double duplicate = 0.0;
	double reorder = 0.0;
	double corrupt = 0.0;
	/* Every datagram waits delay + uniform[-jitter, +jitter] (never below 0), as netem. */
	std::chrono::microseconds delay{ 0 };
	std::chrono::microseconds jitter{ 0 };
	/* A reordered datagram waits this much longer, so the ones behind it overtake it. */
	std::chrono::microseconds reorderHold{ 30000 };
	uint64_t seed = 1;

	/* A message naming the first bad field, or nothing. */
	std::optional<std::string> validate() const;
};

enum class ImpairDirection : uint8_t {
	Forward = 0,	/* listen side to forward side: sender to receiver */
	Backward = 1,	/* the replies */
};

struct ImpairDecision {
	bool dropped = false;
	bool reordered = false;
	bool corrupted = false;		/* the first copy only, as netem */
	bool duplicated = false;
	std::chrono::microseconds delay{ 0 };
	std::chrono::microseconds duplicateDelay{ 0 };
	uint64_t corruptBits = 0;	/* where the flips go; see Impairment::corrupt() */
};

/*
 * The decisions are a pure function of (seed, direction, datagram index):
 * the same seed and the same input order give the same impairment whatever
 * the timing, which makes a lossy integration run repeatable.
 */
class Impairment
{
public:
	/* At most this many bits are flipped in a corrupted datagram (at least one). */
	static constexpr int kMaxFlippedBits = 3;

	explicit Impairment(const ImpairmentConfig &config) : config_(config) {}

	ImpairDecision decide(ImpairDirection direction, uint64_t index) const;

	/* Flips 1..kMaxFlippedBits distinct bits of `bytes` chosen by the decision; keeps the length. */
	static void corrupt(const ImpairDecision &decision, std::span<uint8_t> bytes);

	const ImpairmentConfig &config() const { return config_; }

private:
	uint64_t draw(ImpairDirection direction, uint64_t index, uint64_t stream) const;
	double uniform(ImpairDirection direction, uint64_t index, uint64_t stream) const;
	std::chrono::microseconds jittered(ImpairDirection direction, uint64_t index, uint64_t stream) const;

	ImpairmentConfig config_;
};

} /* namespace facewire::protocol::transport */
