/* SPDX-License-Identifier: MIT */
/* Impairment: counter-based random draws (splitmix64 of seed, direction, index, stream). */
#include "facewire/protocol/transport/impairment.h"

#include <algorithm>

namespace facewire::protocol::transport {

namespace {

/* One independent draw per decision, so adding a decision never shifts the others. */
enum Stream : uint64_t { kLoss = 1, kDuplicate, kReorder, kCorrupt, kJitter, kDuplicateJitter, kBits, kBitCount };

uint64_t splitmix64(uint64_t x)
{
	x += 0x9e3779b97f4a7c15ULL;
	x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
	x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
	return x ^ (x >> 31);
}

bool inUnit(double p)
{
	return p >= 0.0 && p <= 1.0;
}

} /* namespace */

std::optional<std::string> ImpairmentConfig::validate() const
{
	if (!inUnit(loss))
		return "loss must be in [0, 1]";
	if (!inUnit(duplicate))
		return "duplicate must be in [0, 1]";
	if (!inUnit(reorder))
		return "reorder must be in [0, 1]";
	if (!inUnit(corrupt))
		return "corrupt must be in [0, 1]";
	if (delay.count() < 0 || jitter.count() < 0 || reorderHold.count() < 0)
		return "delay, jitter and reorder hold must not be negative";
	return std::nullopt;
}

uint64_t Impairment::draw(ImpairDirection direction, uint64_t index, uint64_t stream) const
{
	uint64_t x = splitmix64(config_.seed);
	x = splitmix64(x ^ (static_cast<uint64_t>(direction) + 1));
	x = splitmix64(x ^ index);
	return splitmix64(x ^ stream);
}

double Impairment::uniform(ImpairDirection direction, uint64_t index, uint64_t stream) const
{
	/* 53 bits: every double in [0, 1) equally spaced. */
	return static_cast<double>(draw(direction, index, stream) >> 11) * 0x1.0p-53;
}

std::chrono::microseconds Impairment::jittered(ImpairDirection direction, uint64_t index, uint64_t stream) const
{
	const int64_t jitter = config_.jitter.count();
	int64_t delay = config_.delay.count();
	if (jitter > 0) {
		const uint64_t span = static_cast<uint64_t>(2 * jitter + 1);
		delay += static_cast<int64_t>(draw(direction, index, stream) % span) - jitter;
	}
	return std::chrono::microseconds(std::max<int64_t>(delay, 0));
}

ImpairDecision Impairment::decide(ImpairDirection direction, uint64_t index) const
{
	ImpairDecision d;
	/* p = 1 must always fire and p = 0 never: uniform() is in [0, 1). */
	d.dropped = uniform(direction, index, kLoss) < config_.loss;
	if (d.dropped)
		return d;
	d.duplicated = uniform(direction, index, kDuplicate) < config_.duplicate;
	d.reordered = uniform(direction, index, kReorder) < config_.reorder;
	d.corrupted = uniform(direction, index, kCorrupt) < config_.corrupt;
	d.delay = jittered(direction, index, kJitter);
	if (d.reordered)
		d.delay += config_.reorderHold;
	if (d.duplicated)
		d.duplicateDelay = jittered(direction, index, kDuplicateJitter);
	if (d.corrupted)
		d.corruptBits = draw(direction, index, kBits);
	return d;
}

void Impairment::corrupt(const ImpairDecision &decision, std::span<uint8_t> bytes)
{
	if (!decision.corrupted || bytes.empty())
		return;
	const uint64_t totalBits = bytes.size() * 8;
	const int flips = 1 + static_cast<int>(splitmix64(decision.corruptBits ^ kBitCount) % kMaxFlippedBits);
	uint64_t chosen[kMaxFlippedBits] = {};
	int count = 0;
	uint64_t state = decision.corruptBits;
	/* Distinct bits, or two flips of one bit would cancel out; bounded for 1-byte datagrams. */
	for (int attempt = 0; count < flips && attempt < 64; ++attempt) {
		state = splitmix64(state);
		const uint64_t bit = state % totalBits;
		if (std::find(chosen, chosen + count, bit) != chosen + count)
			continue;
		chosen[count++] = bit;
		bytes[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
	}
}

} /* namespace facewire::protocol::transport */
