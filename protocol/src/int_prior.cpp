/* SPDX-License-Identifier: MIT */
/* Counting an IntModel's decisions over samples, and the model a prior starts. */
#include "facewire/protocol/int_prior.h"

#include <algorithm>
#include <bit>

namespace facewire::protocol {

namespace {

uint16_t toProb(uint8_t v)
{
	return static_cast<uint16_t>((v == 0 ? 1 : v) * 16 + 8);
}

uint8_t share(uint64_t zeros, uint64_t n)
{
	const uint64_t v = (256 * (2 * zeros + 1) + (n + 1)) / (2 * (n + 1));
	return static_cast<uint8_t>(std::clamp<uint64_t>(v, 1, 255));
}

} /* namespace */

IntModelInit toModelInit(const IntPrior &prior)
{
	IntModelInit init;
	init.zero = toProb(prior.zero);
	init.sign = toProb(prior.sign);
	for (unsigned i = 0; i < kPriorBuckets; i++)
		init.bucket[i] = toProb(prior.bucket[i]);
	return init;
}

IntPrior learnPrior(std::span<const int32_t> samples)
{
	uint64_t zeroN = 0, zeroZ = 0, signN = 0, signZ = 0;
	std::array<uint64_t, kPriorBuckets> bucketN{}, bucketZ{};
	for (const int32_t s : samples) {
		const int64_t v = std::clamp<int64_t>(s, -static_cast<int64_t>(kIntMaxMagnitude), kIntMaxMagnitude);
		zeroN++;
		if (v == 0) {
			zeroZ++;
			continue;
		}
		signN++;
		signZ += v > 0;
		const auto m = static_cast<uint32_t>(v < 0 ? -v : v);
		const unsigned b = static_cast<unsigned>(std::bit_width(m)) - 1;
		/* Contexts 0..b are decided: 1 ("above") for i < b, 0 at b. */
		for (unsigned i = 0; i <= b && i < kPriorBuckets; i++) {
			bucketN[i]++;
			bucketZ[i] += i == b;
		}
	}
	IntPrior p;
	p.zero = share(zeroZ, zeroN);
	p.sign = share(signZ, signN);
	for (unsigned i = 0; i < kPriorBuckets; i++)
		p.bucket[i] = share(bucketZ[i], bucketN[i]);
	return p;
}

} /* namespace facewire::protocol */
