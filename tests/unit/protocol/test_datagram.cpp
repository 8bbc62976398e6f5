/* SPDX-License-Identifier: MIT */
/* Datagram encode/decode: round trips, golden bytes, truncation and each malformed-input class. */
#include <gtest/gtest.h>

#include <vector>

#include "facewire/protocol/bit_writer.h"
#include "facewire/protocol/byte_writer.h"
#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/datagram.h"

using namespace facewire::protocol;

namespace {

const DatagramHeader kHeader{ 0, 0x01020304, 5 };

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
	s.threshold = 0x799;	/* 0.0297 of the IOD */
	s.textureCodec = TextureCodec::Jpeg;
	s.textureSize = 10000;
	s.fragmentSize = 1179;
	s.fragmentCount = 9;
	s.textureCrc = 0xcafef00d;
	s.baseFrame = 0;
	return s;
}

SessionParams goldenSessionAvif()
{
	SessionParams s = goldenSession();
	s.textureCodec = TextureCodec::Avif;
	return s;
}

/* Two points, two records: frame 10 predicted from frame 7, which is intra. */
KeyframeMessage goldenKeyframe()
{
	KeyframeMessage m;
	m.pointCount = 2;
	CodedKeyframe p;
	p.frame = 10;
	p.coding = KeyframeCoding::Predictive;
	p.reference = 7;
	p.tx = 3;
	p.ty = -1;
	p.values = { 0, 1, -1, 0 };
	CodedKeyframe i;
	i.frame = 7;
	i.coding = KeyframeCoding::Intra;
	i.values = { 100, 200, 103, 198 };
	m.records = { p, i };
	return m;
}

/*
 * Hand-checked: docs/protocol.md walks through each field. CRCs from an
 * independent bitwise CRC-32C.
 */
const std::vector<uint8_t> kGoldenSession = {
	0xfc, 0x11, 0x00, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05,	/* header */
	0x02, 0x00, 0x01, 0xe0,						/* 512 x 480 */
	0x00, 0x00, 0x00, 0x1e, 0x00, 0x00, 0x00, 0x01,			/* 30/1 fps */
	0x01, 0x46, 0x02, 0x00,						/* scheme 1, 70 points, step 512 */
	0x05, 0x01, 0x01, 0x00,						/* N 5, relative, JPEG, reserved */
	0x00, 0x00, 0x07, 0x99,						/* threshold */
	0x00, 0x00, 0x27, 0x10,						/* 10000 bytes */
	0x04, 0x9b, 0x00, 0x09,						/* 1179 per fragment, 9 of them */
	0xca, 0xfe, 0xf0, 0x0d,						/* texture CRC */
	0x00, 0x00, 0x00, 0x00,						/* base frame */
	0x82, 0xb1, 0x36, 0xcc,						/* CRC-32C */
};
/* The same SESSION with texture codec 4 (AVIF); CRC from the same independent bitwise CRC-32C. */
const std::vector<uint8_t> kGoldenSessionAvif = {
	0xfc, 0x11, 0x00, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05,	/* header */
	0x02, 0x00, 0x01, 0xe0,						/* 512 x 480 */
	0x00, 0x00, 0x00, 0x1e, 0x00, 0x00, 0x00, 0x01,			/* 30/1 fps */
	0x01, 0x46, 0x02, 0x00,						/* scheme 1, 70 points, step 512 */
	0x05, 0x01, 0x04, 0x00,						/* N 5, relative, AVIF, reserved */
	0x00, 0x00, 0x07, 0x99,						/* threshold */
	0x00, 0x00, 0x27, 0x10,						/* 10000 bytes */
	0x04, 0x9b, 0x00, 0x09,						/* 1179 per fragment, 9 of them */
	0xca, 0xfe, 0xf0, 0x0d,						/* texture CRC */
	0x00, 0x00, 0x00, 0x00,						/* base frame */
	0xab, 0x1f, 0x14, 0x59,						/* CRC-32C */
};
const std::vector<uint8_t> kGoldenFragment = {
	0xfc, 0x12, 0x00, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05,
	0x00, 0x01, 0x00, 0x03, 0x00, 0x04,	/* fragment 1 of 3, 4 bytes */
	0xde, 0xad, 0xbe, 0xef,
	0xcb, 0x70, 0xfe, 0xdd,
};
const std::vector<uint8_t> kGoldenKeyframe = {
	0xfc, 0x13, 0x00, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05,
	0x02, 0x00, 0x00, 0x00, 0x0a,	/* 2 points, newest frame 10 */
	0x36, 0x07, 0x4d, 0x18, 0x80, 0x00, 0x00, 0xc8, 0x00, 0x00, 0x0c, 0x8a, 0x60,
	0xea, 0x6e, 0x8c, 0x2b,
};
const std::vector<uint8_t> kGoldenBye = {
	0xfc, 0x14, 0x00, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05,
	0x00, 0x00, 0x00, 0x64, 0x01,	/* last frame 100, SourceEnded */
	0x8d, 0x99, 0xf3, 0xa7,
};

