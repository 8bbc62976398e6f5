/* SPDX-License-Identifier: MIT */
/* Sealing and opening datagrams; the layout is drawn in docs/secure-mode.md. */
#include "facewire/protocol/secure_channel.h"

#include <array>

#include <sodium.h>

#include "facewire/protocol/byte_reader.h"
#include "facewire/protocol/byte_writer.h"
#include "facewire/protocol/crc32c.h"

namespace facewire::protocol {

namespace {

static_assert(crypto_aead_xchacha20poly1305_ietf_ABYTES == kTagSize);
static_assert(crypto_aead_xchacha20poly1305_ietf_NPUBBYTES == kNonceSize);
static_assert(crypto_aead_xchacha20poly1305_ietf_KEYBYTES == kKeySize);

bool sodiumReady()
{
	static const bool ready = sodium_init() >= 0;
	return ready;
}

SecureRole peerOf(SecureRole role)
{
	return role == SecureRole::Sender ? SecureRole::Receiver : SecureRole::Sender;
}

std::size_t prefixSize(SecureRole sealer)
{
	return kHeaderSize + (sealer == SecureRole::Receiver ? kEndpointIdSize : 0);
}

/* direction | 0 0 0 | session | sequence | endpoint id | 0 0 0 0, big-endian. */
std::array<uint8_t, kNonceSize> makeNonce(SecureRole sealer, uint32_t session, uint32_t sequence,
					  uint64_t endpoint)
{
	std::array<uint8_t, kNonceSize> n{};
	n[0] = static_cast<uint8_t>(sealer);
	for (unsigned i = 0; i < 4; i++) {
		n[4 + i] = static_cast<uint8_t>(session >> (24 - 8 * i));
		n[8 + i] = static_cast<uint8_t>(sequence >> (24 - 8 * i));
	}
	for (unsigned i = 0; i < 8; i++)
		n[12 + i] = static_cast<uint8_t>(endpoint >> (56 - 8 * i));
	return n;
}

/* Magic and version, as decodeDatagram checks them, then the flags byte. */
Result<uint8_t, DecodeError> readIdentity(std::span<const uint8_t> bytes)
{
	ByteReader r(bytes);
	uint8_t magic, versionType, flags;
	if (!r.u8(magic))
		return unexpected(DecodeError::Truncated);
	if (magic != kMagic)
		return unexpected(DecodeError::BadMagic);
	if (!r.u8(versionType))
		return unexpected(DecodeError::Truncated);
	if ((versionType >> 4) != kVersion)
		return unexpected(DecodeError::BadVersion);
	if (!r.u8(flags))
		return unexpected(DecodeError::Truncated);
	return flags;
}

} /* namespace */

SecureChannel::SecureChannel(Key key, SecureRole role, uint64_t endpointId)
	: key_(std::move(key)), role_(role), endpointId_(0)
{
	(void)sodiumReady();
	/* A receiver's nonces are only unique with an endpoint id of its own. */
	if (role_ == SecureRole::Receiver)
		endpointId_ = endpointId != 0 ? endpointId : randomEndpointId();
}

uint64_t SecureChannel::randomEndpointId()
{
	(void)sodiumReady();
	uint64_t id = 0;
	while (id == 0)
		randombytes_buf(&id, sizeof(id));
	return id;
}

uint32_t SecureChannel::randomSessionId()
{
	(void)sodiumReady();
	return randombytes_random();
}

Result<std::vector<uint8_t>, EncodeError> SecureChannel::seal(std::span<const uint8_t> plain) const
{
	if (!sodiumReady())
		return unexpected(EncodeError::BadValue);
	auto flags = readIdentity(plain);
	if (!flags || (*flags & kFlagEncrypted) != 0 || plain.size() < kOverhead)
		return unexpected(EncodeError::BadValue);
	const std::size_t bodyEnd = plain.size() - kTrailerSize;
	ByteReader trailer(plain.subspan(bodyEnd));
	uint32_t crc = 0;
	(void)trailer.u32(crc);
	if (crc != crc32c(plain.first(bodyEnd)))
		return unexpected(EncodeError::BadValue);

	const std::size_t prefix = prefixSize(role_);
	const std::span<const uint8_t> body = plain.subspan(kHeaderSize, bodyEnd - kHeaderSize);
	const std::size_t sealedSize = prefix + body.size() + kTagSize;
	if (sealedSize > kMaxDatagramSize)
		return unexpected(EncodeError::TooLarge);

	ByteReader header(plain.first(kHeaderSize));
	std::span<const uint8_t> identity;
	uint32_t session = 0, sequence = 0;
	(void)header.bytes(3, identity);
	(void)header.u32(session);
	(void)header.u32(sequence);

	std::vector<uint8_t> out;
	out.reserve(sealedSize);
	out.assign(plain.begin(), plain.begin() + kHeaderSize);
	out[2] |= kFlagEncrypted;
	ByteWriter w(out);
	if (role_ == SecureRole::Receiver) {
		w.u32(static_cast<uint32_t>(endpointId_ >> 32));
		w.u32(static_cast<uint32_t>(endpointId_));
	}
	const auto nonce = makeNonce(role_, session, sequence, endpointId_);
	out.resize(sealedSize);
	unsigned long long written = 0;
	crypto_aead_xchacha20poly1305_ietf_encrypt(out.data() + prefix, &written, body.data(), body.size(),
						   out.data(), kHeaderSize, nullptr, nonce.data(),
						   key_.bytes().data());
	if (written != body.size() + kTagSize)
		return unexpected(EncodeError::BadValue);
	return out;
}

Result<OpenedDatagram, DecodeError> SecureChannel::openDetailed(std::span<const uint8_t> sealed) const
{
	if (sealed.size() > kMaxDatagramSize)
		return unexpected(DecodeError::TooLarge);
	auto flags = readIdentity(sealed);
	if (!flags)
		return unexpected(flags.error());
	if ((*flags & kFlagEncrypted) == 0)
		return unexpected(DecodeError::NotEncrypted);
	const SecureRole sealer = peerOf(role_);
	const std::size_t prefix = prefixSize(sealer);
	if (sealed.size() < prefix + kTagSize)
		return unexpected(DecodeError::Truncated);
	if (!sodiumReady())
		return unexpected(DecodeError::BadTag);

	OpenedDatagram o;
	ByteReader r(sealed);
	std::span<const uint8_t> identity;
	(void)r.bytes(3, identity);
	(void)r.u32(o.session);
	(void)r.u32(o.sequence);
	if (sealer == SecureRole::Receiver) {
		uint32_t hi = 0, lo = 0;
		(void)r.u32(hi);
		(void)r.u32(lo);
		o.endpoint = (uint64_t{ hi } << 32) | lo;
	}
	const auto nonce = makeNonce(sealer, o.session, o.sequence, o.endpoint);
	const std::span<const uint8_t> cipher = sealed.subspan(prefix);
	const std::size_t bodySize = cipher.size() - kTagSize;

	o.datagram.reserve(kHeaderSize + bodySize + kTrailerSize);
	o.datagram.assign(sealed.begin(), sealed.begin() + kHeaderSize);
	o.datagram.resize(kHeaderSize + bodySize);
	unsigned long long written = 0;
	if (crypto_aead_xchacha20poly1305_ietf_decrypt(o.datagram.data() + kHeaderSize, &written, nullptr,
						       cipher.data(), cipher.size(), sealed.data(), kHeaderSize,
						       nonce.data(), key_.bytes().data()) != 0 ||
	    written != bodySize)
		return unexpected(DecodeError::BadTag);

	/* The plain form every v1 decoder takes: flag cleared, CRC over what it now says. */
	o.datagram[2] &= static_cast<uint8_t>(~kFlagEncrypted);
	ByteWriter w(o.datagram);
	w.u32(crc32c(o.datagram));
	return o;
}

Result<std::vector<uint8_t>, DecodeError> SecureChannel::open(std::span<const uint8_t> sealed) const
{
	auto o = openDetailed(sealed);
	if (!o)
		return unexpected(o.error());
	return std::move(o->datagram);
}

Result<std::vector<uint8_t>, DecodeError> SecureChannel::open(std::span<const uint8_t> sealed,
							      ReplayTracker &replay) const
{
	auto o = openDetailed(sealed);
	if (!o)
		return unexpected(o.error());
	/* Only now: a forged datagram must not move the window. */
	if (!replay.accept(o->endpoint, o->session, o->sequence))
		return unexpected(DecodeError::Replayed);
	return std::move(o->datagram);
}

} /* namespace facewire::protocol */
