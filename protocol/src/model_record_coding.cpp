/* SPDX-License-Identifier: MIT */
/* MODEL records over the range coder. */
#include "facewire/protocol/model_record_coding.h"

namespace facewire::protocol {

ModelRecordContexts::ModelRecordContexts(const ModelRecordPriors &priors)
	: residualFlag_(static_cast<uint16_t>((priors.residualFlag == 0 ? 1 : priors.residualFlag) * 16 + 8)),
	  residualCount_(toModelInit(priors.residualCount)), residualGap_(toModelInit(priors.residualGap)),
	  residualDelta_(toModelInit(priors.residualDelta))
{
	for (std::size_t i = 0; i < pose_.size(); i++)
		pose_[i] = IntModel(toModelInit(priors.pose[i]));
	coefficients_.reserve(priors.coefficients.size());
	for (const IntPrior &p : priors.coefficients)
		coefficients_.emplace_back(toModelInit(p));
}

bool encodeModelRecord(RangeEncoder &enc, ModelRecordContexts &contexts, const ModelRecordValues &values)
{
	if (values.coefficients.size() != contexts.coefficients_.size() || values.residual.size() > 255 ||
	    contexts.coefficients_.size() > kMaxRecordModes)
		return false;
	for (std::size_t i = 0; i < values.pose.size(); i++)
		if (!encodeInt(enc, contexts.pose_[i], values.pose[i]))
			return false;
	for (std::size_t k = 0; k < values.coefficients.size(); k++)
		if (!encodeInt(enc, contexts.coefficients_[k], values.coefficients[k]))
			return false;
	enc.encodeBit(contexts.residualFlag_, !values.residual.empty());
	if (values.residual.empty())
		return true;
	if (!encodeUnsigned(enc, contexts.residualCount_, static_cast<uint32_t>(values.residual.size() - 1)))
		return false;
	int previous = -1;
	for (const ResidualPoint &r : values.residual) {
		if (static_cast<int>(r.index) <= previous)
			return false;
		if (!encodeUnsigned(enc, contexts.residualGap_, static_cast<uint32_t>(r.index - previous - 1)) ||
		    !encodeInt(enc, contexts.residualDelta_, r.dx) || !encodeInt(enc, contexts.residualDelta_, r.dy))
			return false;
		previous = r.index;
	}
	return true;
}

Result<ModelRecordValues, DecodeError> decodeModelRecord(RangeDecoder &dec, ModelRecordContexts &contexts,
							 std::size_t pointCount)
{
	ModelRecordValues v;
	/* Contexts built from priors off the wire: their count is the sender's claim. */
	if (contexts.coefficients_.size() > kMaxRecordModes)
		return unexpected(DecodeError::TooLarge);
	for (std::size_t i = 0; i < v.pose.size(); i++) {
		auto x = decodeInt(dec, contexts.pose_[i]);
		if (!x)
			return unexpected(x.error());
		v.pose[i] = *x;
	}
	v.coefficients.resize(contexts.coefficients_.size());
	for (std::size_t k = 0; k < v.coefficients.size(); k++) {
		auto x = decodeInt(dec, contexts.coefficients_[k]);
		if (!x)
			return unexpected(x.error());
		v.coefficients[k] = *x;
	}
	const bool residual = dec.decodeBit(contexts.residualFlag_) != 0;
	if (dec.exhausted())
		return unexpected(DecodeError::Truncated);
	if (!residual)
		return v;
	auto count = decodeUnsigned(dec, contexts.residualCount_);
	if (!count)
		return unexpected(count.error());
	/* Checked before anything is reserved: the count comes from the wire. */
	if (*count + 1 > pointCount || *count + 1 > 255)
		return unexpected(DecodeError::BadValue);
	v.residual.reserve(*count + 1);
	uint64_t next = 0;
	for (uint32_t i = 0; i <= *count; i++) {
		auto gap = decodeUnsigned(dec, contexts.residualGap_);
		if (!gap)
			return unexpected(gap.error());
		const uint64_t index = next + *gap;
		if (index >= pointCount || index > 255)
			return unexpected(DecodeError::BadValue);
		auto dx = decodeInt(dec, contexts.residualDelta_);
		if (!dx)
			return unexpected(dx.error());
		auto dy = decodeInt(dec, contexts.residualDelta_);
		if (!dy)
			return unexpected(dy.error());
		v.residual.push_back({ static_cast<uint8_t>(index), *dx, *dy });
		next = index + 1;
	}
	return v;
}

} /* namespace facewire::protocol */
