/* SPDX-License-Identifier: MIT */
/* libFuzzer target: peekImageHeader on arbitrary bytes (the BASE_TEXTURE check before any decoder runs). */
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "facewire/common/image_header.h"

/*
 * Seeds in corpus/fuzz_image_header/: 16x12 JPEG (baseline, progressive,
 * restart intervals), PNG and WebP (VP8, VP8L, VP8X with alpha) from
 * cv::imencode, so the fuzzer starts past every signature.
 */
extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, std::size_t size)
{
	using namespace facewire::common;
	const std::span<const uint8_t> bytes(data, size);
	const auto r = peekImageHeader(bytes);
	if (!r)
		return 0;
	/* An accepted image declares a real size. */
	if (r->width == 0 || r->height == 0)
		__builtin_trap();
	/* Bytes after the container's end are ignored, so one more byte cannot change the answer. */
	std::vector<uint8_t> longer(bytes.begin(), bytes.end());
	longer.push_back(0xFF);
	const auto again = peekImageHeader(longer);
	if (!again || !(*again == *r))
		__builtin_trap();
	return 0;
}
