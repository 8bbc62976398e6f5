/* SPDX-License-Identifier: MIT */
/* Keyframe selection over analysed frames. */
#include "facewire/sender/keyframe_pipeline.h"

#include <algorithm>

#include "facewire/common/criteria.h"

namespace facewire::sender {

KeyframePipeline::Selector KeyframePipeline::makeSelector(const common::SelectorConfig &config)
{
	switch (config.kind) {
	case common::SelectorKind::Even:
		return common::EvenSelector(static_cast<double>(config.lookahead));
	case common::SelectorKind::ErrorBounded:
		return common::ErrorBoundedSelector(
			{ config.lookahead, config.maxError, config.errorUnit, config.quantStep });
	case common::SelectorKind::Paper:
		break;
	}
	return common::KeyframeSelector(config);
}

KeyframePipeline::KeyframePipeline(const common::SelectorConfig &config, KeyframeMode mode)
	: mode_(mode), selector_(makeSelector(config)),
	  keep_(static_cast<std::size_t>(std::max(config.lookahead, 1)) + 1)
{
}

void KeyframePipeline::push(int64_t frame, bool faceFound, const common::FeatureVector &points,
			    std::vector<Keyframe> &out)
{
	push(frame, faceFound, points, points, out);
}

void KeyframePipeline::push(int64_t frame, bool faceFound, const common::FeatureVector &points,
			    const common::FeatureVector &selectionPoints, std::vector<Keyframe> &out)
{
	current_ = frame;
	if (!faceFound) {
		flushSelector(out);
		recent_.clear();
		lastEmitted_ = -1;
		return;
	}

	if (mode_ == KeyframeMode::Every) {
		out.push_back({ frame, points, common::KeyframeReason::Lookahead, frame, lastEmitted_ });
		lastEmitted_ = frame;
		return;
	}

	recent_.push_back({ frame, points });
	if (recent_.size() > keep_)
		recent_.pop_front();

	decisions_.clear();
	if (auto *paper = std::get_if<common::KeyframeSelector>(&selector_)) {
		if (auto d = paper->push(frame, common::computeCriteria(selectionPoints),
					 common::interOcularDistance(selectionPoints)))
			decisions_.push_back(*d);
	} else if (auto *even = std::get_if<common::EvenSelector>(&selector_)) {
		if (auto d = even->push(frame))
			decisions_.push_back(*d);
	} else if (auto *bounded = std::get_if<common::ErrorBoundedSelector>(&selector_)) {
		/* The bound is on what is sent, against the best estimate of where the points are. */
		bounded->push(frame, points, selectionPoints, decisions_);
	}
	for (const auto &d : decisions_)
		emit(d, out);
}

void KeyframePipeline::finish(std::vector<Keyframe> &out)
{
	flushSelector(out);
	recent_.clear();
	lastEmitted_ = -1;
}

int64_t KeyframePipeline::framesOverBound() const
{
	const auto *bounded = std::get_if<common::ErrorBoundedSelector>(&selector_);
	return bounded ? bounded->framesOverBound() : 0;
}

void KeyframePipeline::flushSelector(std::vector<Keyframe> &out)
{
	decisions_.clear();
	if (auto *paper = std::get_if<common::KeyframeSelector>(&selector_)) {
		if (auto d = paper->flush())
			decisions_.push_back(*d);
	} else if (auto *even = std::get_if<common::EvenSelector>(&selector_)) {
		if (auto d = even->flush())
			decisions_.push_back(*d);
	} else if (auto *bounded = std::get_if<common::ErrorBoundedSelector>(&selector_)) {
		bounded->flush(decisions_);
	}
	for (const auto &d : decisions_)
		emit(d, out);
}

void KeyframePipeline::emit(const common::KeyframeDecision &d, std::vector<Keyframe> &out)
{
	const auto it = std::find_if(recent_.begin(), recent_.end(),
				     [&](const Held &h) { return h.frame == d.frame; });
	/* The selector never looks back further than N frames, which recent_ holds. */
	if (it == recent_.end())
		return;
	out.push_back({ d.frame, it->points, d.reason, current_, lastEmitted_ });
	lastEmitted_ = d.frame;
}

int64_t keyframeSlackFrames(const Keyframe &k, int lookahead)
{
	if (k.previous < 0)
		return 0;
	return std::max<int64_t>(0, k.previous + lookahead - k.decidedAt);
}

} /* namespace facewire::sender */
