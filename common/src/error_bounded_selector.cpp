/* SPDX-License-Identifier: MIT */
/* Keyframes chosen so that the receiver's interpolation stays within a bound. */
#include "facewire/common/error_bounded_selector.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "facewire/common/interpolation.h"
#include "facewire/common/quantization.h"

namespace facewire::common {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

/*
 * An early decision claims that no later frame can end the segment; float
 * rounding of the boxes must not make that claim wrongly, so a box counts as
 * empty only by more than this (px per frame, plus a relative part).
 */
constexpr float kBoxSlack = 1e-4f;
constexpr float kBoxSlackRelative = 1e-6f;

bool disjoint(float lo, float hi)
{
	return lo - hi > kBoxSlack + kBoxSlackRelative * (std::abs(lo) + std::abs(hi));
}

float pointError(const Point &shown, const Point &ref)
{
	/* Pixel-scale values cannot overflow, so the plain root (hypot is several times slower). */
	const float dx = shown.x - ref.x, dy = shown.y - ref.y;
	return std::sqrt(dx * dx + dy * dy);
}

} /* namespace */

ErrorBoundedSelector::ErrorBoundedSelector(const ErrorBoundedConfig &config)
	: config_(config)
{
	config_.lookahead = std::max(config_.lookahead, 1);
	/* A NaN or negative bound would make every comparison false: treat it as 0. */
	if (!(config_.maxError >= 0.0f))
		config_.maxError = 0.0f;
	if (!(config_.quantStep >= 0.0f))
		config_.quantStep = 0.0f;
}

void ErrorBoundedSelector::push(int64_t frame, const FeatureVector &sent, const FeatureVector &reference,
				std::vector<KeyframeDecision> &out)
{
	Entry e{ frame, sent, reference, 0.0f };
	if (config_.quantStep > 0.0f) {
		const std::vector<int32_t> q = quantise(sent, config_.quantStep);
		/* quantise always yields 2 * kFeaturePointCount values, so this cannot fail. */
		(void)dequantise(q, config_.quantStep, e.received);
	}
	e.eps = config_.unit == ThresholdMode::Pixels ? config_.maxError
						       : config_.maxError * interOcularDistance(reference);

	if (window_.empty()) {
		window_.push_back(e);
		rebuildBoxes();
		/* The first keyframe's own rounding error is all the receiver shows of it. */
		for (std::size_t p = 0; p < kFeaturePointCount; ++p) {
			if (pointError(e.received[p], e.reference[p]) > e.eps) {
				++framesOverBound_;
				break;
			}
		}
		out.push_back({ frame, KeyframeReason::First, -1 });
		return;
	}

	window_.push_back(e);
	narrow(window_.size() - 1);

	const std::size_t n = static_cast<std::size_t>(config_.lookahead);
	while (window_.size() > 1) {
		const bool full = window_.size() - 1 >= n;
		if (!full && !(boxesEmpty_ && !hopeless_))
			break;
		/*
		 * Early, only a frame that keeps the bound is taken; when none can,
		 * waiting for the full window costs no more delay than the lookahead
		 * and finds the gap with the least error instead of a keyframe a frame.
		 */
		if (!decide(std::min(window_.size() - 1, n), !full, out)) {
			hopeless_ = true;
			break;
		}
	}
}

void ErrorBoundedSelector::flush(std::vector<KeyframeDecision> &out)
{
	const std::size_t before = out.size();
	while (window_.size() > 1)
		(void)decide(window_.size() - 1, false, out);
	/* The last frame ends the run whatever the bound said; say so, as the paper's selector does. */
	if (out.size() > before && out.back().reason == KeyframeReason::Bound)
		out.back().reason = KeyframeReason::Flush;
	window_.clear();
}

float ErrorBoundedSelector::worstExcess(std::size_t end, float stopAbove) const
{
	const Entry &a = window_[0];
	const Entry &b = window_[end];
	float worst = -kInf;
	for (std::size_t p = 0; p < kFeaturePointCount; ++p)
		worst = std::max(worst, pointError(b.received[p], b.reference[p]) - b.eps);
	for (std::size_t i = 1; i < end && worst <= stopAbove; ++i) {
		const Entry &k = window_[i];
		const FeatureVector shown = interpolateFeatures(a.received, a.frame, b.received, b.frame, k.frame);
		for (std::size_t p = 0; p < kFeaturePointCount; ++p)
			worst = std::max(worst, pointError(shown[p], k.reference[p]) - k.eps);
	}
	return worst;
}

