/* SPDX-License-Identifier: MIT */
/* Wire format v2 (docs/protocol.md section 11): both header forms, the optional CRC, SESSION v2, KEYFRAME v2. */
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_encoder.h"
#include "facewire/protocol/range_bits.h"
#include "facewire/protocol/range_coder.h"

#include "real_keyframes.h"

using namespace facewire::protocol;

namespace {

constexpr uint32_t kSession = 0x01020304;
constexpr uint32_t kSequence = 5;

/* The four v2 headers of one datagram: long or short, with or without the CRC trailer. */
struct Form {
	const char *name;
	uint8_t flags;
};
constexpr Form kForms[] = {
	{ "short", 0 },
	{ "short+crc", kFlagCrc },
	{ "long", kFlagLong },
	{ "long+crc", kFlagLong | kFlagCrc },
};

DatagramHeader v2Header(uint8_t flags, uint32_t session = kSession, uint32_t sequence = kSequence)
{
	return DatagramHeader{ flags, session, sequence, kVersion2 };
}

/* What a decoder returns for a header: the short form carries only the low 16 bits. */
DatagramHeader decodedHeader(const DatagramHeader &h)
{
	if (h.flags & kFlagLong)
		return h;
	return DatagramHeader{ h.flags, h.session & kShortFieldMask, h.sequence & kShortFieldMask, kVersion2 };
}

/* test_datagram.cpp's golden SESSION, with the v2 fields of docs/protocol.md 11.3. */
SessionParams goldenSession()
{
	SessionParams s;
	s.width = 512;
	s.height = 480;
	s.frameRateNum = 30;
	s.frameRateDen = 1;
	s.quantStep = 512;
	s.lookahead = 5;
	s.thresholdMode = ThresholdMode::RelativeIod;
	s.threshold = 0x799;
	s.textureCodec = TextureCodec::Jpeg;
	s.textureSize = 10000;
	s.fragmentSize = 1179;
	s.fragmentCount = 9;
	s.textureCrc = 0xcafef00d;
	s.baseFrame = 0;
	s.maxDelayMs = 100;
	s.residualBound = 1536;	/* 1.5 px */
	s.modelId = 1;
	s.modelSize = 3149;
	s.modelFragments = 3;	/* ceil(3149 / 1179) */
	s.modelCrc = 0x12345678;
	s.cropX = 16;
	s.cropY = 8;
	s.cropWidth = 480;
	s.cropHeight = 464;
	s.textureLayers = 2;
	s.layerEnd[0] = 2000;
	s.layerCrc[0] = 0xdeadbeef;
	return s;
}

SessionParams v1Session()
{
	SessionParams s = goldenSession();
	s.maxDelayMs = 0;
	s.residualBound = 0;
	s.modelId = 0;
	s.modelSize = 0;
	s.modelFragments = 0;
	s.modelCrc = 0;
	s.cropX = s.cropY = s.cropWidth = s.cropHeight = 0;
	s.textureLayers = 1;
	s.layerEnd = {};
	s.layerCrc = {};
	return s;
}

/*
 * v1's golden KEYFRAME (docs/protocol.md 10.1) at the scheme's 70 points:
 * points 2..69 repeat point 1, so every added value codes as one 0 bit and
 * the bit stream stays readable by hand.
 */
KeyframeMessage goldenKeyframe()
{
	KeyframeMessage m;
	m.pointCount = kSchemeDlib68Iris2Points;
	CodedKeyframe p;
	p.frame = 10;
	p.coding = KeyframeCoding::Predictive;
	p.reference = 7;
	p.tx = 3;
	p.ty = -1;
	p.values.assign(2 * kSchemeDlib68Iris2Points, 0);
	p.values[1] = 1;
	p.values[2] = -1;
	CodedKeyframe i;
	i.frame = 7;
	i.coding = KeyframeCoding::Intra;
	i.values.resize(2 * kSchemeDlib68Iris2Points);
	for (std::size_t n = 0; n < i.values.size(); n += 2) {
		i.values[n] = n == 0 ? 100 : 103;
		i.values[n + 1] = n == 0 ? 200 : 198;
	}
	m.records = { p, i };
	return m;
}

/*
 * Frozen from the encoder, then checked against section 11 field by field
 * (docs/protocol.md 11.9 lists the bits), and the range-coded bytes and the
 * CRC recomputed by a separate script written from docs/range-coder.md (a
 * big-integer coder without the carry cache) and a bitwise CRC-32C.
 */
const std::vector<uint8_t> kGoldenShortKeyframe = {
	0xfc, 0x23, 0x00, 0x03, 0x04, 0x00, 0x05,	/* magic, v2/KEYFRAME, flags 0 (short, no CRC), tag 0x0304, sequence 5 */
	0x00, 0x00, 0x00, 0x0a,				/* newest frame 10 */
	/* range-coded stream: 377 direct bits, 47 bytes */
	0x2b, 0x03, 0xa6, 0x7f, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
	0x00, 0x00, 0x00, 0x00, 0x0c, 0x00, 0x00, 0x00, 0x32, 0x00, 0x00, 0x03, 0x23, 0xf7, 0x00, 0x00,
	0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
};
const std::vector<uint8_t> kGoldenLongSession = {
	0xfc, 0x21, 0x06, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05,	/* v2/SESSION, flags long + CRC */
	0x02, 0x00, 0x01, 0xe0,						/* 512 x 480 */
	0x00, 0x00, 0x00, 0x1e, 0x00, 0x00, 0x00, 0x01,			/* 30/1 fps */
	0x01, 0x46, 0x02, 0x00,						/* scheme 1, 70 points, step 512 */
	0x05, 0x01, 0x01, 0x00,						/* N 5, relative, JPEG, reserved */
	0x00, 0x00, 0x07, 0x99,						/* threshold */
	0x00, 0x00, 0x27, 0x10,						/* 10000 bytes */
	0x04, 0x9b, 0x00, 0x09,						/* 1179 per fragment, 9 of them */
	0xca, 0xfe, 0xf0, 0x0d,						/* texture CRC */
	0x00, 0x00, 0x00, 0x00,						/* base frame */
	0x00, 0x64, 0x06, 0x00,						/* maxDelay 100 ms, residual bound 1.5 px */
	0x01, 0x0c, 0x4d, 0x00, 0x03,					/* model 1: 3149 bytes in 3 fragments */
	0x12, 0x34, 0x56, 0x78,						/* model CRC */
	0x00, 0x10, 0x00, 0x08, 0x01, 0xe0, 0x01, 0xd0,			/* crop 480 x 464 at (16, 8) */
	0x02, 0x00,							/* 2 layers, all of the texture's codec */
	0x00, 0x00, 0x07, 0xd0, 0xde, 0xad, 0xbe, 0xef,			/* layer 0: bytes 0..1999, its CRC */
	0x25, 0xa7, 0x9d, 0xfe,						/* CRC-32C */
};

Heartbeat receiverHeartbeat()
{
	Heartbeat h;
	h.role = PeerRole::Receiver;
	h.state = kStateHasSession | kStateTextureComplete;
	h.fragmentsHeld = 9;
	h.lastFrame = 100;
	h.echoSequence = 0x12345678;
	h.datagrams = 512;
	h.lost = 3;
	h.challenge = 0x0102030405060708ull;
	h.response = 0x1112131415161718ull;
	return h;
}

Heartbeat senderHeartbeat()
{
	Heartbeat h;
	h.role = PeerRole::Sender;
	h.lastFrame = 42;
	h.datagrams = 7;
	h.clockFrame = 90;
	h.clockTime = 1765555200123456ull;
	h.challenge = 0xfedcba9876543210ull;
	return h;
}

/* Real records: the talk_d3 keyframes through the sender's encoder, R records a datagram. */
std::vector<KeyframeMessage> realKeyframeMessages(unsigned redundancy)
{
	KeyframeEncoder enc({ kSchemeDlib68Iris2Points, 32, redundancy });
	std::vector<KeyframeMessage> out;
	for (const auto &k : facewire::protocol::testing::kRealKeyframes) {
		KeyframeRecord r{ static_cast<uint32_t>(k[0]), std::vector<int32_t>(k.begin() + 1, k.end()) };
		auto m = enc.encode(r);
		EXPECT_TRUE(m.ok());
		if (m)
			out.push_back(*m);
	}
	return out;
}

struct Sample {
	const char *name;
	Message message;
};

/* One of each message type; SESSION only goes long (tested apart). */
std::vector<Sample> samples()
{
	std::vector<Sample> s = {
		{ "session", goldenSession() },
		{ "session without model", v1Session() },
		{ "fragment", TextureFragment{ 1, 3, { 0xde, 0xad, 0xbe, 0xef } } },
		{ "full fragment", TextureFragment{ 65534, 65535, std::vector<uint8_t>(kMaxFragmentPayload, 0x5a) } },
		{ "keyframe", goldenKeyframe() },
		{ "bye", Bye{ 100, ByeReason::SourceEnded } },
		{ "nack", Nack{ 9, { { 1, 2 }, { 7, 1 } } } },
		{ "receiver heartbeat", receiverHeartbeat() },
		{ "sender heartbeat", senderHeartbeat() },
		{ "request", Request{ kRequestTexture | kRequestIntra } },
	};
	const std::vector<KeyframeMessage> real = realKeyframeMessages(3);
	s.push_back({ "real intra keyframe", real.front() });
	s.push_back({ "real keyframe, 3 records", real.back() });
	return s;
}

std::vector<uint8_t> encoded(const DatagramHeader &h, const Message &m)
{
	auto r = encodeDatagram(h, m);
	EXPECT_TRUE(r.ok()) << (r ? "" : toString(r.error()));
	return r ? *r : std::vector<uint8_t>{};
}

DecodeError decodeError(const std::vector<uint8_t> &d, const DecodeLimits &limits = {})
{
	auto r = decodeDatagram(d, limits);
	EXPECT_FALSE(r.ok());
	return r ? DecodeError{} : r.error();
}

/* Appends a CRC-32C of everything so far: the trailer of a datagram with kFlagCrc. */
std::vector<uint8_t> sealed(std::vector<uint8_t> d)
{
	const uint32_t c = crc32c(d);
	for (int s = 24; s >= 0; s -= 8)
		d.push_back(static_cast<uint8_t>(c >> s));
	return d;
}

std::vector<uint8_t> withoutTrailer(const std::vector<uint8_t> &d)
{
	return { d.begin(), d.end() - kTrailerSize };
}

std::string hex(const std::vector<uint8_t> &d)
{
	std::string s;
	char b[8];
	for (std::size_t i = 0; i < d.size(); i++) {
		std::snprintf(b, sizeof(b), "0x%02x,%s", d[i], (i % 16 == 15) ? "\n" : " ");
		s += b;
	}
	return s;
}

/* A v2 KEYFRAME datagram (short, no CRC) with a hand-made body: newest frame, then the range-coded stream. */
template<typename Fill>
std::vector<uint8_t> handMadeKeyframe(uint32_t newest, Fill fill)
{
	std::vector<uint8_t> d = { kMagic, 0x23, 0x00, 0x03, 0x04, 0x00, 0x05 };
	for (int s = 24; s >= 0; s -= 8)
		d.push_back(static_cast<uint8_t>(newest >> s));
	RangeEncoder enc;
	RangeBitWriter bw(enc);
	fill(bw);
	const std::vector<uint8_t> coded = enc.finish();
	d.insert(d.end(), coded.begin(), coded.end());
	return d;
}

} /* namespace */

