/* SPDX-License-Identifier: MIT */
/* Error-bounded and evenly spaced selectors on synthetic tracks with known answers. */
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "facewire/common/error_bounded_selector.h"
#include "facewire/common/even_selector.h"
#include "facewire/common/interpolation.h"
#include "facewire/common/quantization.h"

using namespace facewire::common;

namespace {

/* A still face on a 3 x 5 px grid (integer coordinates, so rounding to 1 px is exact). */
FeatureVector face(float dx = 0, float dy = 0)
{
	FeatureVector fv{};
	for (std::size_t i = 0; i < fv.size(); ++i)
		fv[i] = Point(100.0f + 3.0f * static_cast<float>(i % 17) + dx, 100.0f + 5.0f * static_cast<float>(i / 17) + dy);
	return fv;
}

struct SelectorRun {
	std::vector<KeyframeDecision> keys;
	/* For each decision, the frame whose push (or the flush, -1) emitted it. */
	std::vector<int64_t> decidedAt;
	int64_t overBound = 0;
};

SelectorRun runSelector(const std::vector<FeatureVector> &track, const ErrorBoundedConfig &cfg)
{
	ErrorBoundedSelector sel(cfg);
	SelectorRun r;
	for (std::size_t f = 0; f < track.size(); ++f) {
		sel.push(static_cast<int64_t>(f), track[f], r.keys);
		r.decidedAt.resize(r.keys.size(), static_cast<int64_t>(f));
	}
	sel.flush(r.keys);
	r.decidedAt.resize(r.keys.size(), -1);
	r.overBound = sel.framesOverBound();
	return r;
}

std::vector<int64_t> frames(const SelectorRun &r)
{
	std::vector<int64_t> f;
	for (const auto &k : r.keys)
		f.push_back(k.frame);
	return f;
}

/* What the receiver shows: eq. 2 over the dequantised keyframes. */
std::vector<FeatureVector> receiverView(const std::vector<FeatureVector> &track, const std::vector<int64_t> &keys,
					float step)
{
	auto q = [&](const FeatureVector &fv) {
		if (step <= 0)
			return fv;
		FeatureVector out;
		EXPECT_TRUE(dequantise(quantise(fv, step), step, out));
		return out;
	};
	std::vector<FeatureVector> shown(track.size());
	for (std::size_t s = 0; s + 1 < keys.size(); ++s) {
		const int64_t i = keys[s], j = keys[s + 1];
		const FeatureVector a = q(track[static_cast<std::size_t>(i)]), b = q(track[static_cast<std::size_t>(j)]);
		for (int64_t k = i; k <= j; ++k)
			shown[static_cast<std::size_t>(k)] = interpolateFeatures(a, i, b, j, k);
	}
	return shown;
}

/* The largest point error of each frame, shown against measured. */
std::vector<float> frameErrors(const std::vector<FeatureVector> &track, const std::vector<FeatureVector> &shown)
{
	std::vector<float> e(track.size(), 0.0f);
	for (std::size_t f = 0; f < track.size(); ++f)
		for (std::size_t p = 0; p < kFeaturePointCount; ++p)
			e[f] = std::max(e[f], std::hypot(shown[f][p].x - track[f][p].x, shown[f][p].y - track[f][p].y));
	return e;
}

/* A talking-head-like track: drift, a few fast moves, detector-like noise. */
std::vector<FeatureVector> randomTrack(unsigned seed, std::size_t n, float scale = 1.0f)
{
	std::mt19937 rng(seed);
	std::normal_distribution<float> noise(0.0f, 0.6f);
	std::uniform_real_distribution<float> u(0.0f, 1.0f);
	std::vector<FeatureVector> t;
	float x = 0, y = 0, vx = 0, vy = 0;
	for (std::size_t f = 0; f < n; ++f) {
		if (u(rng) < 0.1f) {
			vx = (u(rng) - 0.5f) * 6.0f;
			vy = (u(rng) - 0.5f) * 4.0f;
		}
		x += vx;
		y += vy;
		FeatureVector fv = face(x, y);
		for (auto &p : fv) {
			p.x = (p.x + noise(rng)) * scale;
			p.y = (p.y + noise(rng)) * scale;
		}
		t.push_back(fv);
	}
	return t;
}

} /* namespace */

