/* SPDX-License-Identifier: MIT */
/* Wire format v2's shape model (docs/protocol.md 11.5, 11.10-11.12): MODEL records, SHAPE_MODEL, NACK objects, model bits, the object. */
#include <gtest/gtest.h>

#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/datagram.h"
#include "facewire/protocol/range_bits.h"
#include "facewire/protocol/range_coder.h"
#include "facewire/protocol/shape_model_object.h"

using namespace facewire::protocol;

namespace {

constexpr uint32_t kSession = 0x01020304;
constexpr uint32_t kSequence = 5;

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

DatagramHeader v2Header(uint8_t flags)
{
	return DatagramHeader{ flags, kSession, kSequence, kVersion2 };
}

const DatagramHeader kV1Header{ 0, kSession, kSequence, kVersion };

DatagramHeader decodedHeader(const DatagramHeader &h)
{
	if (h.version != kVersion2 || (h.flags & kFlagLong))
		return h;
	return DatagramHeader{ h.flags, h.session & kShortFieldMask, h.sequence & kShortFieldMask, kVersion2 };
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

std::vector<uint8_t> encoded(const DatagramHeader &h, const Message &m, const ModelDirectory *models = nullptr)
{
	auto r = encodeDatagram(h, m, models);
	EXPECT_TRUE(r.ok()) << (r ? "" : toString(r.error()));
	return r ? *r : std::vector<uint8_t>{};
}

DecodeError decodeError(const std::vector<uint8_t> &d, const ModelDirectory *models = nullptr,
			const DecodeLimits &limits = {})
{
	auto r = decodeDatagram(d, limits, models);
	EXPECT_FALSE(r.ok());
	return r ? DecodeError{} : r.error();
}

/* Appends a CRC-32C of everything so far (a v1 trailer, or v2 with kFlagCrc). */
std::vector<uint8_t> sealed(std::vector<uint8_t> d)
{
	const uint32_t c = crc32c(d);
	for (int s = 24; s >= 0; s -= 8)
		d.push_back(static_cast<uint8_t>(c >> s));
	return d;
}

/* The bytes of a v1 datagram (long header, CRC) with a hand-made type and body. */
std::vector<uint8_t> v1Datagram(uint8_t type, const std::vector<uint8_t> &body)
{
	std::vector<uint8_t> d = { kMagic, static_cast<uint8_t>((kVersion << 4) | type), 0x00, 0x01, 0x02, 0x03,
				   0x04, 0x00, 0x00, 0x00, 0x05 };
	d.insert(d.end(), body.begin(), body.end());
	return sealed(d);
}

void expectRoundTrip(const DatagramHeader &h, const Message &m, const ModelDirectory *models = nullptr)
{
	const std::vector<uint8_t> bytes = encoded(h, m, models);
	auto d = decodeDatagram(bytes, {}, models);
	ASSERT_TRUE(d.ok()) << toString(d.error());
	EXPECT_EQ(d->header, decodedHeader(h));
	EXPECT_TRUE(d->message == m);
}

/* ---- MODEL records ---------------------------------------------------- */

/* A three-mode model's priors, not flat, so that the golden pins how priors become contexts. */
ModelRecordPriors threeModePriors()
{
	ModelRecordPriors p;
	for (std::size_t i = 0; i < p.pose.size(); i++)
		p.pose[i].zero = static_cast<uint8_t>(60 + 20 * i);
	p.coefficients.resize(3);
	p.coefficients[0].zero = 200;
	p.coefficients[1].sign = 40;
	p.coefficients[2].bucket[0] = 220;
	p.residualFlag = 230;
	p.residualCount.zero = 180;
	p.residualGap.bucket[1] = 90;
	p.residualDelta.zero = 30;
	return p;
}

ModelDirectory directoryAtTag1()
{
	ModelDirectory d;
	d.byTag[1] = threeModePriors();
	return d;
}

CodedKeyframe modelRecord(uint32_t frame, KeyframeCoding coding, uint32_t reference)
{
	CodedKeyframe c;
	c.frame = frame;
	c.coding = coding;
	c.reference = reference;
	c.modelTag = 1;
	return c;
}

/* Records 10 (predicted from 7, with two residual points) and 7 (intra), both of model tag 1. */
KeyframeMessage goldenModelKeyframe()
{
	KeyframeMessage m;
	CodedKeyframe p = modelRecord(10, KeyframeCoding::ModelPredictive, 7);
	p.model.pose = { 1, -2, 0, 5 };
	p.model.coefficients = { 0, -1, 3 };
	p.model.residual = { { 4, 2, -1 }, { 69, 0, 3 } };
	CodedKeyframe i = modelRecord(7, KeyframeCoding::ModelIntra, 0);
	i.model.pose = { 1024, 0, -300, 77 };
	i.model.coefficients = { 12, -40, 0 };
	m.records = { p, i };
	return m;
}

/* test_datagram_v2.cpp's golden PREDICTIVE record (frame 10, reference 7) before a MODEL record at frame 6. */
KeyframeMessage mixedKeyframe()
{
	KeyframeMessage m;
	CodedKeyframe p;
	p.frame = 10;
	p.coding = KeyframeCoding::Predictive;
	p.reference = 7;
	p.tx = 3;
	p.ty = -1;
	p.values.assign(2 * kSchemeDlib68Iris2Points, 0);
	p.values[1] = 1;
	p.values[2] = -1;
	CodedKeyframe q = modelRecord(6, KeyframeCoding::ModelPredictive, 2);
	q.model.pose = { 0, 0, -1, 1 };
	q.model.coefficients = { 2, 0, 0 };
	m.records = { p, q };
	return m;
}

/*
 * Frozen from the encoder (short form, no CRC, session tag 0x0304, sequence
 * 5), once handMadeModelDatagram below had rebuilt the same bytes from the
 * grammar of docs/protocol.md 11.5 with the record coder alone. 32 bytes: 7
 * header, 4 newest frame, 21 of range-coded stream (docs/protocol.md 11.9).
 */
const std::vector<uint8_t> kGoldenModelKeyframe = {
	0xfc, 0x23, 0x00, 0x03, 0x04, 0x00, 0x05,	/* v2/KEYFRAME, short, tag 0x0304, sequence 5 */
	0x00, 0x00, 0x00, 0x0a,				/* newest frame 10 */
	/* range-coded stream: two MODEL records of tag 1 */
	0x36, 0xd9, 0x7c, 0x7e, 0x4e, 0x34, 0xa1, 0x98, 0xe8, 0xe7, 0x82, 0xea, 0xf6, 0x1b, 0xb3, 0x8e,
	0x81, 0x41, 0x7b, 0x82, 0x80,
};
/* The POINTS record's bits come out as in kGoldenShortKeyframe (test_datagram_v2.cpp) up to the MODEL record. 36 bytes. */
const std::vector<uint8_t> kGoldenMixedKeyframe = {
	0xfc, 0x23, 0x00, 0x03, 0x04, 0x00, 0x05,
	0x00, 0x00, 0x00, 0x0a,
	0x2b, 0x03, 0xa6, 0x7f, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
	0x00, 0x00, 0x00, 0x00, 0x04, 0xb2, 0x07, 0x79, 0xe0,
};

/*
 * The same datagram built from the grammar by hand: the kind, tag and
 * predicted bits and ue(refGap) as direct bits, then encodeModelRecord with
 * contexts started from the tag's priors and shared by the datagram's
 * records of that tag. POINTS records are written by the caller's fill.
 */
std::vector<uint8_t> handMadeModelDatagram(const KeyframeMessage &m, const ModelDirectory &models)
{
	std::vector<uint8_t> d = { kMagic, 0x23, 0x00, 0x03, 0x04, 0x00, 0x05 };
	for (int s = 24; s >= 0; s -= 8)
		d.push_back(static_cast<uint8_t>(m.records.front().frame >> s));
	RangeEncoder enc;
	RangeBitWriter bw(enc);
	std::optional<ModelRecordContexts> contexts[kModelTags];
	bw.bits(static_cast<uint32_t>(m.records.size() - 1), kRecordCountBits);
	for (std::size_t j = 0; j < m.records.size(); j++) {
		const CodedKeyframe &c = m.records[j];
		if (j > 0)
			bw.expGolomb(m.records[j - 1].frame - c.frame - 1);
		if (!isModelCoding(c.coding)) {
			/* Only the golden's PREDICTIVE record, all k = 0 (docs/protocol.md 11.9). */
			bw.bit(false);
			bw.bit(true);
			bw.expGolomb(c.frame - c.reference - 1);
			bw.bits(0, kRiceParamBits);
			bw.signedExpGolomb(c.tx);
			bw.signedExpGolomb(c.ty);
			for (int32_t v : c.values)
				bw.rice(zigzag(v), 0);
			continue;
		}
		bw.bit(true);
		bw.bits(c.modelTag, kModelTagBits);
		bw.bit(c.coding == KeyframeCoding::ModelPredictive);
		if (c.coding == KeyframeCoding::ModelPredictive)
			bw.expGolomb(c.frame - c.reference - 1);
		if (!contexts[c.modelTag])
			contexts[c.modelTag].emplace(*models.find(c.modelTag));
		EXPECT_TRUE(encodeModelRecord(enc, *contexts[c.modelTag], c.model));
	}
	const std::vector<uint8_t> coded = enc.finish();
	d.insert(d.end(), coded.begin(), coded.end());
	return d;
}

/* ---- the object ------------------------------------------------------- */

ShapeModelObject sampleObject(uint8_t pointCount, std::size_t modes, uint8_t modeBits)
{
	ShapeModelObject o;
	o.pointCount = pointCount;
	o.modeBits = modeBits;
	const std::size_t n = 2 * std::size_t{ pointCount };
	const int unit = 1 << (16 - modeBits);
	const int top = 1 << (modeBits - 1);
	o.mean.resize(n);
	for (std::size_t i = 0; i < n; i++)
		o.mean[i] = static_cast<int16_t>(static_cast<int>(i * 977) % 65536 - 32768);
	o.modes.resize(modes);
	for (std::size_t k = 0; k < modes; k++) {
		o.modes[k].resize(n);
		for (std::size_t i = 0; i < n; i++) {
			/* The whole signed range, ends included. */
			const int v = static_cast<int>((i * 31 + k * 7) % (2 * top)) - top;
			o.modes[k][i] = static_cast<int16_t>(v * unit);
		}
	}
	o.coefficientSteps.resize(modes);
	o.sd.resize(modes);
	for (std::size_t k = 0; k < modes; k++) {
		o.coefficientSteps[k] = static_cast<uint16_t>(100 + k);
		o.sd[k] = static_cast<uint16_t>(5000 - 100 * k);
	}
	o.poseScaleStep = 256;
	o.translationStep = 1024;
	o.priors.coefficients.resize(modes);
	for (std::size_t k = 0; k < modes; k++)
		o.priors.coefficients[k].bucket[k % kPriorBuckets] = static_cast<uint8_t>(1 + k);
	o.priors.pose[2].sign = 255;
	o.priors.residualFlag = 240;
	return o;
}

std::vector<uint8_t> objectBytes(const ShapeModelObject &o)
{
	auto r = encodeShapeModelObject(o);
	EXPECT_TRUE(r.ok()) << (r ? "" : toString(r.error()));
	return r ? *r : std::vector<uint8_t>{};
}

} /* namespace */

/* ---- SHAPE_MODEL (type 8) --------------------------------------------- */

TEST(ShapeModelWire, FragmentGoldenBytes)
{
	const ShapeModelFragment f{ 1, 1, 3, { 0xde, 0xad, 0xbe, 0xef } };
	const std::vector<uint8_t> golden = {
		0xfc, 0x28, 0x00, 0x03, 0x04, 0x00, 0x05,	/* v2/SHAPE_MODEL, short, tag 0x0304, sequence 5 */
		0x01,						/* model id 1 */
		0x00, 0x01, 0x00, 0x03, 0x00, 0x04,		/* index 1 of 3, 4 bytes */
		0xde, 0xad, 0xbe, 0xef,
	};
	EXPECT_EQ(encoded(v2Header(0), f), golden) << hex(encoded(v2Header(0), f));
	auto d = decodeDatagram(golden);
	ASSERT_TRUE(d.ok()) << toString(d.error());
	EXPECT_EQ(std::get<ShapeModelFragment>(d->message), f);
	EXPECT_EQ(messageType(d->message), MessageType::ShapeModel);
	/* Long with CRC: the same body after v1's header. */
	std::vector<uint8_t> longForm = { 0xfc, 0x28, 0x06, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05 };
	longForm.insert(longForm.end(), golden.begin() + kShortHeaderSize, golden.end());
	EXPECT_EQ(encoded(v2Header(kFlagLong | kFlagCrc), f), sealed(longForm));
}

TEST(ShapeModelWire, FragmentRoundTripAndBounds)
{
	const ShapeModelFragment full{ 255, kMaxModelSize - 1, kMaxModelSize,
				       std::vector<uint8_t>(kMaxModelFragmentPayload, 0x5a) };
	for (const Form &f : kForms) {
		expectRoundTrip(v2Header(f.flags), ShapeModelFragment{ 1, 0, 1, { 7 } });
		expectRoundTrip(v2Header(f.flags), full);
	}
	/* The full fragment, long with CRC, is exactly the largest datagram. */
	EXPECT_EQ(encoded(v2Header(kFlagLong | kFlagCrc), full).size(), kMaxDatagramSize);

	const ShapeModelFragment bad[] = {
		{ 0, 0, 1, { 7 } },					/* model id 0 is "no model" */
		{ 1, 0, 0, { 7 } },					/* count 0 */
		{ 1, 3, 3, { 7 } },					/* index past the count */
		{ 1, 0, 1, {} },					/* no data */
		{ 1, 0, kMaxModelSize + 1, { 7 } },			/* more fragments than bytes in any object */
		{ 1, 0, 1, std::vector<uint8_t>(kMaxModelFragmentPayload + 1, 1) },
	};
	for (const ShapeModelFragment &f : bad)
		EXPECT_EQ(encodeDatagram(v2Header(kFlagLong), f).error(), EncodeError::BadValue) << f.index << " " << f.count;

	/* The same on decode: a hand-made short body for each field. */
	auto body = [](uint8_t id, uint16_t index, uint16_t count, uint16_t length, std::size_t data) {
		std::vector<uint8_t> d = { 0xfc, 0x28, 0x00, 0x03, 0x04, 0x00, 0x05, id,
					   static_cast<uint8_t>(index >> 8), static_cast<uint8_t>(index),
					   static_cast<uint8_t>(count >> 8), static_cast<uint8_t>(count),
					   static_cast<uint8_t>(length >> 8), static_cast<uint8_t>(length) };
		d.insert(d.end(), data, 0x11);
		return d;
	};
	EXPECT_TRUE(decodeDatagram(body(1, 0, 1, 1, 1)).ok());
	EXPECT_EQ(decodeError(body(0, 0, 1, 1, 1)), DecodeError::BadValue);
	EXPECT_EQ(decodeError(body(1, 0, 0, 1, 1)), DecodeError::BadValue);
	EXPECT_EQ(decodeError(body(1, 1, 1, 1, 1)), DecodeError::BadValue);
	EXPECT_EQ(decodeError(body(1, 0, 1, 0, 0)), DecodeError::BadValue);
	EXPECT_EQ(decodeError(body(1, 0, kMaxModelSize + 1, 1, 1)), DecodeError::BadValue);
	EXPECT_EQ(decodeError(body(1, 0, 1, kMaxModelFragmentPayload + 1, kMaxModelFragmentPayload + 1)),
		  DecodeError::TooLarge);
	EXPECT_EQ(decodeError(body(1, 0, 1, 5, 4)), DecodeError::Truncated);
	EXPECT_EQ(decodeError(body(1, 0, 1, 5, 6)), DecodeError::LengthMismatch);
	/* Every prefix of the smallest and of the full fragment, in both header forms. */
	for (const Form &f : { kForms[0], kForms[3] }) {
		const std::vector<uint8_t> d = encoded(v2Header(f.flags), ShapeModelFragment{ 1, 0, 1, { 7, 8 } });
		for (std::size_t n = 0; n < d.size(); n++) {
			const DecodeError e = decodeError({ d.begin(), d.begin() + n });
			EXPECT_TRUE(e == DecodeError::Truncated || (f.flags & kFlagCrc && e == DecodeError::BadChecksum))
				<< f.name << " prefix " << n << " " << toString(e);
		}
	}
}

TEST(ShapeModelWire, FragmentIsV2Only)
{
	EXPECT_EQ(encodeDatagram(kV1Header, ShapeModelFragment{ 1, 0, 1, { 7 } }).error(), EncodeError::BadValue);
	/* A v1 type 8 is UnknownType whatever its body (v1's types end at 7). */
	EXPECT_EQ(decodeError(v1Datagram(8, { 0x01, 0x00, 0x00, 0x00, 0x01, 0x00, 0x01, 0x07 })), DecodeError::UnknownType);
	/* v2's types end at 8. */
	std::vector<uint8_t> d = encoded(v2Header(0), ShapeModelFragment{ 1, 0, 1, { 7 } });
	d[1] = 0x29;
	EXPECT_EQ(decodeError(d), DecodeError::UnknownType);
}

/* ---- NACK v2 ---------------------------------------------------------- */

TEST(ShapeModelWire, NackObjectsGoldenBytes)
{
	const std::vector<uint8_t> head = { 0xfc, 0x25, 0x00, 0x03, 0x04, 0x00, 0x05 };	/* v2/NACK, short */
	auto with = [&](std::vector<uint8_t> body) {
		std::vector<uint8_t> d = head;
		d.insert(d.end(), body.begin(), body.end());
		return d;
	};
	struct Case {
		const char *name;
		Nack nack;
		std::vector<uint8_t> bytes;
	};
	Nack texture{ 9, { { 1, 2 }, { 7, 1 } } };
	Nack model{ 3, { { 0, 2 } }, kNackModel };
	/* Sender datagrams 0x1fff0, 0x1fff5..0x1fff7 (of base sequence ...fff0: only its low 16 bits travel). */
	Nack sequence{ 0xfff0, { { 0, 1 }, { 5, 3 } }, kNackSequence };
	const Case cases[] = {
		{ "texture", texture, with({ 0x00, 0x00, 0x09, 0x02, 0x00, 0x01, 0x00, 0x02, 0x00, 0x07, 0x00, 0x01 }) },
		{ "model", model, with({ 0x01, 0x00, 0x03, 0x01, 0x00, 0x00, 0x00, 0x02 }) },
		{ "sequence", sequence, with({ 0x02, 0xff, 0xf0, 0x02, 0x00, 0x00, 0x00, 0x01, 0x00, 0x05, 0x00, 0x03 }) },
	};
	for (const Case &c : cases) {
		EXPECT_EQ(encoded(v2Header(0), c.nack), c.bytes) << c.name << "\n" << hex(encoded(v2Header(0), c.nack));
		auto d = decodeDatagram(c.bytes);
		ASSERT_TRUE(d.ok()) << c.name << " " << toString(d.error());
		EXPECT_EQ(std::get<Nack>(d->message), c.nack) << c.name;
		for (const Form &f : kForms)
			expectRoundTrip(v2Header(f.flags), c.nack);
		for (std::size_t n = 0; n < c.bytes.size(); n++)
			EXPECT_EQ(decodeError({ c.bytes.begin(), c.bytes.begin() + n }), DecodeError::Truncated)
				<< c.name << " prefix " << n;
	}
	/* v1: no object byte, the bytes of docs/protocol.md 6c. */
	EXPECT_EQ(encoded(kV1Header, texture),
		  v1Datagram(5, { 0x00, 0x09, 0x02, 0x00, 0x01, 0x00, 0x02, 0x00, 0x07, 0x00, 0x01 }));
}

TEST(ShapeModelWire, NackObjectBounds)
{
	/* v1 carries texture NACKs only. */
	EXPECT_EQ(encodeDatagram(kV1Header, Nack{ 3, { { 0, 1 } }, kNackModel }).error(), EncodeError::BadValue);
	EXPECT_EQ(encodeDatagram(kV1Header, Nack{ 3, { { 0, 1 } }, kNackSequence }).error(), EncodeError::BadValue);
	/* Objects past sequence. */
	EXPECT_EQ(encodeDatagram(v2Header(0), Nack{ 3, { { 0, 1 } }, 3 }).error(), EncodeError::BadValue);
	std::vector<uint8_t> d = encoded(v2Header(0), Nack{ 3, { { 0, 1 } }, kNackModel });
	for (uint8_t object : { 3, 0x80, 0xff }) {
		d[kShortHeaderSize] = object;
		EXPECT_EQ(decodeError(d), DecodeError::BadValue) << int{ object };
	}
	/* Fragment objects keep v1's rules: a count, ranges within it. */
	for (uint8_t object : { kNackTexture, kNackModel }) {
		EXPECT_EQ(encodeDatagram(v2Header(0), Nack{ 0, { { 0, 1 } }, object }).error(), EncodeError::BadValue);
		EXPECT_EQ(encodeDatagram(v2Header(0), Nack{ 3, { { 2, 2 } }, object }).error(), EncodeError::BadValue);
	}
	/* Sequence: any base, ranges within 2^16 of it, increasing with a gap, each at least one long. */
	expectRoundTrip(v2Header(0), Nack{ 0, { { 0, 1 } }, kNackSequence });
	expectRoundTrip(v2Header(0), Nack{ 0xffff, { { 0, 1 }, { 65534, 2 } }, kNackSequence });
	const Nack badSequences[] = {
		{ 7, { { 65535, 2 } }, kNackSequence },
		{ 7, { { 0, 0 } }, kNackSequence },
		{ 7, { { 0, 2 }, { 2, 1 } }, kNackSequence },
		{ 7, { { 5, 1 }, { 1, 1 } }, kNackSequence },
		{ 7, {}, kNackSequence },
		{ 7, std::vector<NackRange>(kMaxNackRanges + 1), kNackSequence },
	};
	for (const Nack &n : badSequences)
		EXPECT_EQ(encodeDatagram(v2Header(0), n).error(), EncodeError::BadValue);
	/* The same on decode: a range past 2^16 and an unmerged pair. */
	d = encoded(v2Header(0), Nack{ 7, { { 65534, 2 } }, kNackSequence });
	d.back() = 3;
	EXPECT_EQ(decodeError(d), DecodeError::BadValue);
	d = encoded(v2Header(0), Nack{ 7, { { 0, 1 }, { 2, 1 } }, kNackSequence });
	d[kShortHeaderSize + 4 + 4 + 1] = 1;	/* second range's first: 1, adjacent to [0, 1) */
	EXPECT_EQ(decodeError(d), DecodeError::BadValue);
}

/* ---- HEARTBEAT and REQUEST bits --------------------------------------- */

TEST(ShapeModelWire, HeartbeatModelBitIsV2Only)
{
	Heartbeat h;
	h.role = PeerRole::Receiver;
	h.state = kStateHasSession | kStateTextureComplete | kStateHasModel;
	h.fragmentsHeld = 6;
	h.lastFrame = 100;
	h.echoSequence = 0x1234;
	h.datagrams = 512;
	h.lost = 3;
	h.challenge = 0x0102030405060708ull;
	h.response = 0x1112131415161718ull;
	const std::vector<uint8_t> golden = {
		0xfc, 0x26, 0x04, 0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x05,	/* v2/HEARTBEAT, long, no CRC */
		0x01, 0x07, 0x00, 0x06,							/* receiver, state 7, 6 held */
		0x00, 0x00, 0x00, 0x64, 0x00, 0x00, 0x12, 0x34, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x00, 0x03,
		0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
		0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x11, 0x12, 0x13, 0x14, 0x15, 0x16, 0x17, 0x18,
	};
	EXPECT_EQ(encoded(v2Header(kFlagLong), h), golden) << hex(encoded(v2Header(kFlagLong), h));
	expectRoundTrip(v2Header(kFlagLong), h);
	expectRoundTrip(v2Header(kFlagLong | kFlagCrc), h);
	/* v1: refused on encode; the same bytes under v1 are BadValue. */
	EXPECT_EQ(encodeDatagram(kV1Header, h).error(), EncodeError::BadValue);
	EXPECT_EQ(decodeError(v1Datagram(6, { golden.begin() + kHeaderSize, golden.end() })), DecodeError::BadValue);
	Heartbeat v1 = h;
	v1.state = kStateHasSession | kStateTextureComplete;
	EXPECT_EQ(encoded(kV1Header, v1), v1Datagram(6, [&] {
			  std::vector<uint8_t> b(golden.begin() + kHeaderSize, golden.end());
			  b[1] = 0x03;
			  return b;
		  }()));
	/* Bit 3 (sequence repair) is v2's too; bit 4 and up stay reserved; a sender's HEARTBEAT has no state. */
	std::vector<uint8_t> d = golden;
	d[kHeaderSize + 1] = 0x0f;
	ASSERT_TRUE(decodeDatagram(d).ok());
	EXPECT_EQ(std::get<Heartbeat>(decodeDatagram(d)->message).state, kStateKnownV2);
	EXPECT_EQ(decodeError(v1Datagram(6, { d.begin() + kHeaderSize, d.end() })), DecodeError::BadValue);
	d[kHeaderSize + 1] = 0x1f;
	EXPECT_EQ(decodeError(d), DecodeError::BadValue);
	Heartbeat s;
	s.role = PeerRole::Sender;
	s.state = kStateHasModel;
	EXPECT_EQ(encodeDatagram(v2Header(kFlagLong), s).error(), EncodeError::BadValue);
}

TEST(ShapeModelWire, RequestModelBitIsV2Only)
{
	const Request model{ kRequestModel };
	const std::vector<uint8_t> golden = { 0xfc, 0x27, 0x00, 0x03, 0x04, 0x00, 0x05, 0x08, 0x00 };
	EXPECT_EQ(encoded(v2Header(0), model), golden) << hex(encoded(v2Header(0), model));
	for (const Form &f : kForms) {
		expectRoundTrip(v2Header(f.flags), model);
		expectRoundTrip(v2Header(f.flags), Request{ kRequestKnownV2 });
	}
	for (std::size_t n = 0; n < golden.size(); n++)
		EXPECT_EQ(decodeError({ golden.begin(), golden.begin() + n }), DecodeError::Truncated) << n;
	EXPECT_EQ(encodeDatagram(kV1Header, model).error(), EncodeError::BadValue);
	EXPECT_EQ(encodeDatagram(kV1Header, Request{ kRequestSession | kRequestModel }).error(), EncodeError::BadValue);
	EXPECT_EQ(decodeError(v1Datagram(7, { 0x08, 0x00 })), DecodeError::BadValue);
	EXPECT_EQ(decodeError(v1Datagram(7, { 0x09, 0x00 })), DecodeError::BadValue);
	EXPECT_TRUE(decodeDatagram(v1Datagram(7, { 0x07, 0x00 })).ok());
	std::vector<uint8_t> d = golden;
	d[kShortHeaderSize] = 0x10;
	EXPECT_EQ(decodeError(d), DecodeError::BadValue);
}

/* ---- KEYFRAME v2 MODEL records ---------------------------------------- */

TEST(ShapeModelWire, ModelKeyframeGoldenBytes)
{
	const ModelDirectory models = directoryAtTag1();
	/* The encoder writes exactly the grammar: checked against a stream built by hand from 11.5. */
	EXPECT_EQ(encoded(v2Header(0), goldenModelKeyframe(), &models), handMadeModelDatagram(goldenModelKeyframe(), models));
	EXPECT_EQ(encoded(v2Header(0), mixedKeyframe(), &models), handMadeModelDatagram(mixedKeyframe(), models));
	/* And pinned, so the format cannot drift with the coder or the contexts. */
	EXPECT_EQ(encoded(v2Header(0), goldenModelKeyframe(), &models), kGoldenModelKeyframe)
		<< hex(encoded(v2Header(0), goldenModelKeyframe(), &models));
	EXPECT_EQ(encoded(v2Header(0), mixedKeyframe(), &models), kGoldenMixedKeyframe)
		<< hex(encoded(v2Header(0), mixedKeyframe(), &models));

	auto d = decodeDatagram(kGoldenModelKeyframe, {}, &models);
	ASSERT_TRUE(d.ok()) << toString(d.error());
	EXPECT_EQ(std::get<KeyframeMessage>(d->message), goldenModelKeyframe());
	d = decodeDatagram(kGoldenMixedKeyframe, {}, &models);
	ASSERT_TRUE(d.ok()) << toString(d.error());
	EXPECT_EQ(std::get<KeyframeMessage>(d->message), mixedKeyframe());
}

TEST(ShapeModelWire, ModelKeyframeRoundTrip)
{
	ModelDirectory models = directoryAtTag1();
	/* A second model at tag 2 with more modes and flat priors: each tag has its own contexts. */
	ModelRecordPriors flat;
	flat.coefficients.resize(kMaxRecordModes);
	models.byTag[2] = flat;
	KeyframeMessage m = goldenModelKeyframe();
	CodedKeyframe other = modelRecord(5, KeyframeCoding::ModelPredictive, 0);
	other.modelTag = 2;
	other.model.coefficients.assign(kMaxRecordModes, -7);
	other.model.coefficients[31] = static_cast<int32_t>(kIntMaxMagnitude);
	other.model.pose = { -static_cast<int32_t>(kIntMaxMagnitude), 0, 0, 1 };
	for (uint8_t i = 0; i < kSchemeDlib68Iris2Points; i++)
		other.model.residual.push_back({ i, i - 35, 35 - i });
	m.records.push_back(other);
	/* The previous record of tag 1 again, predicted from frame 0: any earlier frame may be the reference. */
	CodedKeyframe again = goldenModelKeyframe().records[0];
	again.frame = 3;
	again.reference = 0;
	m.records.push_back(again);
	for (const Form &f : kForms) {
		expectRoundTrip(v2Header(f.flags), m, &models);
		expectRoundTrip(v2Header(f.flags), mixedKeyframe(), &models);
	}
	/* POINTS-only datagrams code the same with or without a directory. */
	const KeyframeMessage points{ kSchemeDlib68Iris2Points, { mixedKeyframe().records[0] } };
	EXPECT_EQ(encoded(v2Header(0), points, &models), encoded(v2Header(0), points));
	/* Eight records, every one MODEL. */
	KeyframeMessage eight;
	for (uint32_t j = 0; j < kMaxRecords; j++) {
		CodedKeyframe c = goldenModelKeyframe().records[j % 2];
		c.frame = 100 - 3 * j;
		c.reference = c.coding == KeyframeCoding::ModelPredictive ? c.frame - 1 - j : 0;
		eight.records.push_back(c);
	}
	expectRoundTrip(v2Header(0), eight, &models);
}

TEST(ShapeModelWire, ModelKeyframeEveryPrefixRefused)
{
	const ModelDirectory models = directoryAtTag1();
	/* With the CRC every cut is caught. */
	const std::vector<uint8_t> crc = encoded(v2Header(kFlagCrc), goldenModelKeyframe(), &models);
	for (std::size_t n = 0; n < crc.size(); n++) {
		auto r = decodeDatagram({ crc.begin(), crc.begin() + n }, {}, &models);
		ASSERT_FALSE(r.ok()) << n;
		EXPECT_TRUE(r.error() == DecodeError::Truncated || r.error() == DecodeError::BadChecksum) << n;
	}
	/*
	 * Without it the datagram's length is what catches a cut (docs/protocol.md
	 * 11.7): a range-coded tail cut by a byte or two can be the exact
	 * encoding of other values. Here every cut that leaves less than the
	 * last two bytes is refused, and the four that decode (30 and 31 of 32,
	 * 34 and 35 of 36 bytes) decode to other records, never these.
	 */
	for (const std::vector<uint8_t> &d : { kGoldenModelKeyframe, kGoldenMixedKeyframe }) {
		auto whole = decodeDatagram(d, {}, &models);
		ASSERT_TRUE(whole.ok());
		for (std::size_t n = 0; n < d.size(); n++) {
			auto r = decodeDatagram({ d.begin(), d.begin() + n }, {}, &models);
			if (n + 2 < d.size())
				EXPECT_FALSE(r.ok()) << n;
			else
				EXPECT_TRUE(r.ok() && !(r->message == whole->message)) << n;
		}
	}
}

TEST(ShapeModelWire, UnknownModel)
{
	const ModelDirectory models = directoryAtTag1();
	for (const std::vector<uint8_t> &d : { kGoldenModelKeyframe, kGoldenMixedKeyframe }) {
		EXPECT_EQ(decodeError(d), DecodeError::UnknownModel);
		const ModelDirectory empty;
		EXPECT_EQ(decodeError(d, &empty), DecodeError::UnknownModel);
		/* The same priors at another tag: the record names tag 1. */
		ModelDirectory wrong;
		wrong.byTag[2] = threeModePriors();
		EXPECT_EQ(decodeError(d, &wrong), DecodeError::UnknownModel);
	}
	/* POINTS-only datagrams need no directory. */
	const KeyframeMessage points{ kSchemeDlib68Iris2Points, { mixedKeyframe().records[0] } };
	EXPECT_TRUE(decodeDatagram(encoded(v2Header(0), points)).ok());
	/* The encoder refuses what no receiver could read. */
	EXPECT_EQ(encodeDatagram(v2Header(0), goldenModelKeyframe()).error(), EncodeError::BadValue);
	ModelDirectory wrong;
	wrong.byTag[2] = threeModePriors();
	EXPECT_EQ(encodeDatagram(v2Header(0), goldenModelKeyframe(), &wrong).error(), EncodeError::BadValue);
}

TEST(ShapeModelWire, ModelRecordEncoderRefusals)
{
	const ModelDirectory models = directoryAtTag1();
	auto refused = [&](auto change, const DatagramHeader &h = v2Header(0)) {
		KeyframeMessage m = goldenModelKeyframe();
		change(m.records[0]);
		auto r = encodeDatagram(h, m, &models);
		return !r.ok() && r.error() == EncodeError::BadValue;
	};
	EXPECT_TRUE(refused([](CodedKeyframe &) {}, kV1Header));
	EXPECT_TRUE(refused([](CodedKeyframe &c) { c.values.assign(2 * kSchemeDlib68Iris2Points, 0); }));
	EXPECT_TRUE(refused([](CodedKeyframe &c) { c.tx = 1; }));
	EXPECT_TRUE(refused([](CodedKeyframe &c) { c.ty = -1; }));
	EXPECT_TRUE(refused([](CodedKeyframe &c) { c.modelTag = 5; }));
	EXPECT_TRUE(refused([](CodedKeyframe &c) { c.reference = c.frame; }));
	EXPECT_TRUE(refused([](CodedKeyframe &c) { c.model.coefficients.push_back(0); }));
	EXPECT_TRUE(refused([](CodedKeyframe &c) { c.model.coefficients.pop_back(); }));
	EXPECT_TRUE(refused([](CodedKeyframe &c) { c.model.residual.push_back({ 70, 0, 0 }); }));
	EXPECT_TRUE(refused([](CodedKeyframe &c) { c.model.residual = { { 9, 1, 1 }, { 9, 1, 1 } }; }));
	EXPECT_TRUE(refused([](CodedKeyframe &c) { c.model.pose[0] = static_cast<int32_t>(kIntMaxMagnitude) + 1; }));
	EXPECT_TRUE(refused([](CodedKeyframe &c) { c.model.coefficients[2] = -static_cast<int32_t>(kIntMaxMagnitude) - 1; }));
	/* An intra MODEL record has no reference; a POINTS record nothing of a MODEL one. */
	KeyframeMessage m = goldenModelKeyframe();
	m.records[1].reference = 3;
	EXPECT_EQ(encodeDatagram(v2Header(0), m, &models).error(), EncodeError::BadValue);
	m = mixedKeyframe();
	m.records[0].modelTag = 1;
	EXPECT_EQ(encodeDatagram(v2Header(0), m, &models).error(), EncodeError::BadValue);
	m = mixedKeyframe();
	m.records[0].model.pose[1] = 1;
	EXPECT_EQ(encodeDatagram(v2Header(0), m, &models).error(), EncodeError::BadValue);
}

TEST(ShapeModelWire, ModelRecordDecoderChecks)
{
	const ModelDirectory models = directoryAtTag1();
	auto stream = [](uint32_t newest, auto fill) {
		std::vector<uint8_t> d = { kMagic, 0x23, 0x00, 0x03, 0x04, 0x00, 0x05 };
		for (int s = 24; s >= 0; s -= 8)
			d.push_back(static_cast<uint8_t>(newest >> s));
		RangeEncoder enc;
		RangeBitWriter bw(enc);
		fill(enc, bw);
		const std::vector<uint8_t> coded = enc.finish();
		d.insert(d.end(), coded.begin(), coded.end());
		return d;
	};
	ModelRecordValues zeros;
	zeros.coefficients.assign(3, 0);
	/* A predicted MODEL record whose reference would be before frame 0. */
	auto below = stream(2, [&](RangeEncoder &enc, RangeBitWriter &bw) {
		bw.bits(0, kRecordCountBits);
		bw.bit(true);
		bw.bits(1, kModelTagBits);
		bw.bit(true);
		bw.expGolomb(2);
		ModelRecordContexts c(*models.find(1));
		EXPECT_TRUE(encodeModelRecord(enc, c, zeros));
	});
	EXPECT_EQ(decodeError(below, &models), DecodeError::BadValue);
	/* Reference frame 0 itself is fine. */
	auto atZero = stream(3, [&](RangeEncoder &enc, RangeBitWriter &bw) {
		bw.bits(0, kRecordCountBits);
		bw.bit(true);
		bw.bits(1, kModelTagBits);
		bw.bit(true);
		bw.expGolomb(2);
		ModelRecordContexts c(*models.find(1));
		EXPECT_TRUE(encodeModelRecord(enc, c, zeros));
	});
	auto ok = decodeDatagram(atZero, {}, &models);
	ASSERT_TRUE(ok.ok()) << toString(ok.error());
	EXPECT_EQ(std::get<KeyframeMessage>(ok->message).records[0].reference, 0u);
	/* A gap before a MODEL record below frame 0, as v1. */
	auto gap = stream(1, [&](RangeEncoder &enc, RangeBitWriter &bw) {
		bw.bits(1, kRecordCountBits);
		bw.bit(true);
		bw.bits(1, kModelTagBits);
		bw.bit(false);
		ModelRecordContexts c(*models.find(1));
		EXPECT_TRUE(encodeModelRecord(enc, c, zeros));
		bw.expGolomb(1);
	});
	EXPECT_EQ(decodeError(gap, &models), DecodeError::BadValue);
	/* Record count against the receiver's limit, before any record. */
	DecodeLimits limits;
	limits.maxRecords = 1;
	EXPECT_EQ(decodeError(kGoldenModelKeyframe, &models, limits), DecodeError::TooLarge);
	/* A residual count past the point count. */
	auto residual = stream(10, [&](RangeEncoder &enc, RangeBitWriter &bw) {
		bw.bits(0, kRecordCountBits);
		bw.bit(true);
		bw.bits(1, kModelTagBits);
		bw.bit(false);
		ModelRecordValues v = zeros;
		for (int i = 0; i < 71; i++)
			v.residual.push_back({ static_cast<uint8_t>(i), 0, 0 });
		ModelRecordContexts c(*models.find(1));
		EXPECT_TRUE(encodeModelRecord(enc, c, v));
	});
	EXPECT_EQ(decodeError(residual, &models), DecodeError::BadValue);
	/* A byte appended, and the stream's last byte changed. */
	std::vector<uint8_t> d = kGoldenModelKeyframe;
	d.push_back(0x00);
	EXPECT_FALSE(decodeDatagram(d, {}, &models).ok());
	/* A directory whose model claims more modes than a record may carry. */
	ModelDirectory huge;
	huge.byTag[1] = threeModePriors();
	huge.byTag[1]->coefficients.resize(kMaxRecordModes + 1);
	EXPECT_EQ(decodeError(kGoldenModelKeyframe, &huge), DecodeError::TooLarge);
}

/* ---- the object ------------------------------------------------------- */

TEST(ShapeModelObjectCodec, RoundTripAndSizes)
{
	for (uint8_t bits : { 8, 10, 13, 16 }) {
		const ShapeModelObject o = sampleObject(kSchemeDlib68Iris2Points, 3, bits);
		const std::vector<uint8_t> b = objectBytes(o);
		auto back = decodeShapeModelObject(b);
		ASSERT_TRUE(back.ok()) << toString(back.error());
		EXPECT_EQ(*back, o) << int{ bits };
	}
	expectRoundTrip(v2Header(0), ShapeModelFragment{ 1, 0, 1, objectBytes(sampleObject(1, 1, 8)) });
	/*
	 * 8 + 4P + K ceil(2P bits / 8) + 4K + 12 (7 + K) + 1 bytes; for the
	 * scheme's P = 70 and K = 16: 3429 bytes at 10 bits (3 fragments of
	 * 1179), 5109 at 16 (5 fragments).
	 */
	EXPECT_EQ(objectBytes(sampleObject(70, 16, 10)).size(), 3429u);
	EXPECT_EQ(objectBytes(sampleObject(70, 16, 16)).size(), 5109u);
	EXPECT_EQ(objectBytes(sampleObject(70, 32, 16)).size(), 8 + 280 + 32 * 280 + 128 + 12 * 39 + 1u);
	/* One point, one mode of 10 bits: 20 bits in 3 bytes, 4 zero bits of padding. */
	EXPECT_EQ(objectBytes(sampleObject(1, 1, 10)).size(), 8 + 4 + 3 + 4 + 12 * 8 + 1u);
	/* The largest header is too large. */
	EXPECT_EQ(encodeShapeModelObject(sampleObject(255, 32, 16)).error(), EncodeError::TooLarge);
}

TEST(ShapeModelObjectCodec, GoldenBytes)
{
	ShapeModelObject o;
	o.pointCount = 1;
	o.modeBits = 10;
	o.mean = { -2, 300 };
	o.modes = { { -32768, 64 } };	/* -512 and 1 in 10 bits: 10 0000 0000, 00 0000 0001 */
	o.coefficientSteps = { 100 };
	o.sd = { 7 };
	o.poseScaleStep = 256;
	o.translationStep = 1024;
	o.priors.coefficients.resize(1);
	o.priors.pose[0].zero = 1;
	o.priors.residualDelta.bucket[9] = 255;
	o.priors.residualFlag = 200;
	std::vector<uint8_t> want = {
		0x01, 0x01, 0x01, 0x0a, 0x01, 0x00, 0x04, 0x00,	/* format 1, P 1, K 1, 10 bits, steps 256, 1024 */
		0xff, 0xfe, 0x01, 0x2c,				/* mean -2, 300 */
		0x80, 0x00, 0x10,				/* 1000000000 0000000001 0000 */
		0x00, 0x64, 0x00, 0x07,				/* coefficient step 100, sd 7 */
	};
	for (int p = 0; p < 8; p++) {
		/* pose 0..3, coefficient 0, residual count, gap, delta */
		want.push_back(p == 0 ? 1 : 128);
		want.push_back(128);
		for (unsigned b = 0; b < kPriorBuckets; b++)
			want.push_back(p == 7 && b == 9 ? 255 : 128);
	}
	want.push_back(200);
	EXPECT_EQ(objectBytes(o), want) << hex(objectBytes(o));
	auto back = decodeShapeModelObject(want);
	ASSERT_TRUE(back.ok());
	EXPECT_EQ(*back, o);
}

TEST(ShapeModelObjectCodec, EveryTruncationAndExtraByte)
{
	const std::vector<uint8_t> b = objectBytes(sampleObject(kSchemeDlib68Iris2Points, 4, 10));
	for (std::size_t n = 0; n < b.size(); n++) {
		auto r = decodeShapeModelObject(std::span<const uint8_t>(b.data(), n));
		ASSERT_FALSE(r.ok()) << n;
		EXPECT_EQ(r.error(), DecodeError::Truncated) << n;
	}
	std::vector<uint8_t> over = b;
	over.push_back(0);
	EXPECT_EQ(decodeShapeModelObject(over).error(), DecodeError::LengthMismatch);
	/* Past the largest object at all: TooLarge before the header is read. */
	EXPECT_EQ(decodeShapeModelObject(std::vector<uint8_t>(kMaxModelSize + 1, 1)).error(), DecodeError::TooLarge);
	/* A header whose object would pass it: TooLarge, though the bytes are short. */
	std::vector<uint8_t> big = b;
	big[1] = 255;
	big[2] = 32;
	big[3] = 16;
	EXPECT_EQ(decodeShapeModelObject(big).error(), DecodeError::TooLarge);
}

TEST(ShapeModelObjectCodec, EncoderBadValues)
{
	const ShapeModelObject good = sampleObject(kSchemeDlib68Iris2Points, 3, 10);
	ASSERT_TRUE(encodeShapeModelObject(good).ok());
	auto bad = [&](auto change) {
		ShapeModelObject o = good;
		change(o);
		auto r = encodeShapeModelObject(o);
		return !r.ok() && r.error() == EncodeError::BadValue;
	};
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.pointCount = 0; }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.modeBits = 7; }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.modeBits = 17; }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.modes.clear(); o.coefficientSteps.clear(); o.sd.clear(); o.priors.coefficients.clear(); }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) {
		o.modes.resize(kMaxRecordModes + 1, o.modes[0]);
		o.coefficientSteps.resize(kMaxRecordModes + 1, 1);
		o.sd.resize(kMaxRecordModes + 1, 1);
		o.priors.coefficients.resize(kMaxRecordModes + 1);
	}));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.mean.pop_back(); }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.modes[1].push_back(0); }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.coefficientSteps.pop_back(); }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.sd.push_back(1); }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.priors.coefficients.pop_back(); }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.modes[2][5] = 32; }));	/* not a multiple of 64 at 10 bits */
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.coefficientSteps[1] = 0; }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.poseScaleStep = 0; }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.translationStep = 0; }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.priors.pose[3].zero = 0; }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.priors.coefficients[0].sign = 0; }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.priors.residualGap.bucket[4] = 0; }));
	EXPECT_TRUE(bad([](ShapeModelObject &o) { o.priors.residualFlag = 0; }));
	/* At 16 bits every value travels whole. */
	ShapeModelObject full = sampleObject(kSchemeDlib68Iris2Points, 3, 16);
	full.modes[0][0] = 1;
	full.modes[0][1] = -32768;
	EXPECT_TRUE(encodeShapeModelObject(full).ok());
}

