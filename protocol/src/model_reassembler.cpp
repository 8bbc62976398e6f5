/* SPDX-License-Identifier: MIT */
/* SHAPE_MODEL fragments -> the model object. */
#include "facewire/protocol/model_reassembler.h"

#include <algorithm>

#include "facewire/protocol/crc32c.h"

namespace facewire::protocol {

std::size_t ModelReassembler::expectedLength(uint16_t index) const
{
	const std::size_t begin = static_cast<std::size_t>(index) * fragmentSize_;
	return std::min<std::size_t>(fragmentSize_, size_ - begin);
}

Result<ReassemblyStatus, DecodeError> ModelReassembler::begin(const SessionParams &s)
{
	/* The model's pieces: the SESSION's fragment size, but at most what a SHAPE_MODEL carries (11.10). */
	const uint16_t piece = modelFragmentSize(s.fragmentSize);
	if (started_ && s.modelId == modelId_ && s.modelSize == size_ && s.modelFragments == fragments_ &&
	    piece == fragmentSize_ && s.modelCrc == crc_)
		return complete_ ? ReassemblyStatus::Complete : ReassemblyStatus::Incomplete;

	if (s.modelSize > kMaxModelSize)
		return unexpected(DecodeError::TooLarge);
	if (s.modelId == 0 || s.modelSize == 0 || piece == 0 ||
	    (uint32_t{ s.modelSize } + piece - 1) / piece != s.modelFragments)
		return unexpected(DecodeError::BadValue);

	modelId_ = s.modelId;
	size_ = s.modelSize;
	fragments_ = s.modelFragments;
	fragmentSize_ = piece;
	crc_ = s.modelCrc;
	bytes_.assign(size_, 0);
	have_.assign(fragments_, false);
	received_ = 0;
	complete_ = false;
	started_ = true;
	return ReassemblyStatus::Incomplete;
}

void ModelReassembler::reset()
{
	*this = ModelReassembler{};
}

Result<ReassemblyStatus, DecodeError> ModelReassembler::add(const ShapeModelFragment &f)
{
	if (!started_)
		return unexpected(DecodeError::NoSession);
	if (f.modelId != modelId_ || f.count != fragments_ || f.index >= fragments_ ||
	    f.data.size() != expectedLength(f.index))
		return unexpected(DecodeError::Inconsistent);

	const std::size_t offset = static_cast<std::size_t>(f.index) * fragmentSize_;
	if (have_[f.index]) {
		if (!std::equal(f.data.begin(), f.data.end(), bytes_.begin() + offset))
			return unexpected(DecodeError::Inconsistent);
		return ReassemblyStatus::Duplicate;
	}

	std::copy(f.data.begin(), f.data.end(), bytes_.begin() + offset);
	have_[f.index] = true;
	received_++;
	if (received_ < fragments_)
		return ReassemblyStatus::Incomplete;

	if (crc32c(bytes_) != crc_) {
		have_.assign(fragments_, false);
		received_ = 0;
		return unexpected(DecodeError::BadChecksum);
	}
	complete_ = true;
	return ReassemblyStatus::Complete;
}

} /* namespace facewire::protocol */
