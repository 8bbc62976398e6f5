/* SPDX-License-Identifier: MIT */
/* SESSION parameters from stream settings: one mapping for the daemon and the eval tool. */
#include "facewire/sender/stream_settings.h"

#include <charconv>
#include <cmath>

#include <fmt/format.h>

namespace facewire::sender {

common::Result<common::SelectorConfig, std::string> selectorFromFlags(const StreamSettings &settings,
								      std::string_view kind,
								      std::string_view maxError)
{
	common::SelectorConfig sel = settings.selector;
	sel.quantStep = settings.quantStep;
	if (kind == "paper")
		sel.kind = common::SelectorKind::Paper;
	else if (kind == "even")
		sel.kind = common::SelectorKind::Even;
	else if (kind == "error-bounded")
		sel.kind = common::SelectorKind::ErrorBounded;
	else
		return common::unexpected(fmt::format("--selector {}: expected paper, even or error-bounded", kind));

	if (maxError.empty())
		return sel;
	std::string_view unit;
	float value = 0;
	/* from_chars for float is in GCC 11+; the text is ASCII so no locale gets in the way. */
	const auto [end, ec] = std::from_chars(maxError.data(), maxError.data() + maxError.size(), value);
	if (ec == std::errc())
		unit = maxError.substr(static_cast<std::size_t>(end - maxError.data()));
	const bool percent = unit == "%iod" || unit == "%IOD" || unit == "%";
	if (ec != std::errc() || !(unit.empty() || unit == "px" || percent) || !(value > 0) || !std::isfinite(value))
		return common::unexpected(fmt::format("--max-error {}: expected a positive bound, e.g. 1.5px or 2%iod", maxError));
	sel.maxError = percent ? value / 100.0f : value;
	sel.errorUnit = percent ? common::ThresholdMode::InterOcular : common::ThresholdMode::Pixels;
	return sel;
}

const std::map<std::string, protocol::PointPrediction> &pointPredictionNames()
{
	static const std::map<std::string, protocol::PointPrediction> names = {
		{ "chain", protocol::PointPrediction::Chain },
		{ "tree", protocol::PointPrediction::Tree },
	};
	return names;
}

const char *selectorKindName(common::SelectorKind kind)
{
	switch (kind) {
	case common::SelectorKind::Even:
		return "even";
	case common::SelectorKind::ErrorBounded:
		return "error-bounded";
	case common::SelectorKind::Paper:
		break;
	}
	return "paper";
}

OperatingPointFlags operatingPointFlags(OperatingPoint point)
{
	const StreamSettings paper;
	if (point == OperatingPoint::Thin)
		return { 7, "error-bounded", "14px", 1.5f, 1.0f };
	return { paper.selector.lookahead, "paper", "", paper.quantStep, paper.coordTolerance };
}

common::Result<OperatingPoint, std::string> operatingPointFromFlag(std::string_view name, double maxKbps)
{
	if (name == "paper")
		return OperatingPoint::Paper;
	if (name == "thin")
		return OperatingPoint::Thin;
	if (name == "auto")
		return maxKbps > 0 && maxKbps < kThinPointBelowKbps ? OperatingPoint::Thin : OperatingPoint::Paper;
	return common::unexpected(fmt::format("--operating-point {}: expected auto, paper or thin", name));
}

const char *operatingPointName(OperatingPoint point)
{
	return point == OperatingPoint::Thin ? "thin" : "paper";
}

void fillFromOperatingPoint(OperatingPoint point, const GivenFlags &given, StreamSettings &settings,
			    std::string &selector, std::string &maxError)
{
	const OperatingPointFlags f = operatingPointFlags(point);
	if (!given.lookahead)
		settings.selector.lookahead = f.lookahead;
	if (!given.selector)
		selector = f.selector;
	if (!given.maxError)
		maxError = f.maxError;
	if (!given.quantStep)
		settings.quantStep = f.quantStep;
	if (!given.coordTolerance)
		settings.coordTolerance = f.coordTolerance;
}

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
