/* SPDX-License-Identifier: MIT */
/* Tree prediction of POINTS records (docs/protocol.md 11.17): the tree, the round trip, the flag, the bytes. */
#include <algorithm>
#include <cstdio>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_coding.h"
#include "facewire/protocol/keyframe_decoder.h"
#include "facewire/protocol/keyframe_encoder.h"
#include "facewire/protocol/wire_format.h"
#include "real_keyframes.h"

using namespace facewire::protocol;

namespace {

constexpr uint32_t kSession = 0x01020304;

DatagramHeader shortV2(uint32_t sequence = 5)
{
	DatagramHeader h;
	h.flags = 0;
	h.session = kSession;
	h.sequence = sequence;
	h.version = kVersion2;
	return h;
}

std::vector<KeyframeRecord> realRecords()
{
	std::vector<KeyframeRecord> out;
	for (const auto &k : facewire::protocol::testing::kRealKeyframes)
		out.push_back({ static_cast<uint32_t>(k[0]), std::vector<int32_t>(k.begin() + 1, k.end()) });
	return out;
}

KeyframeRecord randomRecord(uint32_t frame, std::mt19937 &rng, int32_t spread)
{
	std::uniform_int_distribution<int32_t> d(-spread, spread);
	KeyframeRecord r{ frame, std::vector<int32_t>(2 * kSchemeDlib68Iris2Points) };
	for (auto &c : r.coords)
		c = 2000 + d(rng);
	return r;
}

} /* namespace */

TEST(PredictionTree, IsOneTreeOverTheSeventyPointsParentsFirst)
{
	std::set<int> seen;
	int roots = 0;
	for (const uint8_t p : kPredictionOrder) {
		ASSERT_LT(p, kSchemeDlib68Iris2Points);
		EXPECT_TRUE(seen.insert(p).second) << "point " << int(p) << " twice in the order";
		const int parent = kPredictionParent[p];
		if (parent < 0) {
			roots++;
			EXPECT_EQ(p, 33u);
			EXPECT_EQ(p, kPredictionOrder.front());
		} else {
			EXPECT_TRUE(seen.count(parent)) << "point " << int(p) << " comes before its parent " << parent;
		}
	}
	EXPECT_EQ(seen.size(), std::size_t{ kSchemeDlib68Iris2Points });
	EXPECT_EQ(roots, 1);
}

TEST(PointPrediction, TreeRecordsResolveToWhatWasCoded)
{
	const auto real = realRecords();
	for (std::size_t i = 1; i < real.size(); i++) {
		const CodedKeyframe c = codePredictive(real[i], real[i - 1], PointPrediction::Tree);
		EXPECT_EQ(c.prediction, PointPrediction::Tree);
		auto r = resolveKeyframe(c, &real[i - 1]);
		ASSERT_TRUE(r.ok()) << i;
		EXPECT_EQ(*r, real[i]) << i;
		/* The chain's reading of the same values is another record: the flag matters. */
		CodedKeyframe asChain = c;
		asChain.prediction = PointPrediction::Chain;
		auto wrong = resolveKeyframe(asChain, &real[i - 1]);
		EXPECT_TRUE(!wrong.ok() || *wrong != real[i]) << i;
	}
	std::mt19937 rng(7);
	for (int i = 0; i < 200; i++) {
		const KeyframeRecord a = randomRecord(1, rng, 1 << 20), b = randomRecord(2, rng, 1 << 20);
		auto r = resolveKeyframe(codePredictive(b, a, PointPrediction::Tree), &a);
		ASSERT_TRUE(r.ok());
		EXPECT_EQ(*r, b);
	}
	/* Points off the coordinate range are refused wherever the tree reaches them. */
	const KeyframeRecord a = randomRecord(1, rng, 4);
	CodedKeyframe c = codePredictive(randomRecord(2, rng, 4), a, PointPrediction::Tree);
	c.values[2 * 8] = kCoordMax;
	EXPECT_EQ(resolveKeyframe(c, &a).error(), DecodeError::BadValue);
	/* Only 70 points have a tree: other counts chain, and a tree record of another count is refused. */
	KeyframeRecord small{ 3, { 1, 2, 3, 4 } }, smallRef{ 2, { 0, 0, 0, 0 } };
	EXPECT_EQ(codePredictive(small, smallRef, PointPrediction::Tree).prediction, PointPrediction::Chain);
	CodedKeyframe forced = codePredictive(small, smallRef);
	forced.prediction = PointPrediction::Tree;
	EXPECT_EQ(resolveKeyframe(forced, &smallRef).error(), DecodeError::BadValue);
}