struct Golden {
	const char *name;
	Message message;
	const std::vector<uint8_t> *bytes;
};

std::vector<Golden> goldens()
{
	return {
		{ "session", goldenSession(), &kGoldenSession },
		{ "session avif", goldenSessionAvif(), &kGoldenSessionAvif },
		{ "fragment", TextureFragment{ 1, 3, { 0xde, 0xad, 0xbe, 0xef } }, &kGoldenFragment },
		{ "keyframe", goldenKeyframe(), &kGoldenKeyframe },
		{ "bye", Bye{ 100, ByeReason::SourceEnded }, &kGoldenBye },
	};
}

/* Replaces the trailer with a valid CRC of everything before it. */
std::vector<uint8_t> reseal(std::vector<uint8_t> withoutTrailer)
{
	const uint32_t c = crc32c(withoutTrailer);
	for (int s = 24; s >= 0; s -= 8)
		withoutTrailer.push_back(static_cast<uint8_t>(c >> s));
	return withoutTrailer;
}

std::vector<uint8_t> body(const std::vector<uint8_t> &d)
{
	return { d.begin(), d.end() - kTrailerSize };
}

DecodeError decodeError(const std::vector<uint8_t> &d, const DecodeLimits &limits = {})
{
	auto r = decodeDatagram(d, limits);
	EXPECT_FALSE(r.ok());
	return r ? DecodeError{} : r.error();
}

} /* namespace */

TEST(Datagram, GoldenBytes)
{
	for (const Golden &g : goldens()) {
		auto d = encodeDatagram(kHeader, g.message);
		ASSERT_TRUE(d.ok()) << g.name;
		EXPECT_EQ(*d, *g.bytes) << g.name;
	}
	/* The sizes drawn in docs/protocol.md. */
	EXPECT_EQ(kGoldenSession.size(), kOverhead + kSessionBodySize);
	EXPECT_EQ(kGoldenSessionAvif.size(), kOverhead + kSessionBodySize);
	EXPECT_EQ(static_cast<uint8_t>(TextureCodec::Avif), 4) << "docs/protocol.md section 3";
	EXPECT_EQ(kGoldenFragment.size(), kOverhead + kFragmentHeaderSize + 4);
	EXPECT_EQ(kGoldenBye.size(), kOverhead + kByeBodySize);
	EXPECT_EQ(kGoldenKeyframe.size(), kOverhead + kKeyframeBodyFixedSize + 13);
}

