/* SPDX-License-Identifier: MIT */
/* Range coder speed: a 16-integer message (one IntModel per field, reset per message) encoded and decoded. */
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <random>
#include <vector>

#include "facewire/protocol/int_model.h"
#include "facewire/protocol/range_coder.h"
#include "facewire/protocol/zigzag.h"

using namespace facewire::protocol;

namespace {

constexpr std::size_t kFields = 16;
using Message = std::array<int32_t, kFields>;

/* Laplacian fields, scales from 0.5 to 64 as shape coefficients and a pose might have. */
double fieldScale(std::size_t f)
{
	return std::ldexp(0.5, static_cast<int>(f % 8));
}

const std::vector<Message> &messages()
{
	static const std::vector<Message> m = [] {
		std::mt19937 rng(7);
		std::vector<Message> out(64);
		for (auto &msg : out)
			for (std::size_t f = 0; f < kFields; f++) {
				std::exponential_distribution<double> e(1.0 / fieldScale(f));
				msg[f] = static_cast<int32_t>(std::lround(e(rng))) * (rng() & 1 ? -1 : 1);
			}
		return out;
	}();
	return m;
}

/*
 * The initial probabilities a field of known scale wants: each context's
 * p(0) under |v| = round(exponential of that scale). What trained tables
 * would give; here to measure what priors are worth, not a wire constant.
 */
IntModelInit laplacianPrior(double scale)
{
	auto mass = [scale](uint32_t m) {	/* P(|v| = m) */
		const double lo = m == 0 ? 0.0 : m - 0.5;
		return std::exp(-lo / scale) - std::exp(-(m + 0.5) / scale);
	};
	auto prob = [](double zero, double total) {
		if (total < 1e-12)
			return kRangeProbInit;
		return static_cast<uint16_t>(std::clamp(std::lround(4096 * zero / total), 64L, 4032L));
	};
	IntModelInit init;
	init.zero = prob(mass(0), 1.0);
	std::array<double, kIntBuckets> bucketMass{};
	std::array<std::array<double, 4>, kIntBuckets> quarter{};	/* by the two bits below the leading one */
	for (uint32_t m = 1; m < (1u << 16); m++) {
		const unsigned b = static_cast<unsigned>(std::bit_width(m)) - 1;
		bucketMass[b] += mass(m);
		const unsigned top = b >= 2 ? (m >> (b - 2)) & 3 : b == 1 ? (m & 1) << 1 : 0;
		quarter[b][top] += mass(m);
	}
	double above = 1.0 - mass(0);
	for (unsigned b = 0; b < kIntBuckets; b++) {
		init.bucket[b] = b + 1 == kIntBuckets ? 4032 : prob(bucketMass[b], above);
		above -= bucketMass[b];
		const auto &q = quarter[b];
		init.mantissa[b][0] = prob(q[0] + q[1], q[0] + q[1] + q[2] + q[3]);
		init.mantissa[b][1] = prob(q[0], q[0] + q[1]);
		init.mantissa[b][2] = prob(q[2], q[2] + q[3]);
	}
	return init;
}

void runMessage16(benchmark::State &state, const std::array<IntModel, kFields> &initial)
{
	const auto &msgs = messages();
	RangeEncoder enc;
	std::size_t i = 0, bytes = 0;
	for (auto _ : state) {
		const Message &msg = msgs[i];
		auto models = initial;
		for (std::size_t f = 0; f < kFields; f++)
			(void)encodeInt(enc, models[f], msg[f]);
		const std::vector<uint8_t> out = enc.finish();
		bytes += out.size();

		models = initial;
		RangeDecoder dec(out);
		for (std::size_t f = 0; f < kFields; f++) {
			auto v = decodeInt(dec, models[f]);
			if (!v || *v != msg[f])
				state.SkipWithError("round trip failed");
		}
		benchmark::DoNotOptimize(dec.checkEnd());
		i = (i + 1) % msgs.size();
	}
	state.counters["bytes"] = benchmark::Counter(static_cast<double>(bytes) / state.iterations());
	/* The same messages as se(v) (docs/protocol.md 5.1), padded to a byte, for comparison. */
	std::size_t seBits = 0;
	for (const Message &msg : msgs) {
		std::size_t bits = 0;
		for (int32_t v : msg)
			bits += 2 * static_cast<std::size_t>(std::bit_width(zigzag(v) + 1u)) - 1;
		seBits += (bits + 7) / 8 * 8;
	}
	state.counters["se_bytes"] = benchmark::Counter(static_cast<double>(seBits) / 8 / msgs.size());
}

/* Every context at 1/2: one value per model per message, so this is se(v)'s lengths, range coded. */
void BM_RangeCoderMessage16(benchmark::State &state)
{
	runMessage16(state, std::array<IntModel, kFields>{});
}
BENCHMARK(BM_RangeCoderMessage16);

/* Each field's model starts from its scale's prior. */
void BM_RangeCoderMessage16Prior(benchmark::State &state)
{
	std::array<IntModel, kFields> initial;
	for (std::size_t f = 0; f < kFields; f++)
		initial[f] = IntModel(laplacianPrior(fieldScale(f)));
	runMessage16(state, initial);
}
BENCHMARK(BM_RangeCoderMessage16Prior);

} /* namespace */