TEST(DatagramV2, GoldenBytes)
{
	const auto k = encodeDatagram(v2Header(0), goldenKeyframe());
	ASSERT_TRUE(k.ok());
	EXPECT_EQ(*k, kGoldenShortKeyframe) << hex(*k);
	const auto s = encodeDatagram(v2Header(kFlagLong | kFlagCrc), goldenSession());
	ASSERT_TRUE(s.ok());
	EXPECT_EQ(*s, kGoldenLongSession) << hex(*s);

	/* The sizes drawn in docs/protocol.md 11. */
	EXPECT_EQ(kGoldenLongSession.size(), kHeaderSize + kSessionV2BodySize + kSessionLayerMarkSize + kTrailerSize);
	EXPECT_EQ(kSessionV2BodySize, 63u);
	EXPECT_EQ(kGoldenShortKeyframe.size(), kShortHeaderSize + kKeyframeV2BodyFixedSize + 47);

	auto d = decodeDatagram(kGoldenShortKeyframe);
	ASSERT_TRUE(d.ok()) << toString(d.error());
	EXPECT_EQ(d->header, (DatagramHeader{ 0, 0x0304, 5, kVersion2 }));
	EXPECT_TRUE(d->header.shortForm());
	EXPECT_EQ(std::get<KeyframeMessage>(d->message), goldenKeyframe());
	d = decodeDatagram(kGoldenLongSession);
	ASSERT_TRUE(d.ok()) << toString(d.error());
	EXPECT_EQ(d->header, v2Header(kFlagLong | kFlagCrc));
	EXPECT_FALSE(d->header.shortForm());
	EXPECT_EQ(std::get<SessionParams>(d->message), goldenSession());
}

