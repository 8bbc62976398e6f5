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
	if (session.textureLayers == 0 || session.textureLayers > kMaxTextureLayers)
		return unexpected(DecodeError::BadValue);
	for (uint8_t i = 0; i + 1 < session.textureLayers; ++i)
		if (session.layerEnd[i] <= session.layerBegin(i) || session.layerEnd[i] >= session.textureSize)
			return unexpected(DecodeError::BadValue);

	session_ = session;
	bytes_.assign(session.textureSize, 0);
	have_.assign(session.fragmentCount, false);
	received_ = 0;
	complete_ = false;
	started_ = true;
	newestLayer_ = -1;
	layerChecked_ = {};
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
	if (received_ < session_.fragmentCount) {
		bool newLayer = false;
		if (!checkLayers(fragment.index, newLayer))
			return unexpected(DecodeError::BadChecksum);
		return newLayer ? ReassemblyStatus::LayerComplete : ReassemblyStatus::Incomplete;
	}

	if (crc32c(bytes_) != session_.textureCrc) {
		have_.assign(session_.fragmentCount, false);
		received_ = 0;
		return unexpected(DecodeError::BadChecksum);
	}
	complete_ = true;
	return ReassemblyStatus::Complete;
}

bool TextureReassembler::checkLayers(uint16_t index, bool &newLayer)
{
	const uint32_t fs = session_.fragmentSize;
	for (uint8_t layer = 0; layer + 1 < session_.textureLayers; ++layer) {
		const uint32_t begin = session_.layerBegin(layer), end = session_.layerEndAt(layer);
		const uint32_t first = begin / fs, last = (end - 1) / fs;
		if (layerChecked_[layer] || index < first || index > last)
			continue;
		bool all = true;
		for (uint32_t i = first; i <= last && all; ++i)
			all = have_[i];
		if (!all)
			continue;
		if (crc32c(std::span<const uint8_t>(bytes_).subspan(begin, end - begin)) != session_.layerCrc[layer]) {
			/* One of them is not the sender's: all of the layer's are asked for again. */
			for (uint32_t i = first; i <= last; ++i) {
				if (have_[i]) {
					have_[i] = false;
					received_--;
				}
			}
			return false;
		}
		layerChecked_[layer] = true;
		if (layer > newestLayer_) {
			newestLayer_ = layer;
			newLayer = true;
		}
	}
	return true;
}

std::span<const uint8_t> TextureReassembler::layerBytes(uint8_t layer) const
{
	if (!started_ || layer >= session_.textureLayers)
		return {};
	const uint32_t begin = session_.layerBegin(layer), end = session_.layerEndAt(layer);
	return std::span<const uint8_t>(bytes_).subspan(begin, end - begin);
}

} /* namespace facewire::protocol */
