/* SPDX-License-Identifier: MIT */
/* Secure mode: golden bytes, session keys, sequence guards, and every kind of tampering rejected. */
#include <gtest/gtest.h>

#include <algorithm>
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

/* The worked example's salt, a0 a1 ... af. */
SecureChannelOptions exampleSalt()
{
	SecureChannelOptions o;
	std::array<uint8_t, kSaltSize> s;
	for (std::size_t i = 0; i < s.size(); i++)
		s[i] = static_cast<uint8_t>(0xa0 + i);
	o.fixedSalt = s;
	return o;
}

constexpr uint64_t kReceiverId = 0x0102030405060708ull;

/*
 * docs/secure-mode.md section 7. Computed independently (Python: hashlib's
 * BLAKE2b, a hand-written HChaCha20, python3-cryptography's ChaCha20-Poly1305)
 * from the layout in the doc, not with this code.
 */
/* SESSION 640x480, 30 fps, JPEG of 20000 bytes in 18 fragments of 1167; session 0x01020304, sequence 4. */
const std::vector<uint8_t> kPlainSession = fromHex(
	"fc110001020304000000040280" "01e00000001e0000000101460200050001000004000000004e20048f001212345678"
	"000000002c448cd8");
/* docs/protocol.md 10.1, the hand-checkable KEYFRAME: session 0x01020304, sequence 5. */
const std::vector<uint8_t> kPlainKeyframe = fromHex("fc1300010203040000000502000000"
						    "0a36074d18800000c800000c8a60ea6e8c2b");
/* REQUEST SESSION from a receiver about session 0x01020304, its sequence 5. */
const std::vector<uint8_t> kPlainRequest = fromHex("fc1700010203040000000501001291f094");

const std::vector<uint8_t> kSealedSession = fromHex(
	"fc11010102030400000004" "a0a1a2a3a4a5a6a7a8a9aaabacadaeaf"
	"5f25a8dd430527e4c8b210ad080663a3cd5b70c32c8fed00bbcae522256df5a2c2b80fa6406b96c1"
	"eb554eca4a0058bd40f8f89cd215e352");
const std::vector<uint8_t> kSealedKeyframe = fromHex(
	"fc13010102030400000005" "b9de23a578aeb9b816319b639225c074f60f" "fbf8f7a92ed94ed0252dbcd7c875eb57");
const std::vector<uint8_t> kSealedRequest = fromHex(
	"fc17010102030400000005" "0102030405060708" "e168" "01bc5641c80ab420183da4acd44b3ce8");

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

std::vector<uint8_t> plainDatagram(const Message &m, uint32_t sequence = 7, uint32_t sessionId = 0xdeadbeef)
{
	auto d = encodeDatagram({ 0, sessionId, sequence }, m);
	EXPECT_TRUE(d.ok());
	return d.ok() ? *d : std::vector<uint8_t>{};
}

/* A receiver that has opened the worked example's SESSION, so it holds that session's key. */
SecureChannel exampleReceiver()
{
	SecureChannel rx(testKey(), SecureRole::Receiver, 99);
	EXPECT_TRUE(rx.open(kSealedSession).ok());
	return rx;
}