TEST(DatagramV2, RoundTripEveryMessageInEveryForm)
{
	/* Session and sequence with all 32 bits in use, so the short form visibly drops the high ones. */
	for (const Sample &s : samples()) {
		for (const Form &f : kForms) {
			const DatagramHeader h = v2Header(f.flags, 0xa1b2c3d4, 0xfffe0007);
			const bool isSession = std::holds_alternative<SessionParams>(s.message);
			auto e = encodeDatagram(h, s.message);
			if (!shortFormAllowed(messageType(s.message)) && !(f.flags & kFlagLong)) {
				ASSERT_FALSE(e.ok()) << s.name << " " << f.name;
				EXPECT_EQ(e.error(), EncodeError::BadValue) << s.name << " " << f.name;
				continue;
			}
			ASSERT_TRUE(e.ok()) << s.name << " " << f.name << ": " << toString(e.error());
			EXPECT_EQ(e->at(1), (kVersion2 << 4) | static_cast<uint8_t>(messageType(s.message)));
			EXPECT_EQ(e->at(2), f.flags);
			auto d = decodeDatagram(*e);
			ASSERT_TRUE(d.ok()) << s.name << " " << f.name << ": " << toString(d.error());
			EXPECT_EQ(d->header, decodedHeader(h)) << s.name << " " << f.name;
			EXPECT_EQ(d->header.shortForm(), !(f.flags & kFlagLong));
			EXPECT_EQ(d->message, s.message) << s.name << " " << f.name;
			/*
			 * Long with CRC is v1's layout under version 2, for the messages whose body v2 kept;
			 * a NACK's is v1's after the object byte (11.11).
			 */
			if (f.flags == (kFlagLong | kFlagCrc) && !isSession && !std::holds_alternative<KeyframeMessage>(s.message)) {
				auto v1 = encodeDatagram(DatagramHeader{ 0, h.session, h.sequence }, s.message);
				ASSERT_TRUE(v1.ok());
				const bool nack = std::holds_alternative<Nack>(s.message);
				EXPECT_EQ(e->size(), v1->size() + (nack ? 1 : 0)) << s.name;
				EXPECT_TRUE(std::equal(e->begin() + 3, e->begin() + kHeaderSize, v1->begin() + 3)) << s.name;
				if (nack) {
					EXPECT_EQ(e->at(kHeaderSize), kNackTexture);
				}
				EXPECT_TRUE(std::equal(e->begin() + kHeaderSize + (nack ? 1 : 0), e->end() - 4,
						       v1->begin() + kHeaderSize)) << s.name;
			}
		}
	}
}

TEST(DatagramV2, ExtendSixteenBits)
{
	/* Forwards and backwards across a 2^16 boundary. */
	EXPECT_EQ(extend16(0x0002, 0x0001ffff), 0x00020002u);
	EXPECT_EQ(extend16(0xffff, 0x00020001), 0x0001ffffu);
	/* Across 2^32, both ways: modulo 2^32. */
	EXPECT_EQ(extend16(0xffff, 5), 0xffffffffu);
	EXPECT_EQ(extend16(0x0002, 0xfffffff0), 0x00000002u);
	/* The value itself, and the edges of the window [expected - 2^15, expected + 2^15 - 1]. */
	EXPECT_EQ(extend16(0x5678, 0x12345678), 0x12345678u);
	EXPECT_EQ(extend16(0xd677, 0x12345678), 0x1234d677u);	/* + 0x7fff */
	EXPECT_EQ(extend16(0xd678, 0x12345678), 0x1233d678u);	/* + 0x8000 is - 0x8000 */
	EXPECT_EQ(extend16(0xd678, 0x12345678), 0x12345678u - 0x8000);
	EXPECT_EQ(extend16(0x0000, 0x00008000), 0x00000000u);
	EXPECT_EQ(extend16(0x0000, 0x00008001), 0x00010000u);
	/* A round trip for any value within the window of expected. */
	for (uint32_t expected : { 0u, 1u, 0x7fffu, 0x8000u, 0xffffu, 0x10000u, 0x7fffffffu, 0xffff8000u, 0xffffffffu })
		for (int32_t offset : { -0x8000, -0x7fff, -1, 0, 1, 0x7ffe, 0x7fff }) {
			const uint32_t v = expected + static_cast<uint32_t>(offset);
			EXPECT_EQ(extend16(static_cast<uint16_t>(v), expected), v) << expected << " " << offset;
		}
}

TEST(DatagramV2, Overhead)
{
	EXPECT_EQ(datagramOverhead(DatagramHeader{}), 15u);
	EXPECT_EQ(datagramOverhead(v2Header(0)), 7u);
	EXPECT_EQ(datagramOverhead(v2Header(kFlagCrc)), 11u);
	EXPECT_EQ(datagramOverhead(v2Header(kFlagLong)), 11u);
	EXPECT_EQ(datagramOverhead(v2Header(kFlagLong | kFlagCrc)), 15u);
	/* And what the encoder writes: overhead + body, the body the same in every form. */
	const Request request{ kRequestSession };
	for (const Form &f : kForms) {
		EXPECT_EQ(encoded(v2Header(f.flags), request).size(), datagramOverhead(v2Header(f.flags)) + kRequestBodySize)
			<< f.name;
	}
	EXPECT_EQ(encoded(DatagramHeader{ 0, kSession, kSequence }, request).size(), kOverhead + kRequestBodySize);
}

