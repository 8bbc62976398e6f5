/* SPDX-License-Identifier: MIT */
/* Splits the base texture into BASE_TEXTURE fragments and describes it for SESSION. */
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "facewire/protocol/datagram.h"
#include "facewire/protocol/errors.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/result.h"

namespace facewire::protocol {

class TextureFragmenter
{
public:
	/*
	 * BadValue for empty bytes or a fragment size outside 1..kMaxFragmentPayload,
	 * TooLarge when the texture needs more than 65535 fragments.
	 */
	static Result<TextureFragmenter, EncodeError> create(std::vector<uint8_t> bytes, TextureCodec codec,
							     uint16_t fragmentSize = kMaxFragmentPayload);

	uint32_t totalSize() const { return static_cast<uint32_t>(bytes_.size()); }
	uint16_t fragmentCount() const { return count_; }
	uint16_t fragmentSize() const { return fragmentSize_; }
	uint32_t checksum() const { return crc_; }

	/* Fills the texture fields of a SESSION (codec, size, fragment size and count, CRC). */
	void describe(SessionParams &session) const;

	/* Fragment index < fragmentCount(); an empty fragment otherwise. */
	TextureFragment fragment(uint16_t index) const;

	/*
	 * Every fragment as a datagram, in order, numbered from header.sequence
	 * up (the caller continues its sequence after the last one).
	 */
	std::vector<std::vector<uint8_t>> datagrams(const DatagramHeader &header) const;

private:
	TextureFragmenter() = default;

	std::vector<uint8_t> bytes_;
	TextureCodec codec_ = TextureCodec::Jpeg;
	uint16_t fragmentSize_ = kMaxFragmentPayload;
	uint16_t count_ = 0;
	uint32_t crc_ = 0;
};

} /* namespace facewire::protocol */
