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
	b.keyframeShare = 0.75;
	return b;
}

} /* namespace facewire::sender */
