/* SPDX-License-Identifier: MIT */
/* Secure mode: golden bytes, round trips, and every kind of tampering rejected. */
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/datagram.h"
#include "facewire/protocol/secure_channel.h"

using namespace facewire::protocol;

namespace {

std::vector<uint8_t> fromHex(const std::string &hex)
{
	std::vector<uint8_t> out;
	for (std::size_t i = 0; i + 1 < hex.size(); i += 2)
		out.push_back(static_cast<uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
	return out;
}

Key testKey(uint8_t first = 0)
{
	std::array<uint8_t, kKeySize> b;
	for (std::size_t i = 0; i < b.size(); i++)
		b[i] = static_cast<uint8_t>(first + i);
	return Key(b);
}

/* docs/protocol.md 10.1, the hand-checkable KEYFRAME. */
const std::vector<uint8_t> kPlain = fromHex("fc1300010203040000000502000000"
					    "0a36074d18800000c800000c8a60ea6e8c2b");

/*
 * docs/secure-mode.md worked example; computed independently with PyNaCl
 * from the layout in the doc, not with this code.
 */
const std::vector<uint8_t> kSealedBySender = fromHex(
	"fc13010102030400000005742535a23797b2d3e902dcb298246c89b317d8a5cf1cd63e6b323f9c268da5c94848");
const std::vector<uint8_t> kSealedByReceiver = fromHex(
	"fc130101020304000000050102030405060708"
	"19dfc9a95b49bb2e035325df30fd26cf5d1afe52ea8886b5534e9b85d5a53b27e63b");
constexpr uint64_t kReceiverId = 0x0102030405060708ull;

SessionParams session()
{
	SessionParams s;
	s.width = 512;
	s.height = 512;
	s.frameRateNum = 30;
	s.frameRateDen = 1;
	s.quantStep = 1024;
	s.lookahead = 5;
	s.textureCodec = TextureCodec::Jpeg;
	s.textureSize = 5000;
	s.fragmentSize = kMaxSecureFragmentPayload;
	s.fragmentCount = 5;
	return s;
}

std::vector<uint8_t> plainDatagram(const Message &m, uint32_t sequence = 7)
{
	auto d = encodeDatagram({ 0, 0xdeadbeef, sequence }, m);
	EXPECT_TRUE(d.ok());
	return d.ok() ? *d : std::vector<uint8_t>{};
}

TEST(SecureChannel, GoldenBytesFromSender)
{
	SecureChannel tx(testKey(), SecureRole::Sender);
	SecureChannel rx(testKey(), SecureRole::Receiver, 99);
	ASSERT_EQ(kPlain.size(), 33u);
	auto sealed = tx.seal(kPlain);
	ASSERT_TRUE(sealed.ok());
	EXPECT_EQ(*sealed, kSealedBySender);
	EXPECT_EQ(sealed->size(), kPlain.size() + kSealGrowthSender);
	auto opened = rx.open(kSealedBySender);
	ASSERT_TRUE(opened.ok()) << toString(opened.error());
	EXPECT_EQ(*opened, kPlain);
}

TEST(SecureChannel, GoldenBytesFromReceiver)
{
	SecureChannel rx(testKey(), SecureRole::Receiver, kReceiverId);
	SecureChannel tx(testKey(), SecureRole::Sender);
	auto sealed = rx.seal(kPlain);
	ASSERT_TRUE(sealed.ok());
	EXPECT_EQ(*sealed, kSealedByReceiver);
	EXPECT_EQ(sealed->size(), kPlain.size() + kSealGrowthReceiver);
	auto opened = tx.openDetailed(kSealedByReceiver);
	ASSERT_TRUE(opened.ok()) << toString(opened.error());
	EXPECT_EQ(opened->datagram, kPlain);
	EXPECT_EQ(opened->endpoint, kReceiverId);
	EXPECT_EQ(opened->session, 0x01020304u);
	EXPECT_EQ(opened->sequence, 5u);
}

TEST(SecureChannel, RoundTripEveryMessageThroughTheV1Decoder)
{
	SecureChannel tx(testKey(), SecureRole::Sender);
	SecureChannel rx(testKey(), SecureRole::Receiver);
	TextureFragment f{ 1, 5, std::vector<uint8_t>(kMaxSecureFragmentPayload, 0x5a) };
	const std::vector<Message> messages = { session(), f, Bye{ 77, ByeReason::Normal } };
	for (const Message &m : messages) {
		const auto plain = plainDatagram(m);
		auto sealed = tx.seal(plain);
		ASSERT_TRUE(sealed.ok());
		EXPECT_LE(sealed->size(), kMaxDatagramSize);
		EXPECT_EQ((*sealed)[2], kFlagEncrypted);
		/* The body does not appear in clear. */
		EXPECT_NE(std::vector<uint8_t>(sealed->begin() + kHeaderSize, sealed->end() - kTagSize),
			  std::vector<uint8_t>(plain.begin() + kHeaderSize, plain.end() - kTrailerSize));
		auto opened = rx.open(*sealed);
		ASSERT_TRUE(opened.ok()) << toString(opened.error());
		EXPECT_EQ(*opened, plain);
		auto d = decodeDatagram(*opened);
		ASSERT_TRUE(d.ok()) << toString(d.error());
		EXPECT_EQ(d->message, m);
	}
}

TEST(SecureChannel, LargestFragmentFitsAndOneMoreByteDoesNot)
{
	SecureChannel tx(testKey(), SecureRole::Sender);
	auto fits = tx.seal(plainDatagram(TextureFragment{ 0, 5, std::vector<uint8_t>(kMaxSecureFragmentPayload, 1) }));
	ASSERT_TRUE(fits.ok());
	EXPECT_EQ(fits->size(), kMaxDatagramSize);
	auto over = tx.seal(plainDatagram(TextureFragment{ 0, 5, std::vector<uint8_t>(kMaxSecureFragmentPayload + 1, 1) }));
	ASSERT_FALSE(over.ok());
	EXPECT_EQ(over.error(), EncodeError::TooLarge);
}

TEST(SecureChannel, SealRefusesWhatIsNotAPlainDatagram)
{
	SecureChannel tx(testKey(), SecureRole::Sender);
	std::vector<uint8_t> badCrc = kPlain;
	badCrc.back() ^= 1;
	std::vector<uint8_t> flagged = kPlain;
	flagged[2] = kFlagEncrypted;
	std::vector<uint8_t> badMagic = kPlain;
	badMagic[0] = 0;
	for (const auto &in : { badCrc, flagged, badMagic, std::vector<uint8_t>(kPlain.begin(), kPlain.begin() + 14),
				std::vector<uint8_t>{} }) {
		auto r = tx.seal(in);
		ASSERT_FALSE(r.ok());
		EXPECT_EQ(r.error(), EncodeError::BadValue);
	}
}

TEST(SecureChannel, EverySingleBitFlipIsRejected)
{
	SecureChannel rx(testKey(), SecureRole::Receiver);
	SecureChannel tx(testKey(), SecureRole::Sender);
	const std::pair<const std::vector<uint8_t> *, const SecureChannel *> cases[] = {
		{ &kSealedBySender, &rx }, { &kSealedByReceiver, &tx } };
	for (const auto &[sealedPtr, openerPtr] : cases) {
		const std::vector<uint8_t> &sealed = *sealedPtr;
		const SecureChannel &opener = *openerPtr;
		ASSERT_TRUE(opener.open(sealed).ok());
		for (std::size_t bit = 0; bit < 8 * sealed.size(); bit++) {
			std::vector<uint8_t> t = sealed;
			t[bit / 8] ^= static_cast<uint8_t>(0x80 >> (bit % 8));
			auto r = opener.open(t);
			ASSERT_FALSE(r.ok()) << "bit " << bit;
			/* Past the identity bytes, only the tag can catch it. */
			if (bit >= 24) {
				EXPECT_EQ(r.error(), DecodeError::BadTag) << "bit " << bit;
			}
		}
	}
}

TEST(SecureChannel, IdentityBytesAreCheckedLikeThePlainDecoder)
{
	SecureChannel rx(testKey(), SecureRole::Receiver);
	std::vector<uint8_t> t = kSealedBySender;
	t[0] = 0xfd;
	EXPECT_EQ(rx.open(t).error(), DecodeError::BadMagic);
	t = kSealedBySender;
	t[1] = 0x23;
	EXPECT_EQ(rx.open(t).error(), DecodeError::BadVersion);
	EXPECT_EQ(rx.open(kPlain).error(), DecodeError::NotEncrypted);
	EXPECT_EQ(rx.open(std::vector<uint8_t>(kMaxDatagramSize + 1, 0xfc)).error(), DecodeError::TooLarge);
}

TEST(SecureChannel, WrongKeyIsRejected)
{
	SecureChannel rx(testKey(1), SecureRole::Receiver);
	auto r = rx.open(kSealedBySender);
	ASSERT_FALSE(r.ok());
	EXPECT_EQ(r.error(), DecodeError::BadTag);
}

TEST(SecureChannel, ReflectedDatagramDoesNotOpen)
{
	/* A sender's own datagram sent back at it: the direction byte of the nonce differs. */
	SecureChannel tx(testKey(), SecureRole::Sender);
	EXPECT_EQ(tx.open(kSealedBySender).error(), DecodeError::BadTag);
	SecureChannel rx(testKey(), SecureRole::Receiver, kReceiverId);
	EXPECT_FALSE(rx.open(kSealedByReceiver).ok());
}

TEST(SecureChannel, EveryTruncatedPrefixAndAnExtensionAreRejected)
{
	SecureChannel rx(testKey(), SecureRole::Receiver);
	for (std::size_t n = 0; n < kSealedBySender.size(); n++) {
		auto r = rx.open(std::span<const uint8_t>(kSealedBySender).first(n));
		ASSERT_FALSE(r.ok()) << n;
		EXPECT_EQ(r.error(), n < kHeaderSize + kTagSize ? DecodeError::Truncated : DecodeError::BadTag) << n;
	}
	std::vector<uint8_t> longer = kSealedBySender;
	longer.push_back(0);
	EXPECT_EQ(rx.open(longer).error(), DecodeError::BadTag);
}

TEST(SecureChannel, ReplayIsRejectedAfterTheFirstCopy)
{
	SecureChannel tx(testKey(), SecureRole::Sender);
	SecureChannel rx(testKey(), SecureRole::Receiver);
	ReplayTracker replay;
	const Message bye = Bye{ 1, ByeReason::Normal };
	auto s5 = tx.seal(plainDatagram(bye, 500));
	auto s9 = tx.seal(plainDatagram(bye, 900));
	ASSERT_TRUE(s5.ok() && s9.ok());
	EXPECT_TRUE(rx.open(*s5, replay).ok());
	EXPECT_EQ(rx.open(*s5, replay).error(), DecodeError::Replayed);

	/* A forgery claiming a far-ahead sequence fails its tag and moves nothing... */
	std::vector<uint8_t> forged = *s9;
	forged[10] ^= 0x40;
	EXPECT_EQ(rx.open(forged, replay).error(), DecodeError::BadTag);
	/* ...so an older authentic datagram still in the window is accepted. */
	auto s400 = tx.seal(plainDatagram(bye, 400));
	EXPECT_TRUE(rx.open(*s400, replay).ok());
	EXPECT_TRUE(rx.open(*s9, replay).ok());
	/* 900 moved the window past 500 - 128. */
	auto s600 = tx.seal(plainDatagram(bye, 600));
	EXPECT_EQ(rx.open(*s600, replay).error(), DecodeError::Replayed);
}

TEST(SecureChannel, ReceiversSharingAKeyKeepApartNoncesAndWindows)
{
	SecureChannel a(testKey(), SecureRole::Receiver);
	SecureChannel b(testKey(), SecureRole::Receiver);
	SecureChannel tx(testKey(), SecureRole::Sender);
	EXPECT_NE(a.endpointId(), 0u);
	EXPECT_NE(a.endpointId(), b.endpointId());
	/* Same session and sequence from two receivers: different keystreams, both authentic. */
	auto sa = a.seal(kPlain);
	auto sb = b.seal(kPlain);
	ASSERT_TRUE(sa.ok() && sb.ok());
	EXPECT_NE(std::vector<uint8_t>(sa->begin() + 19, sa->end()), std::vector<uint8_t>(sb->begin() + 19, sb->end()));
	ReplayTracker replay;
	EXPECT_TRUE(tx.open(*sa, replay).ok());
	EXPECT_TRUE(tx.open(*sb, replay).ok());
	EXPECT_EQ(tx.open(*sa, replay).error(), DecodeError::Replayed);
	/* The endpoint id is authenticated: claiming another receiver's breaks the tag. */
	std::vector<uint8_t> swapped = *sa;
	swapped[18] ^= 1;
	EXPECT_EQ(tx.open(swapped, replay).error(), DecodeError::BadTag);
}

TEST(SecureChannel, KeysMoveAndWipe)
{
	Key k = testKey(5);
	Key moved(std::move(k));
	EXPECT_EQ(moved.bytes()[0], 5);
	for (uint8_t b : k.bytes())
		EXPECT_EQ(b, 0);
	Key r1 = Key::random(), r2 = Key::random();
	EXPECT_NE(std::vector<uint8_t>(r1.bytes().begin(), r1.bytes().end()),
		  std::vector<uint8_t>(r2.bytes().begin(), r2.bytes().end()));
}

} /* namespace */
