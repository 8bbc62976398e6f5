/* SPDX-License-Identifier: MIT */
/* Rebuilds the base texture from fragments in any order, bounded by a maximum size. */
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/result.h"

namespace facewire::protocol {

enum class ReassemblyStatus : uint8_t {
	Incomplete,	/* accepted, more to come */
	Duplicate,	/* already held (same bytes); nothing changed */
	Complete,	/* every fragment is in and the CRC matched */
	LayerComplete,	/* a layer before the last is in and its CRC matched: newestLayer() */
};

class TextureReassembler
{
public:
	explicit TextureReassembler(uint32_t maxTextureSize = kDefaultMaxTextureSize);

	/*
	 * Starts (or keeps, if identical to the current one) a texture described
	 * by a SESSION. TooLarge beyond the maximum, BadValue for texture fields
	 * that do not add up. Memory is allocated here, after those checks.
	 */
	Result<ReassemblyStatus, DecodeError> begin(const SessionParams &session);

	/*
	 * NoSession before begin(); Inconsistent when index, count or length do
	 * not match the SESSION, or the bytes differ from an earlier copy of the
	 * same fragment (kept aside: when a CRC fails, such copies are tried in
	 * place of the held ones before anything is dropped); BadChecksum when the last fragment completes a texture
	 * whose CRC is wrong (all fragments are then dropped, to be sent again,
	 * but those wholly inside layers already proved by their CRCs), or a
	 * layer whose CRC is wrong (its fragments are dropped; another layer the
	 * same fragment completed may still be proved: see newestLayer()).
	 */
	Result<ReassemblyStatus, DecodeError> add(const TextureFragment &fragment);

	bool complete() const { return complete_; }
	uint16_t receivedCount() const { return received_; }
	bool has(uint16_t index) const { return index < have_.size() && have_[index]; }
	/* The texture; only meaningful once complete(). */
	std::span<const uint8_t> bytes() const { return bytes_; }
	/*
	 * The highest layer checked so far (-1: none): the whole texture's last
	 * layer once complete(); an earlier one's bytes once its CRC matched.
	 */
	int newestLayer() const { return complete_ ? session_.textureLayers - 1 : newestLayer_; }
	std::span<const uint8_t> layerBytes(uint8_t layer) const;

private:
	std::size_t expectedLength(uint16_t index) const;
	/* The fragments that hold a byte of `layer`. */
	uint32_t firstFragment(uint8_t layer) const;
	uint32_t lastFragment(uint8_t layer) const;
	void hold(uint32_t index);
	void drop(uint32_t index);
	/* Every byte of fragment `index` lies in layers before the last whose CRCs matched. */
	bool insideCheckedLayers(uint32_t index) const;
	/* Swaps in, one at a time, the differing copies of fragments first..last; true once bytes [begin, end) match crc. */
	bool tryAlternatives(uint32_t first, uint32_t last, uint32_t begin, uint32_t end, uint32_t crc);

	/* A copy of a held fragment that differed from it: the held one may be the forgery. */
	struct Alternative {
		uint16_t index;
		std::vector<uint8_t> bytes;
	};
	static constexpr std::size_t kMaxAlternatives = 8;

	uint32_t maxTextureSize_;
	bool started_ = false;
	bool complete_ = false;
	SessionParams session_;
	std::vector<uint8_t> bytes_;
	std::vector<bool> have_;
	uint16_t received_ = 0;
	int newestLayer_ = -1;
	std::array<bool, kMaxTextureLayers> layerChecked_{};
	/* Fragments held that hold a byte of each layer: a layer is whole when all of its are. */
	std::array<uint32_t, kMaxTextureLayers> layerHeld_{};
	std::vector<Alternative> alternatives_;
};

} /* namespace facewire::protocol */
