/* SPDX-License-Identifier: MIT */
/* libFuzzer target: SecureChannel::open on arbitrary bytes under a fixed key, both directions, with session keys. */
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/datagram.h"
#include "facewire/protocol/secure_channel.h"

using namespace facewire::protocol;

namespace {

Key fixedKey()
{
	std::array<uint8_t, kKeySize> b;
	for (std::size_t i = 0; i < b.size(); i++)
		b[i] = static_cast<uint8_t>(i);
	return Key(b);
}

SecureChannelOptions fixedSalt()
{
	SecureChannelOptions o;
	std::array<uint8_t, kSaltSize> s;
	for (std::size_t i = 0; i < s.size(); i++)
		s[i] = static_cast<uint8_t>(0xa0 + i);
	o.fixedSalt = s;
	return o;
}

/* A plain datagram with a valid CRC: magic, version 1 and the given type, flags 0, then `rest`. */
std::vector<uint8_t> plainOf(uint8_t type, uint32_t session, uint32_t sequence, std::span<const uint8_t> body)
{
	std::vector<uint8_t> p = { kMagic, static_cast<uint8_t>((kVersion << 4) | (type & 0x0f)), 0 };
	for (int i = 3; i >= 0; i--)
		p.push_back(static_cast<uint8_t>(session >> (8 * i)));
	for (int i = 3; i >= 0; i--)
		p.push_back(static_cast<uint8_t>(sequence >> (8 * i)));
	p.insert(p.end(), body.begin(), body.end());
	const uint32_t crc = crc32c(p);
	for (int i = 3; i >= 0; i--)
		p.push_back(static_cast<uint8_t>(crc >> (8 * i)));
	return p;
}

uint32_t be32(const uint8_t *p)
{
	return (uint32_t{ p[0] } << 24) | (uint32_t{ p[1] } << 16) | (uint32_t{ p[2] } << 8) | p[3];
}

/* Whatever opens must be a plain datagram of the right size that the v1 decoder survives. */
void check(SecureChannel &opener, std::span<const uint8_t> bytes, ReplayTracker &replay)
{
	auto opened = opener.openDetailed(bytes, replay);
	if (opener.sessionKeyCount() > kMaxSessionKeys)
		__builtin_trap();
	if (!opened) {
		if (toString(opened.error()) == nullptr)
			__builtin_trap();
		return;
	}
	const std::vector<uint8_t> &plain = opened->datagram;
	std::size_t growth = kSealGrowthReceiver;
	if (opener.role() == SecureRole::Receiver)
		growth = (bytes[1] & 0x0f) == static_cast<uint8_t>(MessageType::Session) ? kSealGrowthSession
											   : kSealGrowthSender;
	if (plain.size() + growth != bytes.size() || (plain[2] & kFlagEncrypted) != 0)
		__builtin_trap();
	(void)decodeDatagram(plain);
	/* Authentic once, replayed the second time. */
	auto again = opener.open(bytes, replay);
	if (again || again.error() != DecodeError::Replayed)
		__builtin_trap();
}

} /* namespace */

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	const std::span<const uint8_t> input(data, size);
	/* Fresh channels per input: what a run found depends on that input alone. */
	SecureChannel sender(fixedKey(), SecureRole::Sender, fixedSalt());
	SecureChannel receiver(fixedKey(), SecureRole::Receiver, 0x0102030405060708ull);
	ReplayTracker replay(4);

	/*
	 * Teach the receiver the key of the session id the input claims, so the
	 * input gets past NoSessionKey to the tag check.
	 */
	if (size >= kHeaderSize) {
		const uint32_t session = be32(data + 3), sequence = be32(data + 7);
		const uint8_t body[4] = { 1, 2, 3, 4 };
		auto sealed = sender.seal(plainOf(static_cast<uint8_t>(MessageType::Session), session, sequence - 1, body));
		if (!sealed || !receiver.open(*sealed) || !receiver.hasSessionKey(session))
			__builtin_trap();
	}
	check(receiver, input, replay);
	check(sender, input, replay);

	/*
	 * Random bytes never carry a valid tag, so also seal the input as the
	 * body of a datagram of the type it names, under the session id and
	 * sequence it names, and open that: the success path gets fuzzed too.
	 * The sender's sequence guard was given sequence - 1 above, so this one
	 * must seal.
	 */
	if (size >= kHeaderSize) {
		const uint32_t session = be32(data + 3), sequence = be32(data + 7);
		const std::span<const uint8_t> body = input.subspan(kHeaderSize, std::min<std::size_t>(size - kHeaderSize, 1100));
		const auto plain = plainOf(data[0], session, sequence, body);
		auto sealed = sender.seal(plain);
		if (!sealed)
			__builtin_trap();
		auto opened = receiver.open(*sealed);
		if (!opened || *opened != plain)
			__builtin_trap();
		/* The same sequence again is refused: a nonce never repeats. */
		auto twice = sender.seal(plain);
		if (twice || twice.error() != EncodeError::SequenceReused)
			__builtin_trap();

		/* And the other direction: a receiver's datagram opens at the sender. */
		SecureChannel other(fixedKey(), SecureRole::Receiver, 0x0102030405060708ull);
		auto back = other.seal(plain);
		if (!back)
			__builtin_trap();
		auto heard = sender.open(*back);
		if (!heard || *heard != plain)
			__builtin_trap();
	}
	return 0;
}