TEST(ErrorBoundedSelector, StraightLineNeedsOnlyTheEnds)
{
	std::vector<FeatureVector> track;
	for (int f = 0; f < 10; ++f)
		track.push_back(face(2.0f * static_cast<float>(f), -1.0f * static_cast<float>(f)));
	const SelectorRun r = runSelector(track, { 20, 0.5f, ThresholdMode::Pixels, 1.0f });
	EXPECT_EQ(frames(r), (std::vector<int64_t>{ 0, 9 }));
	EXPECT_EQ(r.keys.front().reason, KeyframeReason::First);
	EXPECT_EQ(r.keys.back().reason, KeyframeReason::Flush);
	EXPECT_EQ(r.overBound, 0);
}

TEST(ErrorBoundedSelector, LookaheadCapsTheGap)
{
	std::vector<FeatureVector> track;
	for (int f = 0; f < 12; ++f)
		track.push_back(face(static_cast<float>(f)));
	const SelectorRun r = runSelector(track, { 5, 0.5f, ThresholdMode::Pixels, 1.0f });
	EXPECT_EQ(frames(r), (std::vector<int64_t>{ 0, 5, 10, 11 }));
	EXPECT_EQ(r.keys[1].reason, KeyframeReason::Bound);
	/* A full window decides on the frame that fills it: the latency is the lookahead. */
	EXPECT_EQ(r.decidedAt[1], 5);
	EXPECT_EQ(r.decidedAt[2], 10);
}

TEST(ErrorBoundedSelector, OneFrameGlanceGetsAKeyframe)
{
	/* Both irises jump 6 px for frame 10 only; everything else is still. */
	std::vector<FeatureVector> track(30, face());
	track[10][kIrisLeft].x += 6.0f;
	track[10][kIrisRight].x += 6.0f;
	const SelectorRun r = runSelector(track, { 8, 1.5f, ThresholdMode::Pixels, 1.0f });
	const auto keys = frames(r);
	/* Only keyframes at 9, 10 and 11 show the glance without smearing it over its neighbours. */
	for (int64_t k : { 9, 10, 11 })
		EXPECT_NE(std::find(keys.begin(), keys.end(), k), keys.end()) << "frame " << k;
	const auto err = frameErrors(track, receiverView(track, keys, 1.0f));
	EXPECT_LE(*std::max_element(err.begin(), err.end()), 1.5f);
	EXPECT_EQ(r.overBound, 0);
	/* Still frames elsewhere take the longest gaps: 0, 8, 9, 10, 11, 19, 27, 29. */
	EXPECT_EQ(keys, (std::vector<int64_t>{ 0, 8, 9, 10, 11, 19, 27, 29 }));
}

TEST(ErrorBoundedSelector, ShortBlinkIsDecidedEarly)
{
	/* The upper eyelids close by 5 px over frames 4..5 and open again; lookahead 15. */
	std::vector<FeatureVector> track(20, face());
	for (int f : { 4, 5 })
		for (std::size_t p : { 37, 38, 43, 44 })
			track[static_cast<std::size_t>(f)][p].y += 5.0f;
	const SelectorRun r = runSelector(track, { 15, 1.0f, ThresholdMode::Pixels, 1.0f });
	const auto keys = frames(r);
	EXPECT_NE(std::find(keys.begin(), keys.end(), 4), keys.end());
	EXPECT_NE(std::find(keys.begin(), keys.end(), 5), keys.end());
	/* The keyframe before the blink is known once the blink is seen, not 15 frames later. */
	ASSERT_GE(r.keys.size(), 2u);
	EXPECT_EQ(r.keys[1].frame, 3);
	EXPECT_LE(r.decidedAt[1], 5);
	EXPECT_EQ(r.overBound, 0);
}

