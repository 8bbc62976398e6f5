/* SPDX-License-Identifier: MIT */
/* Synthetic keyframe sequences for protocol tests and the benchmark: a ~200 px face that drifts and jitters. */
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "facewire/protocol/messages.h"

namespace facewire::protocol::testing {

/*
 * 70 points in dlib order (jaw, brows, nose, eyes, mouth, two irises) on a
 * face 200 px wide centred at (256, 256), in units of quantStep/1024 px.
 */
inline std::vector<int32_t> syntheticFace(uint16_t quantStep = 512)
{
	std::vector<double> px;
	auto add = [&](double x, double y) { px.push_back(x); px.push_back(y); };
	for (int i = 0; i <= 16; i++) {	/* jaw: lower half ellipse */
		const double a = M_PI * (1.0 - i / 16.0);
		add(256 + 100 * std::cos(a), 256 + 120 * std::sin(a) * (i == 0 || i == 16 ? 0.1 : 1.0));
	}
	for (int i = 0; i < 5; i++)		/* brows */
		add(176 + 15 * i, 196 - 6 * std::sin(M_PI * i / 4));
	for (int i = 0; i < 5; i++)
		add(276 + 15 * i, 196 - 6 * std::sin(M_PI * i / 4));
	for (int i = 0; i < 4; i++)		/* nose bridge */
		add(256, 220 + 12 * i);
	for (int i = 0; i < 5; i++)		/* nostrils */
		add(236 + 10 * i, 272 + (i == 2 ? 3 : 0));
	for (int e = 0; e < 2; e++) {		/* eyes */
		const double cx = e ? 306 : 206;
		const double ox[6] = { -18, -8, 8, 18, 8, -8 }, oy[6] = { 0, -6, -6, 0, 6, 6 };
		for (int i = 0; i < 6; i++)
			add(cx + ox[i], 226 + oy[i]);
	}
	for (int i = 0; i < 12; i++) {		/* outer mouth */
		const double a = M_PI - 2 * M_PI * i / 12;
		add(256 + 40 * std::cos(a), 310 - 14 * std::sin(a));
	}
	for (int i = 0; i < 8; i++) {		/* inner mouth */
		const double a = M_PI - 2 * M_PI * i / 8;
		add(256 + 28 * std::cos(a), 310 - 5 * std::sin(a));
	}
	add(206, 226);				/* irises */
	add(306, 226);

	std::vector<int32_t> q;
	for (double v : px)
		q.push_back(static_cast<int32_t>(std::lround(v * 1024 / quantStep)));
	return q;
}

/*
 * count keyframes, frames gapStep apart: from one to the next every point
 * moves by a common translation uniform in [-maxShift, maxShift] steps plus
 * Gaussian per-coordinate noise of sigma steps, rounded to whole steps.
 */
inline std::vector<KeyframeRecord> syntheticSequence(std::size_t count, double sigma = 1.0, int maxShift = 3,
						      uint32_t seed = 1, uint32_t gapStep = 3)
{
	std::mt19937 rng(seed);
	std::normal_distribution<double> noise(0.0, sigma);
	std::uniform_int_distribution<int> shift(-maxShift, maxShift);
	std::vector<KeyframeRecord> seq;
	KeyframeRecord r{ 0, syntheticFace() };
	for (std::size_t k = 0; k < count; k++) {
		seq.push_back(r);
		const int tx = shift(rng), ty = shift(rng);
		for (std::size_t i = 0; i < r.coords.size(); i++)
			r.coords[i] += ((i & 1) ? ty : tx) + static_cast<int32_t>(std::lround(noise(rng)));
		r.frame += gapStep;
	}
	return seq;
}

} /* namespace facewire::protocol::testing */