TEST(Datagram, RoundTripEveryMessage)
{
	for (const Golden &g : goldens()) {
		auto d = decodeDatagram(*g.bytes);
		ASSERT_TRUE(d.ok()) << g.name << ": " << toString(d.error());
		EXPECT_EQ(d->header, kHeader) << g.name;
		EXPECT_EQ(d->message, g.message) << g.name;
		EXPECT_EQ(messageType(d->message), messageType(g.message));
	}
	/* Larger values than the goldens: all fields at their maxima. */
	SessionParams s = goldenSession();
	s.width = s.height = 65535;
	s.frameRateNum = s.frameRateDen = UINT32_MAX;
	s.quantStep = 65535;
	s.lookahead = 255;
	s.threshold = UINT32_MAX;
	s.textureCodec = TextureCodec::Webp;
	s.textureSize = kDefaultMaxTextureSize;
	s.fragmentSize = 100;
	s.fragmentCount = static_cast<uint16_t>((s.textureSize + 99) / 100);
	s.textureCrc = UINT32_MAX;
	s.baseFrame = UINT32_MAX;
	const DatagramHeader h{ 0, UINT32_MAX, UINT32_MAX };
	auto e = encodeDatagram(h, s);
	ASSERT_TRUE(e.ok());
	auto d = decodeDatagram(*e);
	ASSERT_TRUE(d.ok()) << toString(d.error());
	EXPECT_EQ(d->header, h);
	EXPECT_EQ(std::get<SessionParams>(d->message), s);

	TextureFragment f{ 65534, 65535, std::vector<uint8_t>(kMaxFragmentPayload, 0x5a) };
	e = encodeDatagram(h, f);
	ASSERT_TRUE(e.ok());
	EXPECT_EQ(e->size(), kMaxDatagramSize);
	d = decodeDatagram(*e);
	ASSERT_TRUE(d.ok());
	EXPECT_EQ(std::get<TextureFragment>(d->message), f);
}

TEST(Datagram, EveryTruncatedPrefixRejected)
{
	for (const Golden &g : goldens()) {
		const std::vector<uint8_t> &full = *g.bytes;
		/* As received: too short for a header, or the trailer is gone. */
		for (std::size_t n = 0; n < full.size(); n++) {
			const std::vector<uint8_t> prefix(full.begin(), full.begin() + n);
			EXPECT_EQ(decodeError(prefix), n < kOverhead ? DecodeError::Truncated : DecodeError::BadChecksum)
				<< g.name << " prefix " << n;
		}
		/* With a valid CRC over the prefix, the body parser must notice. */
		const std::vector<uint8_t> b = body(full);
		for (std::size_t n = kHeaderSize; n < b.size(); n++) {
			const std::vector<uint8_t> prefix = reseal({ b.begin(), b.begin() + n });
			EXPECT_EQ(decodeError(prefix), DecodeError::Truncated) << g.name << " body prefix " << n;
		}
	}
}

TEST(Datagram, TrailingBytesAreLengthMismatch)
{
	for (const Golden &g : goldens()) {
		std::vector<uint8_t> b = body(*g.bytes);
		b.push_back(0);
		EXPECT_EQ(decodeError(reseal(b)), DecodeError::LengthMismatch) << g.name;
	}
}

TEST(Datagram, HeaderErrors)
{
	std::vector<uint8_t> d = kGoldenBye;
	d[0] = 0xfd;
	EXPECT_EQ(decodeError(d), DecodeError::BadMagic);

	for (uint8_t version : { 0, 3, 15 }) {
		d = kGoldenBye;
		d[1] = static_cast<uint8_t>((version << 4) | 4);
		EXPECT_EQ(decodeError(d), DecodeError::BadVersion) << int(version);
	}
	/* 5..7 are NACK, HEARTBEAT and REQUEST (test_return_messages.cpp). */
	for (uint8_t type : { 0, 8, 15 }) {
		d = kGoldenBye;
		d[1] = static_cast<uint8_t>(0x10 | type);
		EXPECT_EQ(decodeError(d), DecodeError::UnknownType) << int(type);
	}
	for (uint8_t flags : { kFlagEncrypted, uint8_t{ 0x80 }, uint8_t{ 0x02 } }) {
		d = kGoldenBye;
		d[2] = flags;
		EXPECT_EQ(decodeError(reseal(body(d))), DecodeError::BadFlags) << int(flags);
	}
	/* Any single corrupted byte after the header's identity fields is caught. */
	for (std::size_t i = 3; i < kGoldenKeyframe.size(); i++) {
		d = kGoldenKeyframe;
		d[i] ^= 0x10;
		EXPECT_EQ(decodeError(d), DecodeError::BadChecksum) << i;
	}
	d = kGoldenBye;
	d.resize(kMaxDatagramSize + 1);
	EXPECT_EQ(decodeError(d), DecodeError::TooLarge);
	DecodeLimits small;
	small.maxDatagramSize = 16;
	EXPECT_EQ(decodeError(kGoldenBye, small), DecodeError::TooLarge);
}