TEST(ErrorBoundedSelector, ErrorNeverAboveTheBoundWhenTheLookaheadAllowsIt)
{
	for (unsigned seed = 1; seed <= 6; ++seed) {
		for (int lookahead : { 2, 5, 9, 20 }) {
			for (float step : { 0.0f, 1.0f, 2.0f }) {
				/* Rounding alone is up to step * sqrt(2) / 2: a bound above that can always be kept. */
				const float eps = std::max(1.5f, step * 0.75f);
				const auto track = randomTrack(seed, 150);
				const SelectorRun r = runSelector(track, { lookahead, eps, ThresholdMode::Pixels, step });
				const auto keys = frames(r);
				ASSERT_EQ(keys.front(), 0);
				ASSERT_EQ(keys.back(), 149);
				for (std::size_t s = 1; s < keys.size(); ++s) {
					EXPECT_GT(keys[s], keys[s - 1]);
					EXPECT_LE(keys[s] - keys[s - 1], lookahead);
					/* A decision never waits longer than the lookahead after the keyframe before. */
					if (r.decidedAt[s] >= 0) {
						EXPECT_LE(r.decidedAt[s] - keys[s - 1], lookahead);
					}
				}
				const auto err = frameErrors(track, receiverView(track, keys, step));
				EXPECT_LE(*std::max_element(err.begin(), err.end()), eps)
					<< "seed " << seed << " N " << lookahead << " step " << step;
				EXPECT_EQ(r.overBound, 0);
			}
		}
	}
}

TEST(ErrorBoundedSelector, ALongerLookaheadOrALooserBoundNeverNeedsMoreKeyframesHere)
{
	const auto track = randomTrack(7, 300);
	const auto count = [&](int n, float eps) { return runSelector(track, { n, eps, ThresholdMode::Pixels, 1.0f }).keys.size(); };
	EXPECT_LE(count(10, 2.0f), count(5, 2.0f));
	EXPECT_LE(count(5, 3.0f), count(5, 1.5f));
	/* And far fewer than every frame: the point of the selector. */
	EXPECT_LT(count(10, 3.0f), track.size() / 2);
}

TEST(ErrorBoundedSelector, InterOcularBoundScalesWithTheFace)
{
	/* The same motion at twice the size, with the bound in IOD, picks the same frames (no rounding). */
	const auto small = randomTrack(3, 120, 1.0f), large = randomTrack(3, 120, 2.0f);
	const float iod = interOcularDistance(small[0]);
	ASSERT_GT(iod, 0.0f);
	const ErrorBoundedConfig cfg{ 8, 2.0f / iod, ThresholdMode::InterOcular, 0.0f };
	EXPECT_EQ(frames(runSelector(small, cfg)), frames(runSelector(large, cfg)));
	/* And in px the larger face needs more keyframes for the same 2 px. */
	EXPECT_GT(runSelector(large, { 8, 2.0f, ThresholdMode::Pixels, 0.0f }).keys.size(),
		  runSelector(small, { 8, 2.0f, ThresholdMode::Pixels, 0.0f }).keys.size());
}

TEST(ErrorBoundedSelector, WhenTheBoundCannotBeKeptItSaysSoAndKeepsTheLeastError)
{
	/* Every coordinate sits 0.4 px off the 1 px grid: rounding alone exceeds a 0.1 px bound. */
	std::vector<FeatureVector> track(11, face(0.4f, 0.0f));
	const SelectorRun r = runSelector(track, { 5, 0.1f, ThresholdMode::Pixels, 1.0f });
	/* Every candidate shows the same 0.4 px, so the longest gap is as good as any. */
	EXPECT_EQ(frames(r), (std::vector<int64_t>{ 0, 5, 10 }));
	EXPECT_EQ(r.keys[1].reason, KeyframeReason::BoundMissed);
	EXPECT_EQ(r.overBound, 11);
}

