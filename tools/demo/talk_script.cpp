/* SPDX-License-Identifier: MIT */
/* Draws the demo's talking, blinking and head-motion events from a seed. */
#include "talk_script.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

namespace facewire::tools {

namespace {

constexpr double kPi = std::numbers::pi;

/* Syllable rate of natural speech, in syllables per second. */
constexpr double kSyllableRateMin = 3.0, kSyllableRateMax = 5.0;
/* A blink lasts about 150 ms; the lid closes faster than it opens. */
constexpr double kBlinkSeconds = 0.15;

double smoothstep(double e0, double e1, double x)
{
	const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
	return t * t * (3.0 - 2.0 * t);
}

/* sin^2 bump over [0, 1]: zero value and zero slope at both ends. */
double bump(double u)
{
	if (u <= 0.0 || u >= 1.0)
		return 0.0;
	const double s = std::sin(kPi * u);
	return s * s;
}

} /* namespace */

TalkScript::TalkScript(std::uint32_t seed, double durationSeconds)
{
	std::mt19937 rng(seed);
	auto uniform = [&rng](double a, double b) {
		return std::uniform_real_distribution<double>(a, b)(rng);
	};

	/* Talking in bursts separated by short pauses, starting after a beat. */
	for (double t = uniform(0.3, 0.6); t < durationSeconds;) {
		const double burst = uniform(1.2, 2.6);
		const double end = std::min(t + burst, durationSeconds);
		bursts_.push_back({ t, end - t, 1.0f, 0.0f });
		const double rate = uniform(kSyllableRateMin, kSyllableRateMax);
		for (double s = t; s < end;) {
			const double d = std::clamp(uniform(0.8, 1.2) / rate,
						    1.0 / kSyllableRateMax, 1.0 / kSyllableRateMin);
			if (s + d > end)
				break;
			syllables_.push_back({ s, d, static_cast<float>(uniform(0.4, 1.0)),
					       static_cast<float>(uniform(0.0, 1.0)) });
			s += d;
		}
		t = end + uniform(0.4, 1.0);
	}

	for (double t = uniform(0.8, 1.6); t < durationSeconds; t += uniform(2.0, 4.0))
		blinks_.push_back({ t, kBlinkSeconds, 1.0f, 0.0f });

	for (double t = uniform(1.0, 2.5); t < durationSeconds; t += uniform(2.5, 5.0))
		brows_.push_back({ t, uniform(0.6, 1.2), static_cast<float>(uniform(0.5, 1.0)), 0.0f });

	for (float &p : phase_)
		p = static_cast<float>(uniform(0.0, 2.0 * kPi));
}

TalkParams TalkScript::at(double t) const
{
	TalkParams p;

	double open = 0.0, round = 0.0;
	for (const Event &e : syllables_) {
		const double b = bump((t - e.start) / e.duration);
		if (b > 0.0) {
			open += e.amplitude * b;
			round += e.shape * b;
		}
	}
	p.mouthOpen = static_cast<float>(std::clamp(open, 0.0, 1.0));
	p.mouthRound = static_cast<float>(std::clamp(round, 0.0, 1.0));
	for (const Event &e : bursts_)
		p.speaking = p.speaking || (t >= e.start && t < e.start + e.duration);

	/* Close in the first 30%, hold shut for 20%, open over the rest. */
	for (const Event &e : blinks_) {
		const double u = (t - e.start) / e.duration;
		if (u <= 0.0 || u >= 1.0)
			continue;
		const double b = u < 0.3 ? smoothstep(0.0, 0.3, u)
			       : u < 0.5 ? 1.0 : 1.0 - smoothstep(0.5, 1.0, u);
		p.blink = std::max(p.blink, static_cast<float>(b));
	}

	for (const Event &e : brows_) {
		/* Quick rise, a hold, slower fall: an asymmetric bump. */
		const double u = (t - e.start) / e.duration;
		if (u <= 0.0 || u >= 1.0)
			continue;
		const double b = u < 0.25 ? smoothstep(0.0, 0.25, u)
			       : u < 0.55 ? 1.0 : 1.0 - smoothstep(0.55, 1.0, u);
		p.browRaise = std::max(p.browRaise, static_cast<float>(e.amplitude * b));
	}

	/*
	 * Head motion: two incommensurate sines per axis, weights summing to 1 so
	 * the limit holds, faded in so that frame 0 is the photo's own pose.
	 */
	const double fade = smoothstep(0.0, 0.8, t);
	auto wave = [&](int i, double p1, double p2, double w1) {
		return fade * (w1 * std::sin(2.0 * kPi * t / p1 + phase_[i]) +
			       (1.0 - w1) * std::sin(2.0 * kPi * t / p2 + phase_[i + 1]));
	};
	p.yawDeg = static_cast<float>(kMaxYawDeg * wave(0, 4.3, 2.3, 0.7));
	p.rollDeg = static_cast<float>(kMaxRollDeg * wave(2, 5.1, 2.9, 0.65));
	p.shiftX = static_cast<float>(kMaxShift * wave(4, 3.7, 1.9, 0.7));
	p.shiftY = static_cast<float>(kMaxShift * 0.7 * wave(6, 4.9, 2.1, 0.6));
	return p;
}

} /* namespace facewire::tools */
