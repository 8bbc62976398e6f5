/* SPDX-License-Identifier: MIT */
/* Receiver-side keyframe state. */
#include "facewire/protocol/keyframe_decoder.h"

#include <algorithm>

#include "facewire/protocol/keyframe_coding.h"

namespace facewire::protocol {

KeyframeDecoder::KeyframeDecoder(uint8_t pointCount, std::size_t history)
	: pointCount_(pointCount), history_(std::max<std::size_t>(history, 1))
{
}

void KeyframeDecoder::reset()
{
	held_.clear();
	stats_ = {};
}

const KeyframeRecord *KeyframeDecoder::find(uint32_t frame) const
{
	auto it = std::lower_bound(held_.begin(), held_.end(), frame,
				   [](const KeyframeRecord &r, uint32_t f) { return r.frame < f; });
	return it != held_.end() && it->frame == frame ? &*it : nullptr;
}

bool KeyframeDecoder::newestFrame(uint32_t &frame) const
{
	if (held_.empty())
		return false;
	frame = held_.back().frame;
	return true;
}

void KeyframeDecoder::insert(KeyframeRecord record)
{
	auto it = std::lower_bound(held_.begin(), held_.end(), record.frame,
				   [](const KeyframeRecord &r, uint32_t f) { return r.frame < f; });
	held_.insert(it, std::move(record));
	/* The oldest go first: references only ever point back a little. */
	while (held_.size() > history_)
		held_.pop_front();
}

Result<std::vector<KeyframeRecord>, DecodeError> KeyframeDecoder::decode(const KeyframeMessage &message,
									 const ModelSynthesis *synthesis)
{
	if (message.pointCount != pointCount_)
		return unexpected(DecodeError::BadValue);

	std::vector<KeyframeRecord> fresh;
	bool missing = false;
	for (auto it = message.records.rbegin(); it != message.records.rend(); ++it) {
		if (find(it->frame)) {
			stats_.duplicates++;
			continue;
		}
		const bool model = isModelCoding(it->coding);
		const bool predictive = it->coding == KeyframeCoding::Predictive ||
					it->coding == KeyframeCoding::ModelPredictive;
		const KeyframeRecord *ref = predictive ? find(it->reference) : nullptr;
		Result<KeyframeRecord, DecodeError> r = model ? resolveModelKeyframe(*it, ref, synthesis, pointCount_)
							      : resolveKeyframe(*it, ref);
		if (!r) {
			if (r.error() != DecodeError::MissingReference)
				return unexpected(r.error());
			stats_.missingReference++;
			missing = true;
			continue;
		}
		stats_.decoded++;
		fresh.push_back(*r);
		insert(std::move(*r));
	}
	if (fresh.empty() && missing)
		return unexpected(DecodeError::MissingReference);
	return fresh;
}

} /* namespace facewire::protocol */