TEST(DatagramV2, EveryTruncatedPrefixRejected)
{
	/* Short, no CRC: the header needs 7 bytes, the body 4 more before the range-coded stream. */
	const std::vector<uint8_t> &k = kGoldenShortKeyframe;
	for (std::size_t n = 0; n < k.size(); n++) {
		const std::vector<uint8_t> prefix(k.begin(), k.begin() + n);
		EXPECT_EQ(decodeError(prefix), DecodeError::Truncated) << "keyframe prefix " << n;
	}
	/* Long with CRC: too short for header and trailer, or the trailer is gone. */
	const std::vector<uint8_t> &s = kGoldenLongSession;
	for (std::size_t n = 0; n < s.size(); n++) {
		const std::vector<uint8_t> prefix(s.begin(), s.begin() + n);
		EXPECT_EQ(decodeError(prefix), n < kHeaderSize + kTrailerSize ? DecodeError::Truncated : DecodeError::BadChecksum)
			<< "session prefix " << n;
	}
	/* With a valid CRC over the prefix, the body parser must notice. */
	const std::vector<uint8_t> b = withoutTrailer(s);
	for (std::size_t n = kHeaderSize; n < b.size(); n++)
		EXPECT_EQ(decodeError(sealed({ b.begin(), b.begin() + n })), DecodeError::Truncated) << "session body " << n;
	/* The same SESSION without its CRC: each cut is a body too short. */
	const std::vector<uint8_t> plain = encoded(v2Header(kFlagLong), goldenSession());
	for (std::size_t n = 0; n < plain.size(); n++)
		EXPECT_EQ(decodeError({ plain.begin(), plain.begin() + n }), DecodeError::Truncated) << "plain session " << n;
}

TEST(DatagramV2, HeaderErrors)
{
	for (uint8_t version : { 0, 3, 15 }) {
		std::vector<uint8_t> d = kGoldenShortKeyframe;
		d[1] = static_cast<uint8_t>((version << 4) | 3);
		EXPECT_EQ(decodeError(d), DecodeError::BadVersion) << int(version);
		d = kGoldenLongSession;
		d[1] = static_cast<uint8_t>((version << 4) | 1);
		EXPECT_EQ(decodeError(d), DecodeError::BadVersion) << int(version);
	}
	/* Type 8 is v2's SHAPE_MODEL (11.10); a v1 type 8 is test_shape_model_wire.cpp's. */
	for (uint8_t type : { 0, 9, 15 }) {
		std::vector<uint8_t> d = kGoldenShortKeyframe;
		d[1] = static_cast<uint8_t>(0x20 | type);
		EXPECT_EQ(decodeError(d), DecodeError::UnknownType) << int(type);
	}
	/* v2: encrypted (bit 0) is refused until v2 sealing is specified; bits 4-7 are reserved; bit 3 is KEYFRAME's (11.17). */
	for (uint8_t bit : { 0x01, 0x08, 0x10, 0x20, 0x40, 0x80 }) {
		std::vector<uint8_t> d = kGoldenShortKeyframe;
		d[2] |= bit;
		if (bit != kFlagTree) {
			EXPECT_EQ(decodeError(d), DecodeError::BadFlags) << int(bit);
		} else {
			/* The same bits read as tree-predicted records: another message (11.17). */
			auto tree = decodeDatagram(d);
			ASSERT_TRUE(tree.ok());
			EXPECT_NE(std::get<KeyframeMessage>(tree->message), goldenKeyframe());
		}
		d = kGoldenLongSession;
		d[2] |= bit;
		EXPECT_EQ(decodeError(sealed(withoutTrailer(d))), DecodeError::BadFlags) << int(bit);
		EXPECT_EQ(encodeDatagram(v2Header(bit), Bye{}).error(), EncodeError::BadValue) << int(bit);
	}
	/* v1 knows none of v2's flags. */
	for (uint8_t flags : { kFlagCrc, kFlagLong, uint8_t{ kFlagCrc | kFlagLong } }) {
		auto v1 = encodeDatagram(DatagramHeader{ 0, kSession, kSequence }, Bye{});
		ASSERT_TRUE(v1.ok());
		std::vector<uint8_t> d = withoutTrailer(*v1);
		d[2] = flags;
		EXPECT_EQ(decodeError(sealed(d)), DecodeError::BadFlags) << int(flags);
		EXPECT_EQ(encodeDatagram(DatagramHeader{ flags, kSession, kSequence }, Bye{}).error(), EncodeError::BadValue);
	}
	/* Nor does any other version encode. */
	EXPECT_EQ(encodeDatagram(DatagramHeader{ 0, kSession, kSequence, 3 }, Bye{}).error(), EncodeError::BadValue);
	EXPECT_EQ(encodeDatagram(DatagramHeader{ 0, kSession, kSequence, 0 }, Bye{}).error(), EncodeError::BadValue);

	/* With the CRC flag, any corrupted byte after the version is caught by the trailer. */
	for (std::size_t i = 3; i < kGoldenLongSession.size(); i++) {
		std::vector<uint8_t> d = kGoldenLongSession;
		d[i] ^= 0x10;
		EXPECT_EQ(decodeError(d), DecodeError::BadChecksum) << i;
	}
	/* Setting the flag on a datagram without a trailer takes its last 4 bytes for one. */
	std::vector<uint8_t> d = kGoldenShortKeyframe;
	d[2] = kFlagCrc;
	EXPECT_EQ(decodeError(d), DecodeError::BadChecksum);
	/* Clearing it on one with a trailer leaves 4 bytes after the message. */
	const std::vector<uint8_t> request = encoded(v2Header(kFlagCrc), Request{ kRequestSession });
	d = request;
	d[2] = 0;
	EXPECT_EQ(decodeError(d), DecodeError::LengthMismatch);
	/* The short header with a CRC is 11 bytes at least, without one 7. */
	EXPECT_EQ(decodeError({ request.begin(), request.begin() + 10 }), DecodeError::Truncated);
	const std::vector<uint8_t> shortRequest = encoded(v2Header(0), Request{ kRequestSession });
	ASSERT_EQ(shortRequest.size(), kShortHeaderSize + kRequestBodySize);
	EXPECT_EQ(decodeError({ shortRequest.begin(), shortRequest.begin() + 6 }), DecodeError::Truncated);
	EXPECT_EQ(decodeError({ shortRequest.begin(), shortRequest.begin() + 7 }), DecodeError::Truncated);

	d = kGoldenShortKeyframe;
	d.resize(kMaxDatagramSize + 1);
	EXPECT_EQ(decodeError(d), DecodeError::TooLarge);
}

