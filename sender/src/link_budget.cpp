/* SPDX-License-Identifier: MIT */
/* What --max-kbps decides: measured by scripts/measure-link (docs/operations.md, "One knob"). */
#include "facewire/sender/link_budget.h"

namespace facewire::sender {

LinkBudget linkBudget(double maxKbps)
{
	LinkBudget b;
	if (maxKbps <= 0)
		return b;
	/*
	 * Where the keyframe stream at one per datagram (3.8-5.6 kbit/s on the
	 * shared clips) would take most of the link, datagrams are shared:
	 * 500 ms brings it to 2.6-3.7, 250 ms to about the middle.
	 */
	b.maxDelayMs = maxKbps < 8 ? 500 : maxKbps < 12 ? 250 : 0;
	/*
	 * Beside the texture's pass: half the link where the keyframes cannot
	 * all fit anyway (a third of them at a quarter, with seconds of
	 * latency, on the shared clips at 4 kbit/s; the coarse layer is shown
	 * after a second either way), three quarters above.
	 */
	b.keyframeShare = maxKbps < 12 ? 0.5 : 0.75;
	/* A short queue where it fills: what waits is late, the least missed of it is dropped. */
	b.keyframeQueue = maxKbps < 12 ? 4 : 8;
	return b;
}

} /* namespace facewire::sender */