bool ErrorBoundedSelector::decide(std::size_t last, bool onlyIfKept, std::vector<KeyframeDecision> &out)
{
	/* The furthest frame that keeps the bound; failing that, the least worst excess (furthest on ties). */
	std::size_t chosen = 0;
	float best = kInf;
	/* First pass: only whether a candidate keeps the bound, rejecting most by their velocity alone. */
	for (std::size_t end = last; end >= 1 && !chosen; --end) {
		if (mayKeep(end) && worstExcess(end, 0.0f) <= 0.0f) {
			chosen = end;
			best = 0.0f;
		}
	}
	if (!chosen && onlyIfKept)
		return false;
	/* None does: the least worst excess, furthest on ties. */
	if (!chosen) {
		for (std::size_t end = last; end >= 1; --end) {
			const float worst = worstExcess(end, best);
			if (worst < best) {
				best = worst;
				chosen = end;
			}
		}
	}
	const bool kept = best <= 0.0f;
	if (!kept) {
		/* Count what the receiver will show over the bound on this segment. */
		const Entry &a = window_[0];
		const Entry &b = window_[chosen];
		for (std::size_t i = 1; i <= chosen; ++i) {
			const Entry &k = window_[i];
			const FeatureVector shown = i == chosen ? b.received
								: interpolateFeatures(a.received, a.frame, b.received,
										      b.frame, k.frame);
			for (std::size_t p = 0; p < kFeaturePointCount; ++p) {
				if (pointError(shown[p], k.reference[p]) > k.eps) {
					++framesOverBound_;
					break;
				}
			}
		}
	}
	out.push_back({ window_[chosen].frame, kept ? KeyframeReason::Bound : KeyframeReason::BoundMissed, -1 });
	window_.erase(window_.begin(), window_.begin() + static_cast<std::ptrdiff_t>(chosen));
	rebuildBoxes();
	return true;
}

void ErrorBoundedSelector::narrow(std::size_t index)
{
	if (prefix_.size() < index + 1)
		prefix_.resize(index + 1);
	prefix_[index] = prefix_[index - 1];
	const Entry &a = window_[0];
	const Entry &k = window_[index];
	const int64_t d = k.frame - a.frame;
	/* Frames out of order say nothing about a velocity. */
	if (d <= 0)
		return;
	const float inv = 1.0f / static_cast<float>(d);
	const float h = k.eps * inv;
	for (std::size_t p = 0; p < kFeaturePointCount; ++p) {
		Box &box = prefix_[index][p];
		const float cx = (k.reference[p].x - a.received[p].x) * inv;
		const float cy = (k.reference[p].y - a.received[p].y) * inv;
		box.loX = std::max(box.loX, cx - h);
		box.hiX = std::min(box.hiX, cx + h);
		box.loY = std::max(box.loY, cy - h);
		box.hiY = std::min(box.hiY, cy + h);
		if (disjoint(box.loX, box.hiX) || disjoint(box.loY, box.hiY))
			boxesEmpty_ = true;
	}
}

void ErrorBoundedSelector::rebuildBoxes()
{
	prefix_.resize(std::max<std::size_t>(window_.size(), 1));
	prefix_[0].fill({ -kInf, kInf, -kInf, kInf });
	boxesEmpty_ = false;
	hopeless_ = false;
	for (std::size_t i = 1; i < window_.size(); ++i)
		narrow(i);
}

bool ErrorBoundedSelector::mayKeep(std::size_t end) const
{
	const Entry &a = window_[0];
	const Entry &b = window_[end];
	const int64_t d = b.frame - a.frame;
	if (d <= 0 || end < 2 || end - 1 >= prefix_.size())
		return true;
	const float inv = 1.0f / static_cast<float>(d);
	for (std::size_t p = 0; p < kFeaturePointCount; ++p) {
		const Box &box = prefix_[end - 1][p];
		const float vx = (b.received[p].x - a.received[p].x) * inv;
		const float vy = (b.received[p].y - a.received[p].y) * inv;
		if (disjoint(box.loX, vx) || disjoint(vx, box.hiX) || disjoint(box.loY, vy) || disjoint(vy, box.hiY))
			return false;
	}
	return true;
}

} /* namespace facewire::common */