TEST(Datagram, SessionBadValues)
{
	/* Offsets in the datagram: header 11 + body offset. */
	struct Case {
		std::size_t offset;
		uint8_t value;
	} cases[] = {
		{ 11 + 0, 0 },			/* width 0 */
		{ 11 + 7, 0 },			/* fps num 0 */
		{ 11 + 12, 2 },			/* unknown scheme */
		{ 11 + 13, 68 },		/* scheme 1 with 68 points */
		{ 11 + 16, 0 },			/* lookahead 0 */
		{ 11 + 17, 2 },			/* threshold mode */
		{ 11 + 18, 0 }, { 11 + 18, 5 },	/* codec */
		{ 11 + 19, 1 },			/* reserved */
		{ 11 + 31, 8 },			/* fragment count does not add up */
		{ 11 + 28, 0x05 },		/* fragment size 1435 > 1179 */
	};
	for (const Case &c : cases) {
		std::vector<uint8_t> b = body(kGoldenSession);
		b[c.offset] = c.value;
		if (c.offset == 11 + 0)
			b[11 + 1] = 0;
		EXPECT_EQ(decodeError(reseal(b)), DecodeError::BadValue) << c.offset;
	}
	DecodeLimits limits;
	limits.maxTextureSize = 9999;
	EXPECT_EQ(decodeError(kGoldenSession, limits), DecodeError::TooLarge);
}

TEST(Datagram, FragmentErrors)
{
	std::vector<uint8_t> b = body(kGoldenFragment);
	b[11 + 1] = 3;	/* index 3 of 3 */
	EXPECT_EQ(decodeError(reseal(b)), DecodeError::BadValue);
	b = body(kGoldenFragment);
	b[11 + 3] = 0;	/* count 0 */
	EXPECT_EQ(decodeError(reseal(b)), DecodeError::BadValue);
	b = body(kGoldenFragment);
	b[11 + 4] = 0x04;	/* length 1028 > 4 left */
	EXPECT_EQ(decodeError(reseal(b)), DecodeError::Truncated);
	b[11 + 4] = 0x05;	/* length 1284 > 1179 */
	EXPECT_EQ(decodeError(reseal(b)), DecodeError::TooLarge);
	b = body(kGoldenFragment);
	b[11 + 5] = 3;	/* length 3 with 4 bytes there */
	EXPECT_EQ(decodeError(reseal(b)), DecodeError::LengthMismatch);
	b = body(kGoldenFragment);
	b[11 + 5] = 0;	/* empty fragment */
	b.resize(11 + 6);
	EXPECT_EQ(decodeError(reseal(b)), DecodeError::BadValue);
}

