/* SPDX-License-Identifier: MIT */
/* What the one knob, --max-kbps, decides beyond the rate itself. */
#pragma once

namespace facewire::sender {

/*
 * On a thin link the keyframe stream's per-datagram headers (48 bytes with
 * UDP/IPv4: about 2-2.7 kbit/s at one keyframe per datagram) are more than
 * the link can spare, so keyframes share datagrams for as long as the
 * latency allows; and beside the texture's pass they keep to a share of the
 * link so that the picture still comes (docs/operations.md, "One knob").
 */
struct LinkBudget {
	/* How long a keyframe may wait for others to share its datagram (--max-delay-ms when not given). */
	int maxDelayMs = 0;
	/* The most of the link keyframes take while a texture or model pass waits. */
	double keyframeShare = 1.0;
	/* Keyframes waiting for the rate, beyond which the least missed is dropped: the longest they wait. */
	unsigned keyframeQueue = 8;
};

/* 0: unlimited (no sharing, no share). */
LinkBudget linkBudget(double maxKbps);

} /* namespace facewire::sender */
