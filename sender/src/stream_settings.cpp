/* SPDX-License-Identifier: MIT */
/* SESSION parameters from stream settings: one mapping for the daemon and the eval tool. */
#include "facewire/sender/stream_settings.h"

#include <cmath>

namespace facewire::sender {

protocol::SessionParams sessionParams(const StreamSettings &settings, cv::Size size, double fps, int64_t baseFrame)
{
	protocol::SessionParams p;
	p.width = static_cast<uint16_t>(size.width);
	p.height = static_cast<uint16_t>(size.height);
	/* 25/1 and 30000/1001 survive exactly; anything else to the nearest 1/1001. */
	p.frameRateDen = std::abs(fps - std::round(fps)) < 1e-6 ? 1 : 1001;
	p.frameRateNum = static_cast<uint32_t>(std::lround(fps * p.frameRateDen));
	p.quantStep = static_cast<uint16_t>(std::lround(settings.quantStep * 1024.0f));
	p.lookahead = static_cast<uint8_t>(settings.selector.lookahead);
	p.thresholdMode = settings.selector.mode == common::ThresholdMode::Pixels ? protocol::ThresholdMode::Pixels
										  : protocol::ThresholdMode::RelativeIod;
	p.threshold = static_cast<uint32_t>(std::lround(settings.selector.threshold * protocol::kThresholdUnitsPerUnit));
	p.baseFrame = static_cast<uint32_t>(baseFrame);
	return p;
}

} /* namespace facewire::sender */
