/* SPDX-License-Identifier: MIT */
/* Sender-side keyframe state. */
#include "facewire/protocol/keyframe_encoder.h"

#include <algorithm>

#include "facewire/protocol/keyframe_coding.h"

namespace facewire::protocol {

KeyframeEncoder::KeyframeEncoder(const KeyframeEncoderConfig &config)
	: config_(config), active_(config.redundancy), period_(config.intraPeriod)
{
}

void KeyframeEncoder::setRedundancy(unsigned records)
{
	active_ = std::clamp(records, 1u, std::max(1u, config_.redundancy));
}

void KeyframeEncoder::reset()
{
	last_.reset();
	sent_.clear();
	count_ = 0;
	forceIntra_ = false;
}

bool KeyframeEncoder::modelCodesValid(const KeyframeModelCodes &m) const
{
	if (m.tag >= kModelTags || m.codes.size() < 4 || m.codes.size() > 4 + kMaxRecordModes)
		return false;
	int previous = -1;
	for (const ResidualPoint &p : m.residual) {
		if (p.index >= config_.pointCount || static_cast<int>(p.index) <= previous)
			return false;
		previous = p.index;
	}
	return true;
}

std::optional<EncodeError> KeyframeEncoder::check(const KeyframeRecord &record) const
{
	if (config_.pointCount == 0 || config_.redundancy == 0 || config_.redundancy > kMaxRecords)
		return EncodeError::BadValue;
	if (record.coords.size() != 2 * static_cast<std::size_t>(config_.pointCount))
		return EncodeError::BadValue;
	for (int32_t v : record.coords)
		if (v < kCoordMin || v > kCoordMax)
			return EncodeError::BadValue;
	/* Slack is both bounds or none, around the coordinates and inside the wire's range. */
	if (record.low.size() != record.high.size() || (!record.low.empty() && record.low.size() != record.coords.size()))
		return EncodeError::BadValue;
	for (std::size_t i = 0; i < record.low.size(); i++)
		if (record.low[i] < kCoordMin || record.high[i] > kCoordMax || record.low[i] > record.coords[i] ||
		    record.high[i] < record.coords[i])
			return EncodeError::BadValue;
	if (last_ && record.frame <= last_->frame)
		return EncodeError::BadOrder;
	if (record.model && !modelCodesValid(*record.model))
		return EncodeError::BadValue;
	return std::nullopt;
}

Result<KeyframeMessage, EncodeError> KeyframeEncoder::encode(const KeyframeRecord &record)
{
	if (const auto error = check(record))
		return unexpected(*error);

	const bool periodic = period_ != 0 && count_ % period_ == 0;
	const bool intra = !last_ || forceIntra_ || periodic;
	KeyframeRecord kept = record;
	CodedKeyframe coded;
	if (record.model) {
		coded = codeModel(record, intra ? nullptr : &*last_);
		if (!modelInRange(coded))
			kept.model.reset();
	}
	if (!kept.model) {
		if (!intra)
			kept.coords = chooseWithinSlack(record, *last_, config_.prediction);
		coded = intra ? codeIntra(kept) : codePredictive(kept, *last_, config_.prediction);
		if (!intra && !predictiveInRange(coded))
			coded = codeIntra(kept);
	}
	kept.low.clear();
	kept.high.clear();

	sent_.push_front(std::move(coded));
	while (sent_.size() > config_.redundancy)
		sent_.pop_back();
	/* What the receiver will hold: a POINTS record in place of a model one has no codes to predict from. */
	last_ = std::move(kept);
	count_++;
	forceIntra_ = false;

	KeyframeMessage m;
	m.pointCount = config_.pointCount;
	m.records.assign(sent_.begin(), sent_.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(active_, sent_.size())));
	return m;
}

} /* namespace facewire::protocol */
