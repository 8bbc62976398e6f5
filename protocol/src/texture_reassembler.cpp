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
	layerHeld_ = {};
	alternatives_.clear();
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
		if (!std::equal(fragment.data.begin(), fragment.data.end(), bytes_.begin() + offset)) {
			/*
			 * One of the two is not the sender's, and the first is not
			 * always the real one: keep this copy aside (a few, one per
			 * fragment) for when a CRC says the held one was wrong.
			 */
			const bool known = std::any_of(alternatives_.begin(), alternatives_.end(),
						       [&](const Alternative &a) { return a.index == fragment.index; });
			if (!known && alternatives_.size() < kMaxAlternatives)
				alternatives_.push_back({ fragment.index, fragment.data });
			return unexpected(DecodeError::Inconsistent);
		}
		return ReassemblyStatus::Duplicate;
	}

	std::copy(fragment.data.begin(), fragment.data.end(), bytes_.begin() + offset);
	hold(fragment.index);

	/* The layers before the last that this fragment completes: each checked by its own CRC. */
	bool fresh = false, failed = false;
	std::array<bool, kMaxTextureLayers> bad{};
	for (uint8_t layer = 0; layer + 1 < session_.textureLayers; ++layer) {
		if (layerChecked_[layer] || fragment.index < firstFragment(layer) || fragment.index > lastFragment(layer) ||
		    layerHeld_[layer] != lastFragment(layer) - firstFragment(layer) + 1)
			continue;
		if (crc32c(layerBytes(layer)) != session_.layerCrc[layer] &&
		    !tryAlternatives(firstFragment(layer), lastFragment(layer), session_.layerBegin(layer),
				     session_.layerEndAt(layer), session_.layerCrc[layer])) {
			bad[layer] = failed = true;
			continue;
		}
		layerChecked_[layer] = true;
		if (layer > newestLayer_) {
			newestLayer_ = layer;
			fresh = true;
		}
	}
	if (failed) {
		/* One of them is not the sender's: every fragment of a failed layer is asked for again. */
		for (uint8_t layer = 0; layer + 1 < session_.textureLayers; ++layer)
			if (bad[layer])
				for (uint32_t i = firstFragment(layer); i <= lastFragment(layer); ++i)
					drop(i);
		return unexpected(DecodeError::BadChecksum);
	}
	if (received_ < session_.fragmentCount)
		return fresh ? ReassemblyStatus::LayerComplete : ReassemblyStatus::Incomplete;

	if (crc32c(bytes_) != session_.textureCrc &&
	    !tryAlternatives(0, session_.fragmentCount - 1u, 0, session_.textureSize, session_.textureCrc)) {
		/* Fragments wholly inside layers their CRCs proved stay; the rest come again. */
		for (uint32_t i = 0; i < session_.fragmentCount; ++i)
			if (!insideCheckedLayers(i))
				drop(i);
		return unexpected(DecodeError::BadChecksum);
	}
	complete_ = true;
	return ReassemblyStatus::Complete;
}

uint32_t TextureReassembler::firstFragment(uint8_t layer) const
{
	return session_.layerBegin(layer) / session_.fragmentSize;
}

uint32_t TextureReassembler::lastFragment(uint8_t layer) const
{
	return (session_.layerEndAt(layer) - 1) / session_.fragmentSize;
}

void TextureReassembler::hold(uint32_t index)
{
	have_[index] = true;
	received_++;
	for (uint8_t layer = 0; layer + 1 < session_.textureLayers; ++layer)
		if (index >= firstFragment(layer) && index <= lastFragment(layer))
			layerHeld_[layer]++;
}

bool TextureReassembler::tryAlternatives(uint32_t first, uint32_t last, uint32_t begin, uint32_t end, uint32_t crc)
{
	for (auto it = alternatives_.begin(); it != alternatives_.end(); ++it) {
		if (it->index < first || it->index > last || !have_[it->index])
			continue;
		const auto at = bytes_.begin() + static_cast<std::ptrdiff_t>(std::size_t{ it->index } * session_.fragmentSize);
		std::swap_ranges(it->bytes.begin(), it->bytes.end(), at);
		if (crc32c(std::span<const uint8_t>(bytes_).subspan(begin, end - begin)) == crc) {
			alternatives_.erase(it);
			return true;
		}
		std::swap_ranges(it->bytes.begin(), it->bytes.end(), at);
	}
	return false;
}

void TextureReassembler::drop(uint32_t index)
{
	std::erase_if(alternatives_, [&](const Alternative &a) { return a.index == index; });
	if (!have_[index])
		return;
	have_[index] = false;
	received_--;
	for (uint8_t layer = 0; layer + 1 < session_.textureLayers; ++layer)
		if (index >= firstFragment(layer) && index <= lastFragment(layer))
			layerHeld_[layer]--;
}

bool TextureReassembler::insideCheckedLayers(uint32_t index) const
{
	for (uint8_t layer = 0; layer + 1 < session_.textureLayers; ++layer)
		if (index >= firstFragment(layer) && index <= lastFragment(layer) && !layerChecked_[layer])
			return false;
	/* The last layer is never checked on its own: a fragment reaching into it is not proved. */
	return session_.textureLayers > 1 && index <= lastFragment(static_cast<uint8_t>(session_.textureLayers - 2)) &&
	       (index + 1) * std::size_t{ session_.fragmentSize } <= session_.layerEnd[session_.textureLayers - 2];
}

std::span<const uint8_t> TextureReassembler::layerBytes(uint8_t layer) const
{
	if (!started_ || layer >= session_.textureLayers)
		return {};
	const uint32_t begin = session_.layerBegin(layer), end = session_.layerEndAt(layer);
	return std::span<const uint8_t>(bytes_).subspan(begin, end - begin);
}

} /* namespace facewire::protocol */
