/* SPDX-License-Identifier: MIT */
/* Keyframe selection over analysed frames. */
#include "facewire/sender/keyframe_pipeline.h"

#include <algorithm>

#include "facewire/common/criteria.h"

namespace facewire::sender {

KeyframePipeline::KeyframePipeline(const common::SelectorConfig &config, KeyframeMode mode)
	: mode_(mode), selector_(config),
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
	if (!faceFound) {
		if (auto d = selector_.flush())
			emit(*d, out);
		recent_.clear();
		return;
	}

	if (mode_ == KeyframeMode::Every) {
		out.push_back({ frame, points, common::KeyframeReason::Lookahead });
		return;
	}

	recent_.push_back({ frame, points });
	if (recent_.size() > keep_)
		recent_.pop_front();

	if (auto d = selector_.push(frame, common::computeCriteria(selectionPoints),
				    common::interOcularDistance(selectionPoints)))
		emit(*d, out);
}

void KeyframePipeline::finish(std::vector<Keyframe> &out)
{
	if (auto d = selector_.flush())
		emit(*d, out);
	recent_.clear();
}

void KeyframePipeline::emit(const common::KeyframeDecision &d, std::vector<Keyframe> &out)
{
	const auto it = std::find_if(recent_.begin(), recent_.end(),
				     [&](const Held &h) { return h.frame == d.frame; });
	/* The selector never looks back further than N frames, which recent_ holds. */
	if (it != recent_.end())
		out.push_back({ d.frame, it->points, d.reason });
}

} /* namespace facewire::sender */