TEST(SecureChannel, GoldenBytesFromSender)
{
	SecureChannel tx(testKey(), SecureRole::Sender, exampleSalt());
	auto sealedSession = tx.seal(kPlainSession);
	ASSERT_TRUE(sealedSession.ok());
	EXPECT_EQ(*sealedSession, kSealedSession);
	EXPECT_EQ(sealedSession->size(), kPlainSession.size() + kSealGrowthSession);
	auto sealedKeyframe = tx.seal(kPlainKeyframe);
	ASSERT_TRUE(sealedKeyframe.ok());
	EXPECT_EQ(*sealedKeyframe, kSealedKeyframe);
	EXPECT_EQ(sealedKeyframe->size(), kPlainKeyframe.size() + kSealGrowthSender);

	/* The plain SESSION of the example is a valid one. */
	auto d = decodeDatagram(kPlainSession);
	ASSERT_TRUE(d.ok()) << toString(d.error());
	ASSERT_TRUE(std::holds_alternative<SessionParams>(d->message));
	EXPECT_EQ(std::get<SessionParams>(d->message).fragmentSize, kMaxSecureFragmentPayload);

	/* A receiver opens the keyframe only once the SESSION taught it the key. */
	SecureChannel rx(testKey(), SecureRole::Receiver, 99);
	EXPECT_FALSE(rx.hasSessionKey(0x01020304));
	EXPECT_EQ(rx.open(kSealedKeyframe).error(), DecodeError::NoSessionKey);
	auto session = rx.openDetailed(kSealedSession);
	ASSERT_TRUE(session.ok()) << toString(session.error());
	EXPECT_EQ(session->datagram, kPlainSession);
	EXPECT_EQ(session->endpoint, 0u);
	EXPECT_EQ(session->stream, 0xa0a1a2a3a4a5a6a7ull);
	EXPECT_TRUE(rx.hasSessionKey(0x01020304));
	EXPECT_EQ(rx.counters().keysLearned, 1u);
	auto keyframe = rx.open(kSealedKeyframe);
	ASSERT_TRUE(keyframe.ok()) << toString(keyframe.error());
	EXPECT_EQ(*keyframe, kPlainKeyframe);
}

TEST(SecureChannel, GoldenBytesFromReceiver)
{
	SecureChannel rx(testKey(), SecureRole::Receiver, kReceiverId);
	SecureChannel tx(testKey(), SecureRole::Sender);
	auto sealed = rx.seal(kPlainRequest);
	ASSERT_TRUE(sealed.ok());
	EXPECT_EQ(*sealed, kSealedRequest);
	EXPECT_EQ(sealed->size(), kPlainRequest.size() + kSealGrowthReceiver);
	/* The sender needs no session key for it: receivers seal under one key of their own. */
	auto opened = tx.openDetailed(kSealedRequest);
	ASSERT_TRUE(opened.ok()) << toString(opened.error());
	EXPECT_EQ(opened->datagram, kPlainRequest);
	EXPECT_EQ(opened->endpoint, kReceiverId);
	EXPECT_EQ(opened->stream, kReceiverId);
	EXPECT_EQ(opened->session, 0x01020304u);
	EXPECT_EQ(opened->sequence, 5u);
	auto d = decodeDatagram(opened->datagram);
	ASSERT_TRUE(d.ok());
	EXPECT_EQ(d->message, Message{ Request{ kRequestSession } });
}