TEST(DatagramV2, TrailingBytesAreLengthMismatch)
{
	for (const Sample &s : samples()) {
		if (std::holds_alternative<KeyframeMessage>(s.message))
			continue;	/* KeyframeErrors: a range-coded body */
		for (const Form &f : kForms) {
			if (!shortFormAllowed(messageType(s.message)) && !(f.flags & kFlagLong))
				continue;
			const std::vector<uint8_t> e = encoded(v2Header(f.flags), s.message);
			std::vector<uint8_t> d = (f.flags & kFlagCrc) ? withoutTrailer(e) : e;
			d.push_back(0);
			if (f.flags & kFlagCrc)
				d = sealed(d);
			if (d.size() > kMaxDatagramSize)
				continue;	/* the full fragment in the long form with CRC: TooLarge first */
			EXPECT_EQ(decodeError(d), DecodeError::LengthMismatch) << s.name << " " << f.name;
		}
	}
}

TEST(DatagramV2, SessionMustBeLong)
{
	EXPECT_EQ(encodeDatagram(v2Header(0), goldenSession()).error(), EncodeError::BadValue);
	EXPECT_EQ(encodeDatagram(v2Header(kFlagCrc), goldenSession()).error(), EncodeError::BadValue);
	/* A short SESSION written by hand: magic, v2/SESSION, flags 0, tag, sequence, then the long one's body. */
	const std::vector<uint8_t> body(kGoldenLongSession.begin() + kHeaderSize, kGoldenLongSession.end() - kTrailerSize);
	std::vector<uint8_t> d = { kMagic, 0x21, 0x00, 0x03, 0x04, 0x00, 0x05 };
	d.insert(d.end(), body.begin(), body.end());
	EXPECT_EQ(decodeError(d), DecodeError::BadValue);
	d[2] = kFlagCrc;
	EXPECT_EQ(decodeError(sealed(d)), DecodeError::BadValue);
}

/*
 * Found in review: a spoofed 12-byte short BYE with the live tag ended a
 * session, for 16 bits of tag and 16 of sequence. BYE and HEARTBEAT (which
 * proves a path) are long-only, like SESSION; REQUEST may be short (the
 * late joiner's question).
 */
TEST(DatagramV2, ByeAndHeartbeatMustBeLong)
{
	const Heartbeat hb{ PeerRole::Sender, 0, 0, 7, 0, 1, 0, 0, 0 };
	for (const Message &m : { Message{ Bye{ 1, ByeReason::Normal } }, Message{ hb } }) {
		EXPECT_FALSE(shortFormAllowed(messageType(m)));
		EXPECT_EQ(encodeDatagram(v2Header(0), m).error(), EncodeError::BadValue);
		EXPECT_EQ(encodeDatagram(v2Header(kFlagCrc), m).error(), EncodeError::BadValue);
		/* The long form, rewritten by hand into the short one. */
		const std::vector<uint8_t> good = encoded(v2Header(kFlagLong), m);
		std::vector<uint8_t> d = { kMagic, good[1], 0x00, 0x03, 0x04, 0x00, 0x05 };
		d.insert(d.end(), good.begin() + kHeaderSize, good.end());
		EXPECT_EQ(decodeError(d), DecodeError::BadValue);
	}
	EXPECT_TRUE(shortFormAllowed(MessageType::Request));
	EXPECT_TRUE(shortFormAllowed(MessageType::Keyframe));
	EXPECT_TRUE(shortFormAllowed(MessageType::BaseTexture));
}

TEST(DatagramV2, SessionFieldBounds)
{
	/* Offsets of the v2 fields in the golden datagram: header 11 + v1 body 40. */
	constexpr std::size_t kMaxDelay = 11 + 40, kModelId = 11 + 44, kModelSize = 11 + 45, kModelFragments = 11 + 47;
	const std::vector<uint8_t> b = withoutTrailer(kGoldenLongSession);
	auto patched = [&](std::size_t offset, std::initializer_list<uint8_t> bytes) {
		std::vector<uint8_t> d = b;
		std::copy(bytes.begin(), bytes.end(), d.begin() + offset);
		return sealed(d);
	};
	EXPECT_TRUE(decodeDatagram(patched(kMaxDelay, { 0x07, 0xd0 })).ok());	/* 2000 ms */
	EXPECT_EQ(decodeError(patched(kMaxDelay, { 0x07, 0xd1 })), DecodeError::BadValue);	/* 2001 ms */
	EXPECT_EQ(decodeError(patched(kMaxDelay, { 0xff, 0xff })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kModelId, { 0 })), DecodeError::BadValue);	/* no model, but a size */
	EXPECT_EQ(decodeError(patched(kModelSize, { 0, 0 })), DecodeError::BadValue);	/* a model of 0 bytes */
	EXPECT_EQ(decodeError(patched(kModelSize, { 0x40, 0x01, 0, 15 })), DecodeError::BadValue);	/* 16385 bytes */
	EXPECT_EQ(decodeError(patched(kModelFragments, { 0, 4 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kModelFragments, { 0, 2 })), DecodeError::BadValue);
	/* The largest model: 16384 bytes in 14 fragments of 1179. */
	EXPECT_TRUE(decodeDatagram(patched(kModelSize, { 0x40, 0x00, 0, 14 })).ok());
	/* The residual bound takes any value. */
	EXPECT_TRUE(decodeDatagram(patched(kMaxDelay + 2, { 0xff, 0xff })).ok());

	/* The encoder refuses the same. */
	const DatagramHeader h = v2Header(kFlagLong);
	SessionParams s = goldenSession();
	s.maxDelayMs = kMaxDelayMs;
	EXPECT_TRUE(encodeDatagram(h, s).ok());
	s.maxDelayMs = kMaxDelayMs + 1;
	EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue);
	s = goldenSession();
	s.modelSize = kMaxModelSize + 1;
	s.modelFragments = 14;
	EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue);
	s.modelSize = kMaxModelSize;
	EXPECT_TRUE(encodeDatagram(h, s).ok());
	s.modelFragments = 13;
	EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue);
	/* modelId 0: size, fragments and CRC must all be 0. */
	for (int field = 0; field < 3; field++) {
		s = v1Session();
		if (field == 0)
			s.modelSize = 1;
		else if (field == 1)
			s.modelFragments = 1;
		else
			s.modelCrc = 1;
		EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue) << field;
	}
	s = goldenSession();
	s.modelSize = 0;
	s.modelFragments = 0;
	EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue);
	/* A v2 SESSION is longer than v1's: a v1 body under a v2 header is Truncated. */
	auto v1 = encodeDatagram(DatagramHeader{ 0, kSession, kSequence }, v1Session());
	ASSERT_TRUE(v1.ok());
	std::vector<uint8_t> d = withoutTrailer(*v1);
	d[1] = 0x21;
	d[2] = kFlagLong | kFlagCrc;
	EXPECT_EQ(decodeError(sealed(d)), DecodeError::Truncated);
	/* And a v2 body under a v1 header leaves 31 bytes over. */
	d = b;
	d[1] = 0x11;
	d[2] = 0;
	d.resize(kHeaderSize + kSessionBodySize);
	d.insert(d.end(), b.begin() + kHeaderSize + kSessionBodySize, b.end());
	EXPECT_EQ(decodeError(sealed(d)), DecodeError::LengthMismatch);
}