TEST(ErrorBoundedSelector, FlushEndsOnTheLastFrameAndKeepsTheBound)
{
	std::vector<FeatureVector> track;
	for (int f = 0; f < 7; ++f)
		track.push_back(face(f < 3 ? 0.0f : 4.0f * static_cast<float>(f - 2)));
	const SelectorRun r = runSelector(track, { 20, 0.5f, ThresholdMode::Pixels, 1.0f });
	/* Still to frame 2, then 4 px a frame: the corner at 2 needs a keyframe. */
	EXPECT_EQ(frames(r), (std::vector<int64_t>{ 0, 2, 6 }));
	EXPECT_EQ(r.keys.back().reason, KeyframeReason::Flush);
	/* The next push starts a new stream. */
	ErrorBoundedSelector sel({ 5, 1.0f, ThresholdMode::Pixels, 1.0f });
	std::vector<KeyframeDecision> out;
	sel.push(0, face(), out);
	sel.flush(out);
	sel.push(10, face(), out);
	ASSERT_EQ(out.size(), 2u);
	EXPECT_EQ(out[1].frame, 10);
	EXPECT_EQ(out[1].reason, KeyframeReason::First);
}

TEST(ErrorBoundedSelector, QuantisationIsPartOfTheModel)
{
	/* Chosen on unrounded points, the keyframes break a 1 px bound once the wire rounds them; modelled, they keep it. */
	std::vector<FeatureVector> track;
	for (int f = 0; f < 200; ++f)
		track.push_back(face(8.0f * std::sin(static_cast<float>(f) / 6.0f), 5.0f * std::cos(static_cast<float>(f) / 9.0f)));
	const auto ignoring = runSelector(track, { 10, 1.0f, ThresholdMode::Pixels, 0.0f });
	const auto errIgnoring = frameErrors(track, receiverView(track, frames(ignoring), 1.0f));
	EXPECT_GT(*std::max_element(errIgnoring.begin(), errIgnoring.end()), 1.0f);
	const auto modelled = runSelector(track, { 10, 1.0f, ThresholdMode::Pixels, 1.0f });
	const auto err = frameErrors(track, receiverView(track, frames(modelled), 1.0f));
	EXPECT_LE(*std::max_element(err.begin(), err.end()), 1.0f);
}

TEST(EvenSelector, FractionalPeriodHitsAnyCount)
{
	EvenSelector sel(2.5);
	std::vector<int64_t> keys;
	for (int64_t f = 0; f < 11; ++f)
		if (auto d = sel.push(f))
			keys.push_back(d->frame);
	if (auto d = sel.flush())
		keys.push_back(d->frame);
	/* round(i * 2.5): 0, 3 (2.5 rounds away from zero), 5, 8, 10. */
	EXPECT_EQ(keys, (std::vector<int64_t>{ 0, 3, 5, 8, 10 }));
}

TEST(EvenSelector, FlushAddsTheLastFrameOnce)
{
	EvenSelector sel(4);
	std::vector<int64_t> keys;
	for (int64_t f = 0; f < 6; ++f)
		if (auto d = sel.push(f))
			keys.push_back(d->frame);
	auto d = sel.flush();
	ASSERT_TRUE(d.has_value());
	EXPECT_EQ(d->frame, 5);
	EXPECT_EQ(d->reason, KeyframeReason::Flush);
	EXPECT_EQ(keys, (std::vector<int64_t>{ 0, 4 }));
	EXPECT_FALSE(sel.flush().has_value());
	/* Period below 1 means every frame. */
	EvenSelector every(0.2);
	int n = 0;
	for (int64_t f = 0; f < 4; ++f)
		n += every.push(f).has_value();
	EXPECT_EQ(n, 4);
}