TEST(SecureChannel, RoundTripEveryMessageThroughTheV1Decoder)
{
	SecureChannel tx(testKey(), SecureRole::Sender);
	SecureChannel rx(testKey(), SecureRole::Receiver);
	TextureFragment f{ 1, 5, std::vector<uint8_t>(kMaxSecureFragmentPayload, 0x5a) };
	const std::vector<Message> messages = { session(), f, Bye{ 77, ByeReason::Normal } };
	uint32_t sequence = 7;
	for (const Message &m : messages) {
		const auto plain = plainDatagram(m, sequence++);
		auto sealed = tx.seal(plain);
		ASSERT_TRUE(sealed.ok());
		EXPECT_LE(sealed->size(), kMaxDatagramSize);
		EXPECT_EQ((*sealed)[2], kFlagEncrypted);
		/* The body does not appear in clear. */
		EXPECT_EQ(std::search(sealed->begin(), sealed->end(), plain.begin() + kHeaderSize,
				      plain.begin() + kHeaderSize + 8),
			  sealed->end());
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
	auto over = tx.seal(
		plainDatagram(TextureFragment{ 0, 5, std::vector<uint8_t>(kMaxSecureFragmentPayload + 1, 1) }, 8));
	ASSERT_FALSE(over.ok());
	EXPECT_EQ(over.error(), EncodeError::TooLarge);
}

TEST(SecureChannel, SealRefusesWhatIsNotAPlainDatagram)
{
	SecureChannel tx(testKey(), SecureRole::Sender);
	std::vector<uint8_t> badCrc = kPlainKeyframe;
	badCrc.back() ^= 1;
	std::vector<uint8_t> flagged = kPlainKeyframe;
	flagged[2] = kFlagEncrypted;
	std::vector<uint8_t> badMagic = kPlainKeyframe;
	badMagic[0] = 0;
	for (const auto &in : { badCrc, flagged, badMagic,
				std::vector<uint8_t>(kPlainKeyframe.begin(), kPlainKeyframe.begin() + 14),
				std::vector<uint8_t>{} }) {
		auto r = tx.seal(in);
		ASSERT_FALSE(r.ok());
		EXPECT_EQ(r.error(), EncodeError::BadValue);
	}
	/* Nothing was sealed, so nothing was reserved: the example still seals. */
	EXPECT_EQ(tx.sessionKeyCount(), 0u);
}

TEST(SecureChannel, EverySingleBitFlipIsRejectedAndTeachesNothing)
{
	SecureChannel rx = exampleReceiver();
	SecureChannel tx(testKey(), SecureRole::Sender);
	const std::pair<const std::vector<uint8_t> *, SecureChannel *> cases[] = {
		{ &kSealedSession, &rx }, { &kSealedKeyframe, &rx }, { &kSealedRequest, &tx } };
	for (const auto &[sealedPtr, openerPtr] : cases) {
		const std::vector<uint8_t> &sealed = *sealedPtr;
		SecureChannel &opener = *openerPtr;
		ASSERT_TRUE(opener.open(sealed).ok());
		for (std::size_t bit = 0; bit < 8 * sealed.size(); bit++) {
			std::vector<uint8_t> t = sealed;
			t[bit / 8] ^= static_cast<uint8_t>(0x80 >> (bit % 8));
			auto r = opener.open(t);
			ASSERT_FALSE(r.ok()) << "bit " << bit;
			/*
			 * Past the identity bytes only the tag can catch it, but a
			 * keyframe claiming another session id has no key to check.
			 */
			if (bit >= 24 && !(sealedPtr == &kSealedKeyframe && bit < 56)) {
				EXPECT_EQ(r.error(), DecodeError::BadTag) << "bit " << bit;
			}
		}
	}
	/* Forged SESSIONs (a flipped salt, session id or type) taught no key. */
	EXPECT_EQ(rx.sessionKeyCount(), 1u);
	EXPECT_EQ(rx.counters().keysLearned, 1u);
	EXPECT_TRUE(rx.open(kSealedKeyframe).ok());
}

TEST(SecureChannel, IdentityBytesAreCheckedLikeThePlainDecoder)
{
	SecureChannel rx = exampleReceiver();
	std::vector<uint8_t> t = kSealedKeyframe;
	t[0] = 0xfd;
	EXPECT_EQ(rx.open(t).error(), DecodeError::BadMagic);
	t = kSealedKeyframe;
	t[1] = 0x23;
	EXPECT_EQ(rx.open(t).error(), DecodeError::BadVersion);
	EXPECT_EQ(rx.open(kPlainKeyframe).error(), DecodeError::NotEncrypted);
	EXPECT_EQ(rx.open(std::vector<uint8_t>(kMaxDatagramSize + 1, 0xfc)).error(), DecodeError::TooLarge);
}

TEST(SecureChannel, WrongKeyIsRejected)
{
	SecureChannel rx(testKey(1), SecureRole::Receiver);
	EXPECT_EQ(rx.open(kSealedSession).error(), DecodeError::BadTag);
	EXPECT_FALSE(rx.hasSessionKey(0x01020304));
	SecureChannel tx(testKey(1), SecureRole::Sender);
	EXPECT_EQ(tx.open(kSealedRequest).error(), DecodeError::BadTag);
}

TEST(SecureChannel, ReflectedDatagramDoesNotOpen)
{
	/* A sender's own datagram sent back at it: the direction's key and nonce byte differ. */
	SecureChannel tx(testKey(), SecureRole::Sender, exampleSalt());
	ASSERT_TRUE(tx.seal(kPlainSession).ok());
	EXPECT_EQ(tx.open(kSealedSession).error(), DecodeError::BadTag);
	EXPECT_EQ(tx.open(kSealedKeyframe).error(), DecodeError::BadTag);
	SecureChannel rx = exampleReceiver();
	/* A receiver takes it for a sender's datagram, of a session it has no key for... */
	EXPECT_EQ(SecureChannel(testKey(), SecureRole::Receiver, kReceiverId).open(kSealedRequest).error(),
		  DecodeError::NoSessionKey);
	/* ...or, once it has that session's key, one that fails the tag. */
	EXPECT_EQ(rx.open(kSealedRequest).error(), DecodeError::BadTag);
}

TEST(SecureChannel, EveryTruncatedPrefixAndAnExtensionAreRejected)
{
	SecureChannel rx = exampleReceiver();
	SecureChannel tx(testKey(), SecureRole::Sender);
	const std::tuple<const std::vector<uint8_t> *, SecureChannel *, std::size_t> cases[] = {
		{ &kSealedSession, &rx, kHeaderSize + kSaltSize + kTagSize },
		{ &kSealedKeyframe, &rx, kHeaderSize + kTagSize },
		{ &kSealedRequest, &tx, kHeaderSize + kEndpointIdSize + kTagSize } };
	for (const auto &[sealedPtr, openerPtr, minimum] : cases) {
		const std::vector<uint8_t> &sealed = *sealedPtr;
		for (std::size_t n = 0; n < sealed.size(); n++) {
			auto r = openerPtr->open(std::span<const uint8_t>(sealed).first(n));
			ASSERT_FALSE(r.ok()) << n;
			EXPECT_EQ(r.error(), n < minimum ? DecodeError::Truncated : DecodeError::BadTag) << n;
		}
		std::vector<uint8_t> longer = sealed;
		longer.push_back(0);
		EXPECT_EQ(openerPtr->open(longer).error(), DecodeError::BadTag);
	}
	EXPECT_EQ(rx.sessionKeyCount(), 1u);
}

TEST(SecureChannel, ReplayIsRejectedAfterTheFirstCopy)
{
	SecureChannel tx(testKey(), SecureRole::Sender);
	SecureChannel rx(testKey(), SecureRole::Receiver);
	ReplayTracker replay;
	const Message bye = Bye{ 1, ByeReason::Normal };
	auto s3 = tx.seal(plainDatagram(session(), 300));
	auto s4 = tx.seal(plainDatagram(bye, 400));
	auto s5 = tx.seal(plainDatagram(bye, 500));
	auto s6 = tx.seal(plainDatagram(bye, 600));
	auto s9 = tx.seal(plainDatagram(bye, 900));
	ASSERT_TRUE(s3.ok() && s4.ok() && s5.ok() && s6.ok() && s9.ok());
	EXPECT_TRUE(rx.open(*s3, replay).ok());
	EXPECT_TRUE(rx.open(*s5, replay).ok());
	EXPECT_EQ(rx.open(*s5, replay).error(), DecodeError::Replayed);

	/* A forgery claiming a far-ahead sequence fails its tag and moves nothing... */
	std::vector<uint8_t> forged = *s9;
	forged[10] ^= 0x40;
	EXPECT_EQ(rx.open(forged, replay).error(), DecodeError::BadTag);
	/* ...so an older authentic datagram still in the window is accepted. */
	EXPECT_TRUE(rx.open(*s4, replay).ok());
	EXPECT_TRUE(rx.open(*s9, replay).ok());
	/* 900 moved the window past 600 - 128 (and the SESSION at 300). */
	EXPECT_EQ(rx.open(*s6, replay).error(), DecodeError::Replayed);
	EXPECT_EQ(rx.open(*s3, replay).error(), DecodeError::Replayed);
}

TEST(SecureChannel, ReceiversSharingAKeyKeepApartNoncesAndWindows)
{
	SecureChannel a(testKey(), SecureRole::Receiver);
	SecureChannel b(testKey(), SecureRole::Receiver);
	SecureChannel tx(testKey(), SecureRole::Sender);
	EXPECT_NE(a.endpointId(), 0u);
	EXPECT_NE(a.endpointId(), b.endpointId());
	/* Same session and sequence from two receivers: different keystreams, both authentic. */
	auto sa = a.seal(kPlainRequest);
	auto sb = b.seal(kPlainRequest);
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

TEST(SecureChannel, TwoRunsUnderOneSessionIdShareNoKey)
{
	/* Two sender runs that drew the same session id, sealing the same sequence numbers. */
	SecureChannel runA(testKey(), SecureRole::Sender);
	SecureChannel runB(testKey(), SecureRole::Sender);
	const auto sessionPlain = plainDatagram(session(), 7);
	const auto byePlain = plainDatagram(Bye{ 1, ByeReason::Normal }, 8);
	auto sessionA = runA.seal(sessionPlain), sessionB = runB.seal(sessionPlain);
	auto byeA = runA.seal(byePlain), byeB = runB.seal(byePlain);
	ASSERT_TRUE(sessionA.ok() && sessionB.ok() && byeA.ok() && byeB.ok());
	/* Random salts, so different keys: nothing of the ciphertexts repeats. */
	EXPECT_NE(std::vector<uint8_t>(sessionA->begin() + 11, sessionA->begin() + 27),
		  std::vector<uint8_t>(sessionB->begin() + 11, sessionB->begin() + 27));
	EXPECT_NE(std::vector<uint8_t>(byeA->begin() + 11, byeA->end()),
		  std::vector<uint8_t>(byeB->begin() + 11, byeB->end()));

	SecureChannel rx(testKey(), SecureRole::Receiver);
	ReplayTracker replay;
	ASSERT_TRUE(rx.open(*sessionA, replay).ok());
	EXPECT_TRUE(rx.open(*byeA, replay).ok());
	EXPECT_EQ(rx.open(*byeB, replay).error(), DecodeError::BadTag);
	/* Run B's SESSION replaces the key; the replay windows are per run, so its sequence 7 is new. */
	ASSERT_TRUE(rx.open(*sessionB, replay).ok());
	EXPECT_TRUE(rx.open(*byeB, replay).ok());
	EXPECT_EQ(rx.sessionKeyCount(), 1u);
	/* A replayed SESSION of run A does not switch the key back. */
	EXPECT_EQ(rx.open(*sessionA, replay).error(), DecodeError::Replayed);
	EXPECT_EQ(rx.counters().keysLearned, 2u);
	auto again = runB.seal(plainDatagram(Bye{ 1, ByeReason::Normal }, 9));
	ASSERT_TRUE(again.ok());
	EXPECT_TRUE(rx.open(*again, replay).ok());
}

TEST(SecureChannel, SessionKeysAreBoundedLeastRecentlyUsedFirst)
{
	SecureChannel tx(testKey(), SecureRole::Sender);
	SecureChannel rx(testKey(), SecureRole::Receiver);
	std::vector<std::vector<uint8_t>> keyframes;
	for (uint32_t id = 1; id <= kMaxSessionKeys + 1; id++) {
		auto s = tx.seal(plainDatagram(session(), 0, id));
		auto k = tx.seal(plainDatagram(Bye{ 1, ByeReason::Normal }, 1, id));
		ASSERT_TRUE(s.ok() && k.ok());
		ASSERT_TRUE(rx.open(*s).ok());
		keyframes.push_back(*k);
		/* Session 1 stays in use, so session 2 is the least recently used. */
		ASSERT_TRUE(rx.open(keyframes[0]).ok());
	}
	EXPECT_EQ(rx.sessionKeyCount(), kMaxSessionKeys);
	EXPECT_EQ(rx.counters().keysEvicted, 1u);
	EXPECT_EQ(tx.sessionKeyCount(), kMaxSessionKeys);
	EXPECT_EQ(tx.counters().keysEvicted, 1u);
	EXPECT_EQ(rx.open(keyframes[1]).error(), DecodeError::NoSessionKey);
	EXPECT_TRUE(rx.open(keyframes[0]).ok());
	EXPECT_TRUE(rx.open(keyframes[kMaxSessionKeys]).ok());
}

TEST(SecureChannel, SequenceMustMoveForwardUnderASessionId)
{
	SecureChannel tx(testKey(), SecureRole::Sender);
	const Message bye = Bye{ 1, ByeReason::Normal };
	ASSERT_TRUE(tx.seal(plainDatagram(bye, 7)).ok());
	EXPECT_EQ(tx.seal(plainDatagram(bye, 7)).error(), EncodeError::SequenceReused);
	EXPECT_EQ(tx.seal(plainDatagram(bye, 6)).error(), EncodeError::SequenceReused);
	/* A refusal changes nothing; gaps are fine. */
	EXPECT_TRUE(tx.seal(plainDatagram(bye, 8)).ok());
	EXPECT_TRUE(tx.seal(plainDatagram(bye, 20)).ok());
	EXPECT_EQ(tx.seal(plainDatagram(bye, 19)).error(), EncodeError::SequenceReused);
	/* Another session id has its own guard. */
	EXPECT_TRUE(tx.seal(plainDatagram(bye, 7, 0x1234)).ok());
}

TEST(SecureChannel, SequenceSpaceOfASessionIdRunsOut)
{
	/* A random start near the wrap: the space counts from the first sequence, modulo 2^32. */
	SecureChannel tx(testKey(), SecureRole::Sender);
	SecureChannel rx(testKey(), SecureRole::Receiver);
	const uint32_t first = 0xfffffff0u;
	const uint32_t lastAllowed = static_cast<uint32_t>(first + kMaxSealsPerSession - 1);
	auto s = tx.seal(plainDatagram(session(), first));
	ASSERT_TRUE(s.ok());
	ASSERT_TRUE(rx.open(*s).ok());
	const Message bye = Bye{ 1, ByeReason::Normal };
	auto last = tx.seal(plainDatagram(bye, lastAllowed));
	ASSERT_TRUE(last.ok());
	EXPECT_TRUE(rx.open(*last).ok());
	EXPECT_EQ(tx.seal(plainDatagram(bye, lastAllowed + 1)).error(), EncodeError::SequenceExhausted);
	EXPECT_EQ(tx.seal(plainDatagram(bye, first - 1)).error(), EncodeError::SequenceExhausted);
	EXPECT_EQ(tx.seal(plainDatagram(bye, first + 0x80000000u)).error(), EncodeError::SequenceReused);
	/* Everything the session id can still name was used: 7 and 0xfffffff0 alike. */
	EXPECT_EQ(tx.seal(plainDatagram(bye, 7)).error(), EncodeError::SequenceReused);
	EXPECT_EQ(tx.seal(plainDatagram(bye, first)).error(), EncodeError::SequenceReused);
	/* A new session id starts afresh. */
	EXPECT_TRUE(tx.seal(plainDatagram(bye, first, 0x5678)).ok());
}

TEST(SecureChannel, ReceiverTakesANewEndpointIdRatherThanRepeatANonce)
{
	SecureChannel rx(testKey(), SecureRole::Receiver, kReceiverId);
	SecureChannel tx(testKey(), SecureRole::Sender);
	ReplayTracker replay;
	auto a = rx.seal(kPlainRequest);
	ASSERT_TRUE(a.ok());
	EXPECT_EQ(rx.counters().endpointRotations, 0u);
	/* The same sequence again (a session layer that restarted its counter). */
	auto b = rx.seal(kPlainRequest);
	ASSERT_TRUE(b.ok());
	EXPECT_EQ(rx.counters().endpointRotations, 1u);
	EXPECT_NE(rx.endpointId(), kReceiverId);
	EXPECT_NE(std::vector<uint8_t>(a->begin() + 19, a->end()), std::vector<uint8_t>(b->begin() + 19, b->end()));
	auto oa = tx.openDetailed(*a, replay);
	auto ob = tx.openDetailed(*b, replay);
	ASSERT_TRUE(oa.ok() && ob.ok());
	EXPECT_EQ(oa->endpoint, kReceiverId);
	EXPECT_EQ(ob->endpoint, rx.endpointId());
	EXPECT_EQ(oa->datagram, ob->datagram);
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
