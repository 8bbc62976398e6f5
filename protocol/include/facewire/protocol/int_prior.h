/* SPDX-License-Identifier: MIT */
/* The starting probabilities of an IntModel, learned from samples and small enough to send. */
#pragma once

#include <array>
#include <cstdint>
#include <span>

#include "facewire/protocol/int_model.h"

namespace facewire::protocol {

/*
 * Buckets whose context a prior sets; above them the model starts flat. A
 * shape coefficient predicted from the previous keyframe rarely needs more
 * than bucket 6 (|v| < 128 steps): ten leave room and cost ten bytes.
 */
inline constexpr unsigned kPriorBuckets = 10;

/*
 * Probabilities of a 0 bit in 1/256 (1..255) of an IntModel's zero, sign and
 * first kPriorBuckets bucket contexts. A receiver builds the same IntModelInit
 * from the same bytes (toModelInit), so the prior can travel with what the
 * sender learned (a shape model): no table is fixed in the specification, and
 * each session's prior is its own speaker's statistics.
 */
struct IntPrior {
	uint8_t zero = 128;
	uint8_t sign = 128;
	std::array<uint8_t, kPriorBuckets> bucket = flat();

	constexpr bool operator==(const IntPrior &) const = default;

private:
	static constexpr std::array<uint8_t, kPriorBuckets> flat()
	{
		std::array<uint8_t, kPriorBuckets> a{};
		a.fill(128);
		return a;
	}
};

/* Wire size of one IntPrior: zero, sign, then the buckets, one byte each. */
inline constexpr std::size_t kIntPriorBytes = 2 + kPriorBuckets;

/*
 * p in 1/4096 = v * 16 + 8 for every context the prior sets (1..255 map into
 * 24..4088, inside BitModel's range); the rest, mantissas included, 2048. A
 * value 0 (never a learned one) is taken as 1.
 */
IntModelInit toModelInit(const IntPrior &prior);

/*
 * The prior that codes `samples` best within this form: per context the
 * share of its 0 decisions among the samples that reach it, with half a
 * count of smoothing each way, in 1/256, rounded half up, clamped to 1..255:
 *     v = floor((256 * (2 z + 1) + (n + 1)) / (2 (n + 1)))
 * with z the 0 decisions and n the decisions of that context (no decisions:
 * 128). Integer arithmetic only: the same samples give the same bytes
 * anywhere. Samples outside the IntModel's range count as its largest value.
 */
IntPrior learnPrior(std::span<const int32_t> samples);

} /* namespace facewire::protocol */
