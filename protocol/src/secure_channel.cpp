/* SPDX-License-Identifier: MIT */
/* Sealing and opening datagrams, session keys and sequence guards; the layout is drawn in docs/secure-mode.md. */
#include "facewire/protocol/secure_channel.h"

#include <algorithm>
#include <cstring>

#include <sodium.h>

#include "facewire/protocol/byte_reader.h"
#include "facewire/protocol/byte_writer.h"
#include "facewire/protocol/crc32c.h"

namespace facewire::protocol {

namespace {

static_assert(crypto_aead_xchacha20poly1305_ietf_ABYTES == kTagSize);
static_assert(crypto_aead_xchacha20poly1305_ietf_NPUBBYTES == kNonceSize);
static_assert(crypto_aead_xchacha20poly1305_ietf_KEYBYTES == kKeySize);
static_assert(crypto_generichash_blake2b_SALTBYTES == kSaltSize);
static_assert(crypto_generichash_blake2b_PERSONALBYTES == 16);
static_assert(crypto_generichash_blake2b_KEYBYTES_MAX >= kKeySize);

/* Serial number arithmetic (RFC 1982): b is ahead of a when b - a is under 2^31. */
constexpr uint32_t kHalfRange = uint32_t{ 1 } << 31;

/* BLAKE2b personalisations: one per derived key, so no two derivations can meet. */
constexpr uint8_t kPersonalSender[16] = { 'f', 'a', 'c', 'e', 'w', 'i', 'r', 'e',
					  '-', 's', 'e', 'n', 'd', '-', 'v', '1' };
constexpr uint8_t kPersonalReceiver[16] = { 'f', 'a', 'c', 'e', 'w', 'i', 'r', 'e',
					    '-', 'r', 'e', 'c', 'v', '-', 'v', '1' };

bool sodiumReady()
{
	static const bool ready = sodium_init() >= 0;
	return ready;
}

SecureRole peerOf(SecureRole role)
{
	return role == SecureRole::Sender ? SecureRole::Receiver : SecureRole::Sender;
}

/* Bytes before the ciphertext, all of them the associated data. */
std::size_t prefixSize(SecureRole sealer, uint8_t type)
{
	if (sealer == SecureRole::Receiver)
		return kHeaderSize + kEndpointIdSize;
	return kHeaderSize + (type == static_cast<uint8_t>(MessageType::Session) ? kSaltSize : 0);
}

/* BLAKE2b-256(key = pre-shared key, salt, personal, message), straight into a Key. */
Key derive(const Key &master, std::span<const uint8_t, kSaltSize> salt, const uint8_t (&personal)[16],
	   std::span<const uint8_t> message)
{
	std::array<uint8_t, kKeySize> out;
	(void)sodiumReady();
	crypto_generichash_blake2b_salt_personal(out.data(), out.size(), message.data(), message.size(),
						 master.bytes().data(), kKeySize, salt.data(), personal);
	Key k(out);
	sodium_memzero(out.data(), out.size());
	return k;
}

Key deriveReceiverKey(const Key &master)
{
	static constexpr std::array<uint8_t, kSaltSize> kNoSalt{};
	return derive(master, kNoSalt, kPersonalReceiver, {});
}

Key deriveSessionKey(const Key &master, std::span<const uint8_t, kSaltSize> salt, uint32_t session)
{
	const uint8_t id[4] = { static_cast<uint8_t>(session >> 24), static_cast<uint8_t>(session >> 16),
				static_cast<uint8_t>(session >> 8), static_cast<uint8_t>(session) };
	return derive(master, salt, kPersonalSender, id);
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

uint64_t saltStream(std::span<const uint8_t, kSaltSize> salt)
{
	uint64_t v = 0;
	for (unsigned i = 0; i < 8; i++)
		v = (v << 8) | salt[i];
	return v;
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

SecureChannel::SessionKey::SessionKey(uint32_t s, std::span<const uint8_t, kSaltSize> saltBytes, Key k)
	: session(s), key(std::move(k))
{
	std::copy(saltBytes.begin(), saltBytes.end(), salt.begin());
}

SecureChannel::SecureChannel(Key key, SecureRole role, uint64_t endpointId)
	: SecureChannel(std::move(key), role, SecureChannelOptions{ endpointId, std::nullopt, kMaxSessionKeys })
{
}

SecureChannel::SecureChannel(Key key, SecureRole role, const SecureChannelOptions &options)
	: key_(std::move(key)), receiverKey_(deriveReceiverKey(key_)), role_(role), endpointId_(0),
	  fixedSalt_(options.fixedSalt), maxSessions_(std::max<std::size_t>(options.maxSessionKeys, 1))
{
	/* A receiver's nonces are only unique with an endpoint id of its own. */
	if (role_ == SecureRole::Receiver)
		endpointId_ = options.endpointId != 0 ? options.endpointId : randomEndpointId();
	sessions_.reserve(maxSessions_);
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

SecureChannel::SessionKey *SecureChannel::findSession(uint32_t session)
{
	for (SessionKey &s : sessions_)
		if (s.session == session)
			return &s;
	return nullptr;
}

bool SecureChannel::hasSessionKey(uint32_t session) const
{
	return std::any_of(sessions_.begin(), sessions_.end(),
			   [session](const SessionKey &s) { return s.session == session; });
}

SecureChannel::SessionKey &SecureChannel::insertSession(uint32_t session, std::span<const uint8_t, kSaltSize> salt,
							 Key key)
{
	if (SessionKey *s = findSession(session)) {
		/* Same session id, new salt: the newer authentic SESSION wins. */
		*s = SessionKey(session, salt, std::move(key));
		s->used = ++clock_;
		return *s;
	}
	if (sessions_.size() >= maxSessions_) {
		auto oldest = std::min_element(sessions_.begin(), sessions_.end(),
					       [](const SessionKey &a, const SessionKey &b) { return a.used < b.used; });
		sessions_.erase(oldest);
		counters_.keysEvicted++;
	}
	sessions_.emplace_back(session, salt, std::move(key));
	sessions_.back().used = ++clock_;
	return sessions_.back();
}

/*
 * A receiver's nonce is (session, sequence, endpoint id). Its sequence must
 * move forward from the first one sealed under the current endpoint id;
 * when it does not (or the space is used up), a new endpoint id makes every
 * nonce fresh again, and the sender keeps a replay window per endpoint id.
 */
bool SecureChannel::advanceReceiverSequence(uint32_t sequence)
{
	if (sealedAny_) {
		const uint32_t offset = sequence - first_;
		if (offset > last_ && offset < kMaxSealsPerSession) {
			last_ = offset;
			return false;
		}
		const uint64_t old = endpointId_;
		do
			endpointId_ = randomEndpointId();
		while (endpointId_ == old);
		counters_.endpointRotations++;
	}
	sealedAny_ = true;
	first_ = sequence;
	last_ = 0;
	return true;
}

Result<std::vector<uint8_t>, EncodeError> SecureChannel::seal(std::span<const uint8_t> plain)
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

	ByteReader header(plain.first(kHeaderSize));
	uint8_t magic = 0, versionType = 0, flagsByte = 0;
	uint32_t session = 0, sequence = 0;
	(void)header.u8(magic);
	(void)header.u8(versionType);
	(void)header.u8(flagsByte);
	(void)header.u32(session);
	(void)header.u32(sequence);

	const std::size_t prefix = prefixSize(role_, versionType & 0x0f);
	const std::span<const uint8_t> body = plain.subspan(kHeaderSize, bodyEnd - kHeaderSize);
	const std::size_t sealedSize = prefix + body.size() + kTagSize;
	if (sealedSize > kMaxDatagramSize)
		return unexpected(EncodeError::TooLarge);

	const Key *key = &receiverKey_;
	const SessionKey *sessionKey = nullptr;
	if (role_ == SecureRole::Sender) {
		SessionKey *s = findSession(session);
		if (s) {
			/* Offsets from the first sequence only ever grow, so no sequence repeats. */
			const uint32_t offset = sequence - s->first;
			if (offset <= s->last)
				return unexpected(EncodeError::SequenceReused);
			if (offset >= kMaxSealsPerSession) {
				/* Just behind the first one (serially behind the last) is a step back, not the end. */
				const uint32_t ahead = sequence - (s->first + s->last);
				return unexpected(ahead >= kHalfRange ? EncodeError::SequenceReused
								      : EncodeError::SequenceExhausted);
			}
			s->last = offset;
			s->used = ++clock_;
		} else {
			/* First datagram under this session id: its own salt, its own key. */
			std::array<uint8_t, kSaltSize> salt;
			if (fixedSalt_)
				salt = *fixedSalt_;
			else
				randombytes_buf(salt.data(), salt.size());
			s = &insertSession(session, salt, deriveSessionKey(key_, salt, session));
			s->first = sequence;
			s->last = 0;
		}
		key = &s->key;
		sessionKey = s;
	} else {
		(void)advanceReceiverSequence(sequence);
	}

	std::vector<uint8_t> out;
	out.reserve(sealedSize);
	out.assign(plain.begin(), plain.begin() + kHeaderSize);
	out[2] |= kFlagEncrypted;
	ByteWriter w(out);
	if (role_ == SecureRole::Receiver)
		w.u64(endpointId_);
	else if (prefix > kHeaderSize)
		w.bytes(sessionKey->salt);
	const auto nonce = makeNonce(role_, session, sequence, role_ == SecureRole::Receiver ? endpointId_ : 0);
	out.resize(sealedSize);
	unsigned long long written = 0;
	crypto_aead_xchacha20poly1305_ietf_encrypt(out.data() + prefix, &written, body.data(), body.size(),
						   out.data(), prefix, nullptr, nonce.data(), key->bytes().data());
	if (written != body.size() + kTagSize)
		return unexpected(EncodeError::BadValue);
	return out;
}

Result<OpenedDatagram, DecodeError> SecureChannel::openWith(std::span<const uint8_t> sealed, ReplayTracker *replay)
{
	if (sealed.size() > kMaxDatagramSize)
		return unexpected(DecodeError::TooLarge);
	auto flags = readIdentity(sealed);
	if (!flags)
		return unexpected(flags.error());
	if ((*flags & kFlagEncrypted) == 0)
		return unexpected(DecodeError::NotEncrypted);
	const SecureRole sealer = peerOf(role_);
	const uint8_t type = sealed[1] & 0x0f;
	const bool isSession = sealer == SecureRole::Sender && type == static_cast<uint8_t>(MessageType::Session);
	const std::size_t prefix = prefixSize(sealer, type);
	if (sealed.size() < prefix + kTagSize)
		return unexpected(DecodeError::Truncated);
	if (!sodiumReady())
		return unexpected(DecodeError::BadTag);

	OpenedDatagram o;
	ByteReader r(sealed);
	std::span<const uint8_t> identity, saltBytes;
	(void)r.bytes(3, identity);
	(void)r.u32(o.session);
	(void)r.u32(o.sequence);

	/* Which key: nothing here is authenticated yet, so nothing is kept. */
	const Key *key = &receiverKey_;
	SessionKey *known = nullptr;
	std::optional<Key> candidate;
	if (sealer == SecureRole::Receiver) {
		(void)r.u64(o.endpoint);
		o.stream = o.endpoint;
	} else {
		known = findSession(o.session);
		if (isSession) {
			(void)r.bytes(kSaltSize, saltBytes);
			const std::span<const uint8_t, kSaltSize> salt(saltBytes.data(), kSaltSize);
			if (!known || !std::equal(salt.begin(), salt.end(), known->salt.begin())) {
				candidate.emplace(deriveSessionKey(key_, salt, o.session));
				known = nullptr;
			}
			o.stream = saltStream(salt);
		} else if (!known) {
			return unexpected(DecodeError::NoSessionKey);
		} else {
			o.stream = saltStream(known->salt);
		}
		key = candidate ? &*candidate : &known->key;
	}

	const auto nonce = makeNonce(sealer, o.session, o.sequence, o.endpoint);
	const std::span<const uint8_t> cipher = sealed.subspan(prefix);
	const std::size_t bodySize = cipher.size() - kTagSize;
	o.datagram.reserve(kHeaderSize + bodySize + kTrailerSize);
	o.datagram.assign(sealed.begin(), sealed.begin() + kHeaderSize);
	o.datagram.resize(kHeaderSize + bodySize);
	unsigned long long written = 0;
	if (crypto_aead_xchacha20poly1305_ietf_decrypt(o.datagram.data() + kHeaderSize, &written, nullptr,
						       cipher.data(), cipher.size(), sealed.data(), prefix,
						       nonce.data(), key->bytes().data()) != 0 ||
	    written != bodySize)
		return unexpected(DecodeError::BadTag);

	/* Only now: a forged datagram must not move a window or teach a key. */
	if (replay && !replay->accept(o.stream, o.session, o.sequence))
		return unexpected(DecodeError::Replayed);
	if (candidate) {
		insertSession(o.session, std::span<const uint8_t, kSaltSize>(saltBytes.data(), kSaltSize),
			      std::move(*candidate));
		counters_.keysLearned++;
	} else if (known) {
		known->used = ++clock_;
	}

	/* The plain form every v1 decoder takes: flag cleared, CRC over what it now says. */
	o.datagram[2] &= static_cast<uint8_t>(~kFlagEncrypted);
	ByteWriter w(o.datagram);
	w.u32(crc32c(o.datagram));
	return o;
}

Result<OpenedDatagram, DecodeError> SecureChannel::openDetailed(std::span<const uint8_t> sealed)
{
	return openWith(sealed, nullptr);
}

Result<OpenedDatagram, DecodeError> SecureChannel::openDetailed(std::span<const uint8_t> sealed,
								ReplayTracker &replay)
{
	return openWith(sealed, &replay);
}

Result<std::vector<uint8_t>, DecodeError> SecureChannel::open(std::span<const uint8_t> sealed)
{
	auto o = openWith(sealed, nullptr);
	if (!o)
		return unexpected(o.error());
	return std::move(o->datagram);
}

Result<std::vector<uint8_t>, DecodeError> SecureChannel::open(std::span<const uint8_t> sealed,
							      ReplayTracker &replay)
{
	auto o = openWith(sealed, &replay);
	if (!o)
		return unexpected(o.error());
	return std::move(o->datagram);
}

} /* namespace facewire::protocol */
