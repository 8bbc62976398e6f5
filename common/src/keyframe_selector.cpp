/* SPDX-License-Identifier: MIT */
/* Streaming form of the paper's Fig. 3 keyframe selection. */
#include "facewire/common/keyframe_selector.h"

#include <algorithm>
#include <cmath>

namespace facewire::common {

KeyframeSelector::KeyframeSelector(const SelectorConfig &config)
	: config_(config)
{
	/* With N < 3 offsets 2..N-1 are empty: no reversal can be tested and every N-th frame is a keyframe. */
	config_.lookahead = std::max(config_.lookahead, 1);
}

std::optional<KeyframeDecision> KeyframeSelector::push(int64_t frame, const Criteria &criteria, float iod)
{
	if (window_.empty()) {
		window_.push_back({ frame, criteria, iod });
		anchorIod_ = iod;
		return KeyframeDecision{ frame, KeyframeReason::First, -1 };
	}

	window_.push_back({ frame, criteria, iod });
	const std::size_t newest = window_.size() - 1;
	const std::size_t n = static_cast<std::size_t>(config_.lookahead);

	/* The newest frame completes the test of the peak one offset before it. */
	const std::size_t peak = newest - 1;
	if (peak >= 2 && peak <= n - 1) {
		const float threshold = config_.mode == ThresholdMode::Pixels
						? config_.threshold
						: config_.threshold * anchorIod_;
		for (std::size_t j = 0; j < kCriteriaCount; ++j) {
			const float d1 = window_[peak - 1].criteria[j] - window_[peak].criteria[j];
			const float d2 = window_[peak].criteria[j] - window_[peak + 1].criteria[j];
			if (d1 * d2 < 0 && std::abs(d1 - d2) >= threshold)
				return take(peak, KeyframeReason::Reversal, static_cast<int>(j));
		}
	}

	if (newest >= n)
		return take(n, KeyframeReason::Lookahead, -1);

	return std::nullopt;
}

std::optional<KeyframeDecision> KeyframeSelector::flush()
{
	std::optional<KeyframeDecision> out;
	if (window_.size() > 1)
		out = KeyframeDecision{ window_.back().frame, KeyframeReason::Flush, -1 };
	window_.clear();
	return out;
}

KeyframeDecision KeyframeSelector::take(std::size_t offset, KeyframeReason reason, int criterion)
{
	window_.erase(window_.begin(), window_.begin() + static_cast<std::ptrdiff_t>(offset));
	/* The new keyframe's scale sets the relative threshold until the next one. */
	anchorIod_ = window_.front().iod;
	return KeyframeDecision{ window_.front().frame, reason, criterion };
}

} /* namespace facewire::common */