TEST(ShapeModelObjectCodec, DecoderBadValues)
{
	const ShapeModelObject o = sampleObject(1, 2, 10);
	const std::vector<uint8_t> b = objectBytes(o);
	/* Offsets: header 8, mean 4, modes 2 x 3, steps 4, sd 4, priors 9 x 12, flag. */
	const std::size_t modes = 8 + 4, steps = modes + 6, sd = steps + 4, priors = sd + 4, flag = priors + 9 * 12;
	ASSERT_EQ(b.size(), flag + 1);
	auto with = [&](std::size_t at, uint8_t v) {
		std::vector<uint8_t> d = b;
		d[at] = v;
		return decodeShapeModelObject(d);
	};
	EXPECT_EQ(with(0, 0).error(), DecodeError::BadValue);		/* format 0 */
	EXPECT_EQ(with(0, 2).error(), DecodeError::BadValue);		/* format 2 */
	EXPECT_EQ(with(1, 0).error(), DecodeError::BadValue);		/* no points */
	EXPECT_EQ(with(2, 0).error(), DecodeError::BadValue);		/* no modes */
	EXPECT_EQ(with(2, 33).error(), DecodeError::BadValue);
	EXPECT_EQ(with(3, 7).error(), DecodeError::BadValue);
	EXPECT_EQ(with(3, 17).error(), DecodeError::BadValue);
	EXPECT_EQ(with(4, 0).error(), DecodeError::BadValue);		/* pose scale step 256 -> 0 */
	std::vector<uint8_t> zeroTranslation = b;
	zeroTranslation[6] = zeroTranslation[7] = 0;
	EXPECT_EQ(decodeShapeModelObject(zeroTranslation).error(), DecodeError::BadValue);
	/* The 4 padding bits after a mode's 20. */
	EXPECT_EQ(with(modes + 2, static_cast<uint8_t>(b[modes + 2] | 0x01)).error(), DecodeError::BadValue);
	EXPECT_EQ(with(modes + 5, static_cast<uint8_t>(b[modes + 5] | 0x08)).error(), DecodeError::BadValue);
	std::vector<uint8_t> zeroStep = b;
	zeroStep[steps + 2] = zeroStep[steps + 3] = 0;
	EXPECT_EQ(decodeShapeModelObject(zeroStep).error(), DecodeError::BadValue);
	/* Any sd is valid. */
	std::vector<uint8_t> zeroSd = b;
	zeroSd[sd] = zeroSd[sd + 1] = 0;
	EXPECT_TRUE(decodeShapeModelObject(zeroSd).ok());
	for (std::size_t at = priors; at < flag; at++)
		EXPECT_EQ(with(at, 0).error(), DecodeError::BadValue) << at;
	EXPECT_EQ(with(flag, 0).error(), DecodeError::BadValue);
}