TEST(Datagram, KeyframeErrors)
{
	std::vector<uint8_t> b = body(kGoldenKeyframe);
	b[11] = 0;	/* no points */
	EXPECT_EQ(decodeError(reseal(b)), DecodeError::BadValue);
	b[11] = 71;	/* more than the limit */
	EXPECT_EQ(decodeError(reseal(b)), DecodeError::TooLarge);
	DecodeLimits limits;
	limits.maxRecords = 1;
	EXPECT_EQ(decodeError(kGoldenKeyframe, limits), DecodeError::TooLarge);

	/* Newest frame 2: the older record (gap 2) would be before frame 0. */
	b = body(kGoldenKeyframe);
	b[15] = 2;
	EXPECT_EQ(decodeError(reseal(b)), DecodeError::BadValue);
	/* Non-zero padding after the last record (99 bits used, 5 of padding). */
	b = body(kGoldenKeyframe);
	b.back() |= 0x01;
	EXPECT_EQ(decodeError(reseal(b)), DecodeError::BadValue);

	/* An intra step that leaves the coordinate range, written bit by bit. */
	std::vector<uint8_t> d(kGoldenKeyframe.begin(), kGoldenKeyframe.begin() + kHeaderSize);
	ByteWriter bytes(d);
	bytes.u8(2);	/* points */
	bytes.u32(1);	/* frame */
	BitWriter w(d);
	w.bits(0, kRecordCountBits);
	w.bit(false);			/* intra */
	w.bits(0, kRiceParamBits);	/* k = 0 */
	w.bits(static_cast<uint32_t>(kCoordMax), kAnchorBits);
	w.bits(0, kAnchorBits);
	w.rice(zigzag(1), 0);		/* x1 = kCoordMax + 1 */
	w.rice(zigzag(0), 0);
	w.finish();
	EXPECT_EQ(decodeError(reseal(d)), DecodeError::BadValue);
}

TEST(Datagram, EncodeRejectsInvalid)
{
	SessionParams s = goldenSession();
	s.fragmentCount = 8;
	EXPECT_EQ(encodeDatagram(kHeader, s).error(), EncodeError::BadValue);
	EXPECT_EQ(encodeDatagram(DatagramHeader{ kFlagEncrypted, 1, 1 }, Bye{}).error(), EncodeError::BadValue);
	EXPECT_EQ(encodeDatagram(kHeader, TextureFragment{ 0, 1, {} }).error(), EncodeError::BadValue);
	EXPECT_EQ(encodeDatagram(kHeader, TextureFragment{ 0, 1, std::vector<uint8_t>(kMaxFragmentPayload + 1) })
			  .error(),
		  EncodeError::BadValue);

	KeyframeMessage m = goldenKeyframe();
	std::swap(m.records[0], m.records[1]);	/* oldest first */
	EXPECT_EQ(encodeDatagram(kHeader, m).error(), EncodeError::BadValue);
	m = goldenKeyframe();
	m.records[0].values.pop_back();
	EXPECT_EQ(encodeDatagram(kHeader, m).error(), EncodeError::BadValue);
	m = goldenKeyframe();
	m.records[0].reference = 10;
	EXPECT_EQ(encodeDatagram(kHeader, m).error(), EncodeError::BadValue);
	m = goldenKeyframe();
	m.records[1].values[0] = kCoordMax + 1;
	EXPECT_EQ(encodeDatagram(kHeader, m).error(), EncodeError::BadValue);

	/* 8 intra records of 255 points with huge steps do not fit in 1200 bytes. */
	m.pointCount = 255;
	m.records.clear();
	for (uint32_t f = 8; f > 0; f--) {
		CodedKeyframe c{ f, KeyframeCoding::Intra, 0, 0, 0, std::vector<int32_t>(510) };
		for (std::size_t i = 0; i < c.values.size(); i++)
			c.values[i] = (i & 2) ? kCoordMax : kCoordMin;
		m.records.push_back(c);
	}
	EXPECT_EQ(encodeDatagram(kHeader, m).error(), EncodeError::TooLarge);
}

TEST(Datagram, ErrorNames)
{
	EXPECT_STREQ(toString(DecodeError::Truncated), "Truncated");
	EXPECT_STREQ(toString(DecodeError::MissingReference), "MissingReference");
	EXPECT_STREQ(toString(EncodeError::BadOrder), "BadOrder");
}
