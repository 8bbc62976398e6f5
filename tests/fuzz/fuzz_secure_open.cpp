/* SPDX-License-Identifier: MIT */
/* libFuzzer target: SecureChannel::open on arbitrary bytes under a fixed key, both directions. */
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

const SecureChannel &sender()
{
	static const SecureChannel c(fixedKey(), SecureRole::Sender);
	return c;
}

const SecureChannel &receiver()
{
	static const SecureChannel c(fixedKey(), SecureRole::Receiver, 0x0102030405060708ull);
	return c;
}

/*
 * Whatever opens must be a plain datagram that seals back to the same bytes
 * (the nonce is a function of the header, so sealing is deterministic), and
 * the v1 decoder must survive it.
 */
void check(const SecureChannel &opener, const SecureChannel &sealer, std::span<const uint8_t> bytes,
	   ReplayTracker &replay)
{
	auto opened = opener.openDetailed(bytes);
	if (!opened) {
		if (toString(opened.error()) == nullptr)
			__builtin_trap();
		return;
	}
	const std::vector<uint8_t> &plain = opened->datagram;
	const std::size_t growth = sealer.role() == SecureRole::Sender ? kSealGrowthSender : kSealGrowthReceiver;
	if (plain.size() + growth != bytes.size() || (plain[2] & kFlagEncrypted) != 0)
		__builtin_trap();
	(void)decodeDatagram(plain);
	if (opened->endpoint == sealer.endpointId()) {
		auto again = sealer.seal(plain);
		if (!again || !std::equal(again->begin(), again->end(), bytes.begin(), bytes.end()))
			__builtin_trap();
	}
	/* Authentic once, replayed the second time. */
	if (!opener.open(bytes, replay) || opener.open(bytes, replay))
		__builtin_trap();
}

} /* namespace */

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	const std::span<const uint8_t> input(data, size);
	ReplayTracker replay(4);
	check(receiver(), sender(), input, replay);
	check(sender(), receiver(), input, replay);

	/*
	 * Random bytes never carry a valid tag, so also seal the input as the
	 * body of a BYE-shaped plain datagram and open that: the success path
	 * gets fuzzed too, with arbitrary header fields.
	 */
	if (size >= 8) {
		std::vector<uint8_t> plain = { kMagic, static_cast<uint8_t>((kVersion << 4) | (data[0] & 0x0f)), 0 };
		plain.insert(plain.end(), data, data + 8);
		plain.insert(plain.end(), data + 8, data + std::min<std::size_t>(size, 1100));
		const uint32_t crc = crc32c(plain);
		for (int i = 3; i >= 0; i--)
			plain.push_back(static_cast<uint8_t>(crc >> (8 * i)));
		auto sealed = sender().seal(plain);
		if (!sealed)
			__builtin_trap();
		auto opened = receiver().open(*sealed);
		if (!opened || *opened != plain)
			__builtin_trap();
	}
	return 0;
}