TEST(DatagramV2, TextureLayoutBounds)
{
	/* Offsets in the golden datagram: header 11, v1 body 40, the model's 13. */
	constexpr std::size_t kCrop = 11 + 53, kLayers = kCrop + 8, kMark = kLayers + 2;
	const std::vector<uint8_t> b = withoutTrailer(kGoldenLongSession);
	auto patched = [&](std::size_t offset, std::initializer_list<uint8_t> bytes) {
		std::vector<uint8_t> d = b;
		std::copy(bytes.begin(), bytes.end(), d.begin() + offset);
		return sealed(d);
	};
	auto d = decodeDatagram(kGoldenLongSession);
	ASSERT_TRUE(d.ok());
	EXPECT_EQ(std::get<SessionParams>(d->message), goldenSession());
	/* The whole frame, either spelled out or all 0; the crop's far edges exactly on the frame's. */
	EXPECT_TRUE(decodeDatagram(patched(kCrop, { 0, 0, 0, 0, 0x02, 0x00, 0x01, 0xe0 })).ok());
	EXPECT_TRUE(decodeDatagram(patched(kCrop, { 0, 0, 0, 0, 0, 0, 0, 0 })).ok());
	EXPECT_TRUE(decodeDatagram(patched(kCrop, { 0x01, 0xff, 0x01, 0xdf, 0, 1, 0, 1 })).ok());
	/* One pixel past the right or bottom edge, an empty side, an offset without a size. */
	EXPECT_EQ(decodeError(patched(kCrop, { 0, 0x21, 0, 0, 0x01, 0xe0, 0x01, 0xd0 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kCrop, { 0, 0, 0, 0x11, 0x01, 0xe0, 0x01, 0xd0 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kCrop, { 0, 0x10, 0, 0x08, 0, 0, 0x01, 0xd0 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kCrop, { 0, 0x10, 0, 0x08, 0x01, 0xe0, 0, 0 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kCrop, { 0, 0x10, 0, 0, 0, 0, 0, 0 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kCrop, { 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff })), DecodeError::BadValue);
	/* Layer counts: 0 and 5 are refused before any mark is read. */
	EXPECT_EQ(decodeError(patched(kLayers, { 0 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kLayers, { 5 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kLayers, { 0xff })), DecodeError::BadValue);
	/* The coarse layers' codec: 0 (the texture's) or a texture codec; none with one layer. */
	EXPECT_TRUE(decodeDatagram(patched(kLayers + 1, { 3 })).ok());
	EXPECT_TRUE(decodeDatagram(patched(kLayers + 1, { 4 })).ok());
	EXPECT_EQ(decodeError(patched(kLayers + 1, { 5 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kLayers + 1, { 0xff })), DecodeError::BadValue);
	/* The count says how many marks follow: 1 leaves the golden's mark over, 3 wants one more. */
	EXPECT_EQ(decodeError(patched(kLayers, { 1 })), DecodeError::LengthMismatch);
	EXPECT_EQ(decodeError(patched(kLayers, { 3 })), DecodeError::Truncated);
	/* A layer's end: inside the texture (10000 bytes), never 0. */
	EXPECT_TRUE(decodeDatagram(patched(kMark, { 0, 0, 0x27, 0x0f })).ok());
	EXPECT_EQ(decodeError(patched(kMark, { 0, 0, 0x27, 0x10 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kMark, { 0, 0, 0, 0 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(patched(kMark, { 0xff, 0xff, 0xff, 0xff })), DecodeError::BadValue);

	/* The encoder refuses the same, and unused marks that are not 0. */
	const DatagramHeader h = v2Header(kFlagLong);
	SessionParams s = goldenSession();
	s.textureLayers = 4;
	s.layerEnd = { 1000, 2000, 9999 };
	EXPECT_TRUE(encodeDatagram(h, s).ok());
	EXPECT_EQ(encodeDatagram(h, s)->size(), kHeaderSize + kSessionV2BodySize + 3 * kSessionLayerMarkSize);
	s.layerEnd = { 1000, 1000, 9999 };
	EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue);
	s = goldenSession();
	s.layerEnd[1] = 3000;
	EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue);
	s = goldenSession();
	s.layerCrc[2] = 1;
	EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue);
	s = goldenSession();
	s.textureLayers = 5;
	EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue);
	s = v1Session();
	s.coarseCodec = 3;
	EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue);	/* one layer */
	s = goldenSession();
	s.coarseCodec = 3;
	EXPECT_TRUE(encodeDatagram(h, s).ok());
	s = goldenSession();
	s.cropWidth = 497;
	EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue);
}

TEST(DatagramV2, V1SessionCannotCarryV2Fields)
{
	const DatagramHeader h{ 0, kSession, kSequence };
	EXPECT_TRUE(encodeDatagram(h, v1Session()).ok());
	for (int field = 0; field < 12; field++) {
		SessionParams s = v1Session();
		switch (field) {
		case 0: s.maxDelayMs = 1; break;
		case 1: s.residualBound = 1; break;
		case 2: s.modelId = 1; break;
		case 3: s.modelSize = 1; break;
		case 4: s.modelFragments = 1; break;
		case 5: s.cropX = 1; break;
		case 6: s.cropWidth = 1; s.cropHeight = 1; break;
		case 7: s.textureLayers = 2; s.layerEnd[0] = 1; break;
		case 8: s.layerEnd[0] = 1; break;
		case 9: s.layerCrc[2] = 1; break;
		case 10: s.coarseCodec = 3; break;
		default: s.modelCrc = 1; break;
		}
		EXPECT_EQ(encodeDatagram(h, s).error(), EncodeError::BadValue) << field;
	}
	/* A whole, valid v2 set of them too. */
	EXPECT_EQ(encodeDatagram(h, goldenSession()).error(), EncodeError::BadValue);
}

TEST(DatagramV2, KeyframeErrors)
{
	/* A MODEL record (kind bit 1) without a directory: refused, first record or a later one (its length is unknown). */
	auto modelFirst = handMadeKeyframe(10, [](RangeBitWriter &w) {
		w.bits(0, kRecordCountBits);
		w.bit(true);
	});
	EXPECT_EQ(decodeError(modelFirst), DecodeError::UnknownModel);
	/* The golden's records, the second one marked MODEL. */
	auto modelSecond = handMadeKeyframe(10, [](RangeBitWriter &w) {
		w.bits(1, kRecordCountBits);
		w.bit(false);		/* POINTS */
		w.bit(true);		/* PREDICTIVE */
		w.expGolomb(2);		/* reference 7 */
		w.bits(0, kRiceParamBits);
		w.signedExpGolomb(3);
		w.signedExpGolomb(-1);
		for (std::size_t i = 0; i < 2 * kSchemeDlib68Iris2Points; i++)
			w.rice(i == 1 ? 2 : i == 2 ? 1 : 0, 0);
		w.expGolomb(2);		/* frame 7 */
		w.bit(true);		/* MODEL */
	});
	EXPECT_EQ(decodeError(modelSecond), DecodeError::UnknownModel);
	/* The same stream written as POINTS and completed decodes: the kind bit alone was refused. */
	auto points = handMadeKeyframe(10, [](RangeBitWriter &w) {
		w.bits(1, kRecordCountBits);
		w.bit(false);
		w.bit(true);
		w.expGolomb(2);
		w.bits(0, kRiceParamBits);
		w.signedExpGolomb(3);
		w.signedExpGolomb(-1);
		for (std::size_t i = 0; i < 2 * kSchemeDlib68Iris2Points; i++)
			w.rice(i == 1 ? 2 : i == 2 ? 1 : 0, 0);
		w.expGolomb(2);
		w.bit(false);		/* POINTS */
		w.bit(false);		/* INTRA */
		w.bits(0, kRiceParamBits);
		w.bits(100, kAnchorBits);
		w.bits(200, kAnchorBits);
		w.rice(6, 0);
		w.rice(3, 0);
		for (std::size_t i = 4; i < 2 * kSchemeDlib68Iris2Points; i++)
			w.rice(0, 0);
	});
	EXPECT_EQ(points, kGoldenShortKeyframe);

	/*
	 * Trailing bytes. Zeros are what the decoder reads past the end anyway:
	 * input left over. Any other byte makes the range-coded body another
	 * number, and a range code has no redundancy: the end check refuses it
	 * unless it is exactly the encoder's bytes for other records (8 of the
	 * 256 values here, which change the last values of the intra record).
	 */
	std::vector<uint8_t> d = kGoldenShortKeyframe;
	d.push_back(0);
	EXPECT_EQ(decodeError(d), DecodeError::LengthMismatch);
	d.push_back(0);
	EXPECT_EQ(decodeError(d), DecodeError::LengthMismatch);
	unsigned accepted = 0;
	for (unsigned extra = 1; extra < 256; extra++) {
		d = kGoldenShortKeyframe;
		d.push_back(static_cast<uint8_t>(extra));
		auto r = decodeDatagram(d);
		if (!r)
			continue;
		accepted++;
		EXPECT_NE(r->message, Message{ goldenKeyframe() }) << extra;
		EXPECT_EQ(encoded(r->header, r->message), d) << extra;
	}
	EXPECT_EQ(accepted, 8u);
	/* With the CRC flag the trailer catches every one of them. */
	const std::vector<uint8_t> crc = encoded(v2Header(kFlagCrc), goldenKeyframe());
	for (unsigned extra = 0; extra < 256; extra++) {
		d = crc;
		d.insert(d.end() - kTrailerSize, static_cast<uint8_t>(extra));
		EXPECT_EQ(decodeError(d), DecodeError::BadChecksum) << extra;
	}

	/* No point count travels: a limit below the scheme's 70 refuses every v2 KEYFRAME. */
	DecodeLimits limits;
	limits.maxPoints = 68;
	EXPECT_EQ(decodeError(kGoldenShortKeyframe, limits), DecodeError::TooLarge);
	limits = {};
	limits.maxRecords = 1;
	EXPECT_EQ(decodeError(kGoldenShortKeyframe, limits), DecodeError::TooLarge);
	/* Newest frame 2: the older record (gap 2) would be before frame 0. */
	d = kGoldenShortKeyframe;
	d[kShortHeaderSize + 3] = 2;
	EXPECT_EQ(decodeError(d), DecodeError::BadValue);
	/* The encoder takes the scheme's point count only. */
	KeyframeMessage m = goldenKeyframe();
	m.pointCount = 2;
	for (CodedKeyframe &c : m.records)
		c.values.resize(4);
	EXPECT_TRUE(encodeDatagram(DatagramHeader{ 0, kSession, kSequence }, m).ok());
	for (const Form &f : kForms)
		EXPECT_EQ(encodeDatagram(v2Header(f.flags), m).error(), EncodeError::BadValue) << f.name;
}

/*
 * The saving per KEYFRAME datagram. v1 spends 11 + 4 bytes of header and CRC
 * and 5 of fixed body (point count, frame); v2 short without CRC 7 + 4: 9
 * bytes fewer. The records cost the same b bits in both, plus one kind bit
 * per record (R of them) in v2. v1 pads to ceil(b / 8) bytes; the range
 * coder's trimmed flush takes floor(n / 8) - 1 .. floor(n / 8) + 1 bytes for
 * n direct bits (checked below: which one depends on where the interval ends
 * and how many trailing zero bytes the flush can drop). So v1 - v2 =
 * 9 + ceil(b / 8) - bytes(b + R) lies in 7..11 for R <= 8; on real records
 * it is 9 or 10 at R = 1 and 8 or 9 at R = 3 (three kind bits cross a byte
 * boundary more often).
 */
TEST(DatagramV2, KeyframeSizeSaving)
{
	uint32_t lcg = 1;
	for (unsigned n = 0; n <= 600; n++) {
		RangeEncoder enc;
		for (unsigned i = 0; i < n; i++) {
			lcg = lcg * 1664525u + 1013904223u;
			enc.encodeDirect(lcg >> 31, 1);
		}
		const std::size_t bytes = enc.finish().size();
		EXPECT_LE(bytes, n / 8 + 1) << n;
		EXPECT_GE(bytes + 1, n / 8) << n;
	}

	const std::vector<uint8_t> v1Golden = encoded(DatagramHeader{ 0, kSession, kSequence }, goldenKeyframe());
	EXPECT_EQ(v1Golden.size(), 67u);
	EXPECT_EQ(v1Golden.size() - kGoldenShortKeyframe.size(), 9u);

	for (unsigned redundancy : { 1u, 3u }) {
		std::size_t v1Total = 0, v2Total = 0, n = 0;
		long minDiff = 1000, maxDiff = -1000;
		for (const KeyframeMessage &m : realKeyframeMessages(redundancy)) {
			const std::size_t v1 = encoded(DatagramHeader{ 0, kSession, kSequence }, m).size();
			const std::size_t v2 = encoded(v2Header(0), m).size();
			const long diff = static_cast<long>(v1) - static_cast<long>(v2);
			EXPECT_GE(diff, 7) << n;
			EXPECT_LE(diff, 11) << n;
			minDiff = std::min(minDiff, diff);
			maxDiff = std::max(maxDiff, diff);
			v1Total += v1;
			v2Total += v2;
			n++;
		}
		std::printf("talk_d3, R = %u: %zu KEYFRAME datagrams, v1 %zu bytes, v2 short %zu (%.2f vs %.2f a datagram), "
			    "v1 - v2 in [%ld, %ld]\n",
			    redundancy, n, v1Total, v2Total, double(v1Total) / n, double(v2Total) / n, minDiff, maxDiff);
		ASSERT_EQ(n, facewire::protocol::testing::kRealKeyframeCount);
		/* The measured ranges, on these fixed records. */
		EXPECT_EQ(minDiff, redundancy == 1 ? 9 : 8);
		EXPECT_EQ(maxDiff, redundancy == 1 ? 10 : 9);
		const double saving = double(v1Total - v2Total) / n;
		EXPECT_GE(saving, 8.5);
		EXPECT_LE(saving, 9.5);
	}
}

/*
 * What the CRC flag is for. A range-coded body has no redundancy: a real
 * KEYFRAME cut by its last byte is, nearly always, exactly the encoder's
 * bytes for other records (the decoder reads the missing byte as 0, and a
 * flush ending in 32 zero bits is canonical for whatever interval holds
 * it). A datagram transport keeps the length, so the short form without CRC
 * relies on it; where bytes may be cut or joined the sender sets kFlagCrc,
 * and then every cut is refused.
 */
TEST(DatagramV2, KeyframeCutsNeedTheLengthOrTheCrc)
{
	std::size_t cuts = 0, decodedCuts = 0, lastByte = 0;
	for (const KeyframeMessage &m : realKeyframeMessages(3)) {
		const std::vector<uint8_t> plain = encoded(v2Header(0), m);
		for (std::size_t n = 0; n < plain.size(); n++) {
			const std::vector<uint8_t> cut(plain.begin(), plain.begin() + n);
			auto r = decodeDatagram(cut);
			cuts++;
			if (!r)
				continue;
			/*
			 * Never the same message. Not always the encoder's bytes for
			 * the one it is, though: the cut changes the last values, and
			 * the encoder may pick another Rice k for them (any k decodes,
			 * as in v1). It does survive encode and decode (fuzz_decode).
			 */
			EXPECT_NE(r->message, Message{ m });
			auto again = decodeDatagram(encoded(r->header, r->message));
			ASSERT_TRUE(again.ok());
			EXPECT_EQ(again->message, r->message);
			decodedCuts++;
			lastByte += n + 1 == plain.size();
		}
		const std::vector<uint8_t> crc = encoded(v2Header(kFlagCrc), m);
		for (std::size_t n = 0; n < crc.size(); n++) {
			const std::vector<uint8_t> cut(crc.begin(), crc.begin() + n);
			EXPECT_EQ(decodeError(cut), n < kShortHeaderSize + kTrailerSize ? DecodeError::Truncated : DecodeError::BadChecksum);
		}
	}
	std::printf("real KEYFRAMEs, short form without CRC: %zu of %zu cuts decode (%zu of them the last byte only)\n",
		    decodedCuts, cuts, lastByte);
	EXPECT_GT(decodedCuts, 0u);
	EXPECT_LT(decodedCuts, cuts / 20);
}