TEST(ShapeModelObjectCodec, CorruptedBytesNeverCrashAndStayCanonical)
{
	const std::vector<uint8_t> b = objectBytes(sampleObject(5, 3, 11));
	unsigned decoded = 0;
	for (std::size_t at = 0; at < b.size(); at++)
		for (uint8_t flip : { 0x01, 0x80, 0xff }) {
			std::vector<uint8_t> d = b;
			d[at] ^= flip;
			auto r = decodeShapeModelObject(d);
			if (!r)
				continue;
			/* Whatever decodes is an object that encodes to exactly these bytes: one encoding per object. */
			decoded++;
			auto again = encodeShapeModelObject(*r);
			ASSERT_TRUE(again.ok()) << at;
			EXPECT_EQ(*again, d) << at;
		}
	/* Most single changes are other valid objects (a mean, a mode value): the check above ran. */
	EXPECT_GT(decoded, b.size());
}

namespace facewire::protocol {
namespace {

/* A SESSION counts the model's fragments at SHAPE_MODEL's payload (1178 at most), not at a texture's 1179. */
TEST(ShapeModelWire, SessionCountsModelFragmentsAtTheirOwnSize)
{
	SessionParams s;
	s.width = 640;
	s.height = 480;
	s.frameRateNum = 30;
	s.textureSize = 5000;
	s.fragmentSize = static_cast<uint16_t>(kMaxFragmentPayload);
	s.fragmentCount = 5;
	s.modelId = 1;
	s.modelSize = 2 * static_cast<uint16_t>(kMaxFragmentPayload); /* 2 pieces of 1179, 3 of 1178 */
	s.modelCrc = 1;
	const DatagramHeader h{ kFlagLong, 1, 1, kVersion2 };
	s.modelFragments = 2;
	EXPECT_FALSE(encodeDatagram(h, Message{ s }).ok());
	s.modelFragments = 3;
	auto bytes = encodeDatagram(h, Message{ s });
	ASSERT_TRUE(bytes.ok());
	auto d = decodeDatagram(*bytes);
	ASSERT_TRUE(d.ok());
	EXPECT_EQ(std::get<SessionParams>(d->message).modelFragments, 3);
	EXPECT_EQ(modelFragmentSize(1179), kMaxModelFragmentPayload);
	EXPECT_EQ(modelFragmentSize(600), 600);
}

} /* namespace */
} /* namespace facewire::protocol */
