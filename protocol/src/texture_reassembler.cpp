/* SPDX-License-Identifier: MIT */
/* Fragments -> base texture. */
#include "facewire/protocol/texture_reassembler.h"

#include <algorithm>

#include "facewire/protocol/crc32c.h"

namespace facewire::protocol {

TextureReassembler::TextureReassembler(uint32_t maxTextureSize)
	: maxTextureSize_(maxTextureSize)
{
}

std::size_t TextureReassembler::expectedLength(uint16_t index) const
{
	const std::size_t begin = static_cast<std::size_t>(index) * session_.fragmentSize;
	return std::min<std::size_t>(session_.fragmentSize, session_.textureSize - begin);
}

Result<ReassemblyStatus, DecodeError> TextureReassembler::begin(const SessionParams &session)
{
	if (started_ && session == session_)
		return complete_ ? ReassemblyStatus::Complete : ReassemblyStatus::Incomplete;

	if (session.textureSize > maxTextureSize_)
		return unexpected(DecodeError::TooLarge);
	if (session.textureSize == 0 || session.fragmentSize == 0 ||
	    (static_cast<uint64_t>(session.textureSize) + session.fragmentSize - 1) / session.fragmentSize !=
		    session.fragmentCount)
		return unexpected(DecodeError::BadValue);

	session_ = session;
	bytes_.assign(session.textureSize, 0);
	have_.assign(session.fragmentCount, false);
	received_ = 0;
	complete_ = false;
	started_ = true;
	return ReassemblyStatus::Incomplete;
}

Result<ReassemblyStatus, DecodeError> TextureReassembler::add(const TextureFragment &fragment)
{
	if (!started_)
		return unexpected(DecodeError::NoSession);
	if (fragment.count != session_.fragmentCount || fragment.index >= session_.fragmentCount ||
	    fragment.data.size() != expectedLength(fragment.index))
		return unexpected(DecodeError::Inconsistent);

	const std::size_t offset = static_cast<std::size_t>(fragment.index) * session_.fragmentSize;
	if (have_[fragment.index]) {
		if (!std::equal(fragment.data.begin(), fragment.data.end(), bytes_.begin() + offset))
			return unexpected(DecodeError::Inconsistent);
		return ReassemblyStatus::Duplicate;
	}

	std::copy(fragment.data.begin(), fragment.data.end(), bytes_.begin() + offset);
	have_[fragment.index] = true;
	received_++;
	if (received_ < session_.fragmentCount)
		return ReassemblyStatus::Incomplete;

	if (crc32c(bytes_) != session_.textureCrc) {
		have_.assign(session_.fragmentCount, false);
		received_ = 0;
		return unexpected(DecodeError::BadChecksum);
	}
	complete_ = true;
	return ReassemblyStatus::Complete;
}

} /* namespace facewire::protocol */
