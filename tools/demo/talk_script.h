/* SPDX-License-Identifier: MIT */
/* The scripted performance of the demo clip: expression and head pose over time. */
#pragma once

#include <cstdint>
#include <vector>

namespace facewire::tools {

/*
 * What the face does in one frame. Expression values are unitless amounts in
 * [0, 1] that the rig turns into landmark moves; pose is in degrees and in
 * fractions of the frame size so that the script does not depend on --size.
 */
struct TalkParams {
	float mouthOpen = 0.0f;	/* 0 closed (as in the photo), 1 widest syllable */
	float mouthRound = 0.0f; /* 0 spread vowel, 1 rounded ("oo"): corners move in */
	float blink = 0.0f;	/* 0 open, 1 upper lid on the lower lid */
	float browRaise = 0.0f;	/* 0 rest, 1 fully raised */
	float yawDeg = 0.0f;	/* head turn, positive turns the face to image-right */
	float rollDeg = 0.0f;	/* head tilt about the neck, positive is clockwise on screen */
	float shiftX = 0.0f;	/* head translation, fraction of the frame width */
	float shiftY = 0.0f;	/* head translation, fraction of the frame height */
	bool speaking = false;	/* inside a talking burst */
};

/*
 * A deterministic script drawn from a seed: talking bursts of 3-5 Hz
 * syllables, blinks every 2-4 s, occasional brow raises and slow head
 * motion. Every curve is C1-smooth in time; frame 0 is the neutral photo.
 */
class TalkScript
{
public:
	TalkScript(std::uint32_t seed, double durationSeconds);

	TalkParams at(double seconds) const;

	/* Limits the head motion is scaled to. */
	static constexpr float kMaxYawDeg = 8.0f;
	static constexpr float kMaxRollDeg = 6.0f;
	static constexpr float kMaxShift = 0.015f;

private:
	struct Event {
		double start;
		double duration;
		float amplitude;
		float shape;
	};

	std::vector<Event> syllables_;
	std::vector<Event> bursts_;
	std::vector<Event> blinks_;
	std::vector<Event> brows_;
	float phase_[8];
};

} /* namespace facewire::tools */
