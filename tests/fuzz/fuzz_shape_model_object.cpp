/* SPDX-License-Identifier: MIT */
/* libFuzzer target: decodeShapeModelObject on arbitrary bytes; whatever decodes must encode back to the same bytes. */
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>

#include "facewire/protocol/shape_model_object.h"

using namespace facewire::protocol;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	const std::span<const uint8_t> input(data, size);
	auto o = decodeShapeModelObject(input);
	if (!o) {
		if (toString(o.error()) == nullptr)
			__builtin_trap();
		return 0;
	}
	/* The decoder's bounds are the encoder's. */
	const std::size_t n = 2 * std::size_t{ o->pointCount };
	const std::size_t k = o->modes.size();
	if (o->mean.size() != n || k == 0 || k > kMaxRecordModes || o->coefficientSteps.size() != k ||
	    o->sd.size() != k || o->priors.coefficients.size() != k)
		__builtin_trap();
	for (const auto &mode : o->modes)
		if (mode.size() != n)
			__builtin_trap();
	/* One encoding per object: the input is exactly what the encoder writes for it. */
	auto bytes = encodeShapeModelObject(*o);
	if (!bytes || bytes->size() != size || !std::equal(bytes->begin(), bytes->end(), data))
		__builtin_trap();
	/* Its records' contexts can be built from its priors. */
	ModelRecordContexts contexts(o->priors);
	if (contexts.modes() != k)
		__builtin_trap();
	return 0;
}
