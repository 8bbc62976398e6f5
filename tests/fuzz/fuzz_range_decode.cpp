/* SPDX-License-Identifier: MIT */
/* libFuzzer target: the range decoder and IntModel on arbitrary bytes, each result re-encoded. */
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "facewire/protocol/int_model.h"
#include "facewire/protocol/range_coder.h"

using namespace facewire::protocol;

namespace {

/*
 * Input: byte 0 = n (mod 16, plus 1) schedule bytes, then the schedule, then
 * the range-coded bytes. Schedule byte s, applied in a cycle: s & 3 picks a
 * modelled bit (model (s >> 2) & 3), direct bits ((s >> 2) % 33 of them), a
 * signed or an unsigned integer (model (s >> 2) & 1).
 */
enum class Kind : uint8_t { Bit, Direct, Int, Unsigned };

struct Step {
	Kind kind;
	unsigned arg;
	uint32_t value;
};

constexpr std::size_t kMaxSteps = 512;

struct Models {
	std::array<BitModel, 4> bits{};
	std::array<IntModel, 2> ints{};
};

/* Decodes until the schedule's step budget, an error, or exhaustion; what decoded is in steps. */
std::vector<Step> decodeAll(std::span<const uint8_t> schedule, std::span<const uint8_t> payload, bool &clean)
{
	RangeDecoder dec(payload);
	Models m;
	std::vector<Step> steps;
	clean = false;
	for (std::size_t i = 0; i < kMaxSteps; i++) {
		const uint8_t s = schedule[i % schedule.size()];
		const unsigned arg = s >> 2;
		Step step{ static_cast<Kind>(s & 3), arg, 0 };
		switch (step.kind) {
		case Kind::Bit:
			step.value = dec.decodeBit(m.bits[arg & 3]);
			break;
		case Kind::Direct:
			step.value = dec.decodeDirect(arg % 33);
			if (arg % 33 < 32 && (step.value >> (arg % 33)) != 0)
				__builtin_trap();
			break;
		case Kind::Int: {
			auto r = decodeInt(dec, m.ints[arg & 1]);
			if (!r)
				return steps;
			if (*r > static_cast<int32_t>(kIntMaxMagnitude) || *r < -static_cast<int32_t>(kIntMaxMagnitude))
				__builtin_trap();
			step.value = static_cast<uint32_t>(*r);
			break;
		}
		case Kind::Unsigned: {
			auto r = decodeUnsigned(dec, m.ints[arg & 1]);
			if (!r)
				return steps;
			if (*r > kIntMaxMagnitude)
				__builtin_trap();
			step.value = *r;
			break;
		}
		}
		if (dec.exhausted())
			return steps;
		steps.push_back(step);
		/* Stop where a message may end: the bytes are exactly an encoder's output here. */
		if (!dec.checkEnd()) {
			clean = true;
			return steps;
		}
	}
	return steps;
}

std::vector<uint8_t> encodeAll(const std::vector<Step> &steps)
{
	RangeEncoder enc;
	Models m;
	for (const Step &s : steps) {
		switch (s.kind) {
		case Kind::Bit:
			enc.encodeBit(m.bits[s.arg & 3], s.value);
			break;
		case Kind::Direct:
			enc.encodeDirect(s.value, s.arg % 33);
			break;
		case Kind::Int:
			if (!encodeInt(enc, m.ints[s.arg & 1], static_cast<int32_t>(s.value)))
				__builtin_trap();
			break;
		case Kind::Unsigned:
			if (!encodeUnsigned(enc, m.ints[s.arg & 1], s.value))
				__builtin_trap();
			break;
		}
	}
	return enc.finish();
}

} /* namespace */

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, std::size_t size)
{
	if (size < 2)
		return 0;
	const std::size_t n = std::size_t{ data[0] } % 16 + 1;
	if (size < 1 + n)
		return 0;
	const std::span<const uint8_t> schedule(data + 1, n);
	const std::span<const uint8_t> payload(data + 1 + n, size - 1 - n);

	bool clean = false;
	const std::vector<Step> steps = decodeAll(schedule, payload, clean);

	/* Whatever decoded, re-encoded, decodes to the same values and ends cleanly there. */
	const std::vector<uint8_t> again = encodeAll(steps);
	RangeDecoder dec(again);
	Models m;
	for (const Step &s : steps) {
		uint32_t v = 0;
		switch (s.kind) {
		case Kind::Bit:
			v = dec.decodeBit(m.bits[s.arg & 3]);
			break;
		case Kind::Direct:
			v = dec.decodeDirect(s.arg % 33);
			break;
		case Kind::Int: {
			auto r = decodeInt(dec, m.ints[s.arg & 1]);
			if (!r)
				__builtin_trap();
			v = static_cast<uint32_t>(*r);
			break;
		}
		case Kind::Unsigned: {
			auto r = decodeUnsigned(dec, m.ints[s.arg & 1]);
			if (!r)
				__builtin_trap();
			v = *r;
			break;
		}
		}
		if (v != s.value || dec.exhausted())
			__builtin_trap();
	}
	if (dec.checkEnd())
		__builtin_trap();
	/* The encoding is canonical: input that ended cleanly is exactly what the encoder writes. */
	if (clean && !std::equal(again.begin(), again.end(), payload.begin(), payload.end()))
		__builtin_trap();
	return 0;
}