TEST(PointPrediction, TheFlagCarriesTheTreeAndNothingElse)
{
	const auto real = realRecords();
	KeyframeEncoder tree({ kSchemeDlib68Iris2Points, 32, 3, PointPrediction::Tree });
	KeyframeDecoder decoder;
	std::size_t flagged = 0;
	for (const auto &r : real) {
		auto m = tree.encode(r);
		ASSERT_TRUE(m.ok());
		const bool predictive = std::any_of(m->records.begin(), m->records.end(),
						    [](const CodedKeyframe &c) { return c.coding == KeyframeCoding::Predictive; });
		auto bytes = encodeDatagram(shortV2(), *m);
		ASSERT_TRUE(bytes.ok());
		EXPECT_EQ(((*bytes)[2] & kFlagTree) != 0, predictive);
		flagged += predictive;
		auto d = decodeDatagram(*bytes);
		ASSERT_TRUE(d.ok());
		EXPECT_EQ(d->header.flags, 0u);
		EXPECT_EQ(std::get<KeyframeMessage>(d->message), *m);
		auto got = decoder.decode(std::get<KeyframeMessage>(d->message));
		ASSERT_TRUE(got.ok());
		EXPECT_EQ(got->back(), r);
	}
	/* All but the first: the second intra record (the 33rd) goes beside two predictive ones. */
	EXPECT_EQ(flagged, real.size() - 1);

	KeyframeMessage m{ kSchemeDlib68Iris2Points,
			   { codePredictive(real[2], real[1], PointPrediction::Tree), codePredictive(real[1], real[0]) } };
	/* One prediction a datagram. */
	EXPECT_EQ(encodeDatagram(shortV2(), m).error(), EncodeError::BadValue);
	m.records[1].prediction = PointPrediction::Tree;
	ASSERT_TRUE(encodeDatagram(shortV2(), m).ok());
	/* The flag is the records' to set, and v1 has no tree. */
	DatagramHeader withFlag = shortV2();
	withFlag.flags = kFlagTree;
	EXPECT_EQ(encodeDatagram(withFlag, m).error(), EncodeError::BadValue);
	EXPECT_EQ(encodeDatagram(DatagramHeader{ 0, kSession, 5 }, m).error(), EncodeError::BadValue);
	/* An intra record never says tree. */
	KeyframeMessage intra{ kSchemeDlib68Iris2Points, { codeIntra(real[0]) } };
	intra.records[0].prediction = PointPrediction::Tree;
	EXPECT_EQ(encodeDatagram(shortV2(), intra).error(), EncodeError::BadValue);

	/* On the wire: the flag on a datagram with no PREDICTIVE record, or on another type, is BadFlags. */
	intra.records[0].prediction = PointPrediction::Chain;
	auto bytes = encodeDatagram(shortV2(), intra);
	ASSERT_TRUE(bytes.ok());
	(*bytes)[2] |= kFlagTree;
	EXPECT_EQ(decodeDatagram(*bytes).error(), DecodeError::BadFlags);
	DatagramHeader longForm = shortV2();
	longForm.flags = kFlagLong;
	auto bye = encodeDatagram(longForm, Bye{ 10, ByeReason::Normal });
	ASSERT_TRUE(bye.ok());
	(*bye)[2] |= kFlagTree;
	EXPECT_EQ(decodeDatagram(*bye).error(), DecodeError::BadFlags);
}

TEST(PointPrediction, TreeDatagramsAreSmallerOnRealKeyframes)
{
	/* Every record predicted from the one before, one a datagram, as a clean link sends them. */
	const auto real = realRecords();
	std::size_t chain = 0, tree = 0;
	for (std::size_t i = 1; i < real.size(); i++) {
		for (const PointPrediction p : { PointPrediction::Chain, PointPrediction::Tree }) {
			auto bytes = encodeDatagram(shortV2(), KeyframeMessage{ kSchemeDlib68Iris2Points,
										{ codePredictive(real[i], real[i - 1], p) } });
			ASSERT_TRUE(bytes.ok());
			(p == PointPrediction::Tree ? tree : chain) += bytes->size();
		}
	}
	std::printf("talk_d3 at 1 px, %zu predictive datagrams: chain %zu bytes, tree %zu (%.1f%%)\n", real.size() - 1,
		    chain, tree, 100.0 * (double(tree) / double(chain) - 1));
	/*
	 * Measured -6.9%, headers included. talk_d3 was among the clips the tree
	 * was fitted on; the held-out figures are in docs/protocol.md 11.17.
	 */
	EXPECT_LT(tree * 100, chain * 95);
}

TEST(PointPrediction, GoldenTreeDatagram)
{
	/* kRealKeyframes' frame 4 against frame 0: the bytes a second implementation must produce (11.17). */
	const std::vector<uint8_t> golden = {
		0xfc, 0x23, 0x08, 0x03, 0x04, 0x00, 0x05,	/* v2/KEYFRAME, flags: tree (short, no CRC), tag, sequence 5 */
		0x00, 0x00, 0x00, 0x04,				/* newest frame 4 */
		0x09, 0x04, 0x12, 0x12, 0x21, 0x19, 0x86, 0x4f, 0x1c, 0x71, 0xc3, 0x33, 0x93, 0x99, 0x18, 0x60,
		0x21, 0x1b, 0x2e, 0x55, 0x64, 0x09, 0x09, 0x8c, 0x21, 0x25, 0x42, 0x3e, 0x81, 0x19, 0x94, 0x42,
		0x37, 0x0f, 0x8c, 0x59, 0x98, 0x95, 0x26, 0x46, 0x46, 0x98, 0xa0, 0x90, 0x29, 0x5e, 0x08, 0x14,
		0xc8, 0x90, 0x42, 0x4c,
	};
	const auto real = realRecords();
	ASSERT_EQ(real[0].frame, 0u);
	ASSERT_EQ(real[1].frame, 4u);
	KeyframeMessage m{ kSchemeDlib68Iris2Points, { codePredictive(real[1], real[0], PointPrediction::Tree) } };
	auto bytes = encodeDatagram(shortV2(), m);
	ASSERT_TRUE(bytes.ok());
	EXPECT_EQ(*bytes, golden);
	auto d = decodeDatagram(golden);
	ASSERT_TRUE(d.ok());
	auto r = resolveKeyframe(std::get<KeyframeMessage>(d->message).records[0], &real[0]);
	ASSERT_TRUE(r.ok());
	EXPECT_EQ(*r, real[1]);
}
