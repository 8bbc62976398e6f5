/* SPDX-License-Identifier: MIT */
/* Base texture -> fragments. */
#include "facewire/protocol/texture_fragmenter.h"

#include <algorithm>

#include "facewire/protocol/crc32c.h"

namespace facewire::protocol {

Result<TextureFragmenter, EncodeError> TextureFragmenter::create(std::vector<uint8_t> bytes, TextureCodec codec,
								 uint16_t fragmentSize)
{
	if (bytes.empty() || fragmentSize == 0 || fragmentSize > kMaxFragmentPayload)
		return unexpected(EncodeError::BadValue);
	const uint64_t count = (bytes.size() + fragmentSize - 1) / fragmentSize;
	if (count > UINT16_MAX)
		return unexpected(EncodeError::TooLarge);

	TextureFragmenter f;
	f.crc_ = crc32c(bytes);
	f.bytes_ = std::move(bytes);
	f.codec_ = codec;
	f.fragmentSize_ = fragmentSize;
	f.count_ = static_cast<uint16_t>(count);
	return f;
}

void TextureFragmenter::describe(SessionParams &session) const
{
	session.textureCodec = codec_;
	session.textureSize = totalSize();
	session.fragmentSize = fragmentSize_;
	session.fragmentCount = count_;
	session.textureCrc = crc_;
}

TextureFragment TextureFragmenter::fragment(uint16_t index) const
{
	TextureFragment f;
	if (index >= count_)
		return f;
	const std::size_t begin = static_cast<std::size_t>(index) * fragmentSize_;
	const std::size_t end = std::min(bytes_.size(), begin + fragmentSize_);
	f.index = index;
	f.count = count_;
	f.data.assign(bytes_.begin() + begin, bytes_.begin() + end);
	return f;
}

std::vector<std::vector<uint8_t>> TextureFragmenter::datagrams(const DatagramHeader &header) const
{
	std::vector<std::vector<uint8_t>> out;
	out.reserve(count_);
	DatagramHeader h = header;
	for (uint16_t i = 0; i < count_; i++) {
		/* Cannot fail: every fragment is within kMaxFragmentPayload by construction. */
		auto d = encodeDatagram(h, fragment(i));
		if (d)
			out.push_back(std::move(*d));
		h.sequence++;
	}
	return out;
}

} /* namespace facewire::protocol */
