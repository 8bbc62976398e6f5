/* SPDX-License-Identifier: MIT */
/* TextureFragmenter / TextureReassembler: order, duplicates, inconsistency, bounds. */
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <random>

#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/datagram.h"
#include "facewire/protocol/texture_fragmenter.h"
#include "facewire/protocol/texture_reassembler.h"

using namespace facewire::protocol;

namespace {

std::vector<uint8_t> randomBytes(std::size_t n, uint32_t seed)
{
	std::mt19937 rng(seed);
	std::vector<uint8_t> b(n);
	for (auto &x : b)
		x = static_cast<uint8_t>(rng());
	return b;
}

SessionParams sessionFor(const TextureFragmenter &f)
{
	SessionParams s;
	s.width = 512;
	s.height = 512;
	s.frameRateNum = 25;
	f.describe(s);
	return s;
}

} /* namespace */

TEST(Texture, FragmentsThroughDatagramsShuffledAndDuplicated)
{
	const auto bytes = randomBytes(30000, 1);
	auto f = TextureFragmenter::create(bytes, TextureCodec::Jpeg);
	ASSERT_TRUE(f.ok());
	EXPECT_EQ(f->fragmentCount(), 26);	/* ceil(30000 / 1179) */
	const SessionParams s = sessionFor(*f);

	auto datagrams = f->datagrams(DatagramHeader{ 0, 7, 100 });
	ASSERT_EQ(datagrams.size(), 26u);
	for (const auto &d : datagrams)
		EXPECT_LE(d.size(), kMaxDatagramSize);
	/* Duplicate a third of them, then shuffle. */
	for (std::size_t i = 0; i < 26; i += 3)
		datagrams.push_back(datagrams[i]);
	std::shuffle(datagrams.begin(), datagrams.end(), std::mt19937(3));

	TextureReassembler r;
	ASSERT_EQ(*r.begin(s), ReassemblyStatus::Incomplete);
	int complete = 0, duplicates = 0;
	std::vector<uint32_t> seqs;
	for (const auto &d : datagrams) {
		auto dg = decodeDatagram(d);
		ASSERT_TRUE(dg.ok());
		seqs.push_back(dg->header.sequence);
		auto st = r.add(std::get<TextureFragment>(dg->message));
		ASSERT_TRUE(st.ok()) << toString(st.error());
		complete += *st == ReassemblyStatus::Complete;
		duplicates += *st == ReassemblyStatus::Duplicate;
	}
	EXPECT_EQ(complete, 1);
	EXPECT_EQ(duplicates, 9);
	ASSERT_TRUE(r.complete());
	EXPECT_TRUE(std::equal(bytes.begin(), bytes.end(), r.bytes().begin(), r.bytes().end()));
	std::sort(seqs.begin(), seqs.end());
	EXPECT_EQ(seqs.front(), 100u);
	EXPECT_EQ(seqs.back(), 125u);
	/* The same SESSION again keeps the texture. */
	EXPECT_EQ(*r.begin(s), ReassemblyStatus::Complete);
}

TEST(Texture, InconsistentFragmentsRejected)
{
	auto f = TextureFragmenter::create(randomBytes(2500, 2), TextureCodec::Png, 1000);
	ASSERT_TRUE(f.ok());
	ASSERT_EQ(f->fragmentCount(), 3);
	TextureReassembler r;
	EXPECT_EQ(r.add(f->fragment(0)).error(), DecodeError::NoSession);
	ASSERT_TRUE(r.begin(sessionFor(*f)).ok());

	TextureFragment wrongCount = f->fragment(0);
	wrongCount.count = 4;
	EXPECT_EQ(r.add(wrongCount).error(), DecodeError::Inconsistent);
	TextureFragment wrongIndex = f->fragment(0);
	wrongIndex.index = 3;
	EXPECT_EQ(r.add(wrongIndex).error(), DecodeError::Inconsistent);
	TextureFragment shortLast = f->fragment(2);
	shortLast.data.pop_back();
	EXPECT_EQ(r.add(shortLast).error(), DecodeError::Inconsistent);
	TextureFragment longMiddle = f->fragment(1);
	longMiddle.data.push_back(0);
	EXPECT_EQ(r.add(longMiddle).error(), DecodeError::Inconsistent);

	ASSERT_EQ(*r.add(f->fragment(1)), ReassemblyStatus::Incomplete);
	TextureFragment changed = f->fragment(1);
	changed.data[10] ^= 1;
	EXPECT_EQ(r.add(changed).error(), DecodeError::Inconsistent);
	EXPECT_EQ(*r.add(f->fragment(1)), ReassemblyStatus::Duplicate);
	EXPECT_EQ(r.receivedCount(), 1);
	ASSERT_EQ(*r.add(f->fragment(2)), ReassemblyStatus::Incomplete);
	ASSERT_EQ(*r.add(f->fragment(0)), ReassemblyStatus::Complete);
}

TEST(Texture, ChecksumMismatchDropsAndRestarts)
{
	auto f = TextureFragmenter::create(randomBytes(2500, 4), TextureCodec::Webp, 1000);
	ASSERT_TRUE(f.ok());
	SessionParams s = sessionFor(*f);
	s.textureCrc ^= 1;
	TextureReassembler r;
	ASSERT_TRUE(r.begin(s).ok());
	ASSERT_TRUE(r.add(f->fragment(0)).ok());
	ASSERT_TRUE(r.add(f->fragment(1)).ok());
	EXPECT_EQ(r.add(f->fragment(2)).error(), DecodeError::BadChecksum);
	EXPECT_FALSE(r.complete());
	EXPECT_EQ(r.receivedCount(), 0);
	/* A new SESSION with the right CRC starts over and completes. */
	ASSERT_TRUE(r.begin(sessionFor(*f)).ok());
	for (uint16_t i = 0; i < 3; i++)
		ASSERT_TRUE(r.add(f->fragment(i)).ok());
	EXPECT_TRUE(r.complete());
}

TEST(Texture, Bounds)
{
	auto f = TextureFragmenter::create(randomBytes(5000, 5), TextureCodec::Jpeg);
	ASSERT_TRUE(f.ok());
	TextureReassembler small(4999);
	EXPECT_EQ(small.begin(sessionFor(*f)).error(), DecodeError::TooLarge);
	SessionParams bad = sessionFor(*f);
	bad.fragmentCount++;
	TextureReassembler r;
	EXPECT_EQ(r.begin(bad).error(), DecodeError::BadValue);

	EXPECT_EQ(TextureFragmenter::create({}, TextureCodec::Jpeg).error(), EncodeError::BadValue);
	EXPECT_EQ(TextureFragmenter::create({ 1 }, TextureCodec::Jpeg, 0).error(), EncodeError::BadValue);
	EXPECT_EQ(TextureFragmenter::create({ 1 }, TextureCodec::Jpeg, kMaxFragmentPayload + 1).error(),
		  EncodeError::BadValue);
	EXPECT_EQ(TextureFragmenter::create(std::vector<uint8_t>(65536), TextureCodec::Jpeg, 1).error(),
		  EncodeError::TooLarge);
	EXPECT_TRUE(f->fragment(5).data.empty());
}

namespace {

/* A texture of two or three layers (ends as given), each layer's CRC filled in. */
SessionParams layeredSession(const std::vector<uint8_t> &bytes, uint16_t fragmentSize, std::vector<uint32_t> ends)
{
	auto f = TextureFragmenter::create(bytes, TextureCodec::Avif, fragmentSize);
	EXPECT_TRUE(f.ok());
	SessionParams s = sessionFor(*f);
	s.textureLayers = static_cast<uint8_t>(ends.size() + 1);
	uint32_t begin = 0;
	for (std::size_t i = 0; i < ends.size(); ++i) {
		s.layerEnd[i] = ends[i];
		s.layerCrc[i] = crc32c(std::span<const uint8_t>(bytes).subspan(begin, ends[i] - begin));
		begin = ends[i];
	}
	return s;
}

TextureFragment fragmentOf(const std::vector<uint8_t> &bytes, uint16_t fragmentSize, uint16_t index)
{
	TextureFragment f;
	f.index = index;
	f.count = static_cast<uint16_t>((bytes.size() + fragmentSize - 1) / fragmentSize);
	const std::size_t begin = std::size_t{ index } * fragmentSize;
	const std::size_t end = std::min(bytes.size(), begin + fragmentSize);
	f.data.assign(bytes.begin() + static_cast<std::ptrdiff_t>(begin), bytes.begin() + static_cast<std::ptrdiff_t>(end));
	return f;
}

} /* namespace */

TEST(Texture, LayersCompleteInOrderAndAlone)
{
	/* 1000 bytes in fragments of 100; layers [0, 250), [250, 600), [600, 1000). */
	const auto bytes = randomBytes(1000, 4);
	const SessionParams s = layeredSession(bytes, 100, { 250, 600 });
	TextureReassembler r;
	ASSERT_TRUE(r.begin(s).ok());
	EXPECT_EQ(r.newestLayer(), -1);
	/* Fragments 0 and 1 are not all of layer 0 (it ends inside fragment 2). */
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 0)), ReassemblyStatus::Incomplete);
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 1)), ReassemblyStatus::Incomplete);
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 2)), ReassemblyStatus::LayerComplete);
	EXPECT_EQ(r.newestLayer(), 0);
	ASSERT_EQ(r.layerBytes(0).size(), 250u);
	EXPECT_TRUE(std::equal(r.layerBytes(0).begin(), r.layerBytes(0).end(), bytes.begin()));
	/* Layer 1 with a hole at fragment 4; the hole filled last. */
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 3)), ReassemblyStatus::Incomplete);
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 5)), ReassemblyStatus::Incomplete);
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 4)), ReassemblyStatus::LayerComplete);
	EXPECT_EQ(r.newestLayer(), 1);
	EXPECT_TRUE(std::equal(r.layerBytes(1).begin(), r.layerBytes(1).end(), bytes.begin() + 250));
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 4)), ReassemblyStatus::Duplicate);
	for (uint16_t i = 6; i < 9; ++i)
		EXPECT_EQ(*r.add(fragmentOf(bytes, 100, i)), ReassemblyStatus::Incomplete);
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 9)), ReassemblyStatus::Complete);
	EXPECT_EQ(r.newestLayer(), 2);
	EXPECT_EQ(r.layerBytes(2).size(), 400u);
}

TEST(Texture, ALaterLayerBeforeAnEarlierOneIsTheNewest)
{
	const auto bytes = randomBytes(1000, 5);
	const SessionParams s = layeredSession(bytes, 100, { 250, 600 });
	TextureReassembler r;
	ASSERT_TRUE(r.begin(s).ok());
	/* Layer 1 (fragments 2-5) first: fragment 2 is shared with layer 0, which still lacks 0 and 1. */
	for (uint16_t i = 2; i < 5; ++i)
		EXPECT_EQ(*r.add(fragmentOf(bytes, 100, i)), ReassemblyStatus::Incomplete);
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 5)), ReassemblyStatus::LayerComplete);
	EXPECT_EQ(r.newestLayer(), 1);
	/* Layer 0 completing later is checked, but it is not newer. */
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 0)), ReassemblyStatus::Incomplete);
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 1)), ReassemblyStatus::Incomplete);
	EXPECT_EQ(r.newestLayer(), 1);
}

TEST(Texture, ALayerWithAForgedFragmentIsAskedForAgain)
{
	const auto bytes = randomBytes(1000, 6);
	const SessionParams s = layeredSession(bytes, 100, { 250 });
	TextureReassembler r;
	ASSERT_TRUE(r.begin(s).ok());
	TextureFragment forged = fragmentOf(bytes, 100, 1);
	forged.data[7] ^= 0x40;
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 0)), ReassemblyStatus::Incomplete);
	EXPECT_EQ(*r.add(forged), ReassemblyStatus::Incomplete);
	/* Fragment 5 (layer 1) stays; the layer's three are dropped. */
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 5)), ReassemblyStatus::Incomplete);
	auto bad = r.add(fragmentOf(bytes, 100, 2));
	ASSERT_FALSE(bad.ok());
	EXPECT_EQ(bad.error(), DecodeError::BadChecksum);
	EXPECT_EQ(r.receivedCount(), 1);
	EXPECT_FALSE(r.has(0));
	EXPECT_FALSE(r.has(1));
	EXPECT_FALSE(r.has(2));
	EXPECT_TRUE(r.has(5));
	EXPECT_EQ(r.newestLayer(), -1);
	/* The real ones now: the layer completes, then the texture. */
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 0)), ReassemblyStatus::Incomplete);
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 1)), ReassemblyStatus::Incomplete);
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 2)), ReassemblyStatus::LayerComplete);
	for (uint16_t i = 3; i < 10; ++i) {
		if (i != 5) {
			EXPECT_TRUE(r.add(fragmentOf(bytes, 100, i)).ok());
		}
	}
	EXPECT_TRUE(r.complete());
	EXPECT_TRUE(std::equal(r.bytes().begin(), r.bytes().end(), bytes.begin()));
}

TEST(Texture, LayerMarksOutsideTheTextureAreRefused)
{
	const auto bytes = randomBytes(1000, 7);
	SessionParams s = layeredSession(bytes, 100, { 250, 600 });
	TextureReassembler r;
	for (auto ends : { std::array<uint32_t, 3>{ 250, 250, 0 }, { 0, 600, 0 }, { 250, 1000, 0 }, { 600, 250, 0 } }) {
		SessionParams bad = s;
		bad.layerEnd = ends;
		EXPECT_EQ(r.begin(bad).error(), DecodeError::BadValue);
	}
	s.textureLayers = 5;
	EXPECT_EQ(r.begin(s).error(), DecodeError::BadValue);
	s.textureLayers = 0;
	EXPECT_EQ(r.begin(s).error(), DecodeError::BadValue);
}

TEST(Texture, AFragmentThatProvesOneLayerAndFailsTheNextStillProvesTheFirst)
{
	/* Found in review: layers [0, 250), [250, 600), [600, 1000); fragment 2 holds bytes 200..299 of both. */
	const auto bytes = randomBytes(1000, 8);
	const SessionParams s = layeredSession(bytes, 100, { 250, 300 });
	TextureReassembler r;
	ASSERT_TRUE(r.begin(s).ok());
	for (uint16_t i : { 0, 1 })
		EXPECT_EQ(*r.add(fragmentOf(bytes, 100, i)), ReassemblyStatus::Incomplete);
	/* Altered in layer 1's part only (byte 270): layer 0 is right, layer 1 wrong. */
	TextureFragment forged = fragmentOf(bytes, 100, 2);
	forged.data[70] ^= 0x01;
	auto v = r.add(forged);
	ASSERT_FALSE(v.ok());
	EXPECT_EQ(v.error(), DecodeError::BadChecksum);
	EXPECT_EQ(r.newestLayer(), 0);
	EXPECT_TRUE(std::equal(r.layerBytes(0).begin(), r.layerBytes(0).end(), bytes.begin()));
	/* Fragment 2 is asked for again; the real one proves layer 1. */
	EXPECT_FALSE(r.has(2));
	EXPECT_EQ(*r.add(fragmentOf(bytes, 100, 2)), ReassemblyStatus::LayerComplete);
	EXPECT_EQ(r.newestLayer(), 1);
}

TEST(Texture, AWholeTextureMismatchKeepsTheFragmentsOfProvedLayers)
{
	/* Layer 0 is fragments 0..2 exactly; fragment 7 of the last layer is forged. */
	const auto bytes = randomBytes(1000, 9);
	const SessionParams s = layeredSession(bytes, 100, { 300 });
	TextureReassembler r;
	ASSERT_TRUE(r.begin(s).ok());
	for (uint16_t i = 0; i < 10; ++i) {
		TextureFragment f = fragmentOf(bytes, 100, i);
		if (i == 7)
			f.data[0] ^= 0x80;
		auto v = r.add(f);
		if (i < 9)
			EXPECT_TRUE(v.ok()) << i;
		else
			EXPECT_EQ(v.error(), DecodeError::BadChecksum);
	}
	EXPECT_EQ(r.newestLayer(), 0);
	for (uint16_t i = 0; i < 3; ++i)
		EXPECT_TRUE(r.has(i)) << i;
	for (uint16_t i = 3; i < 10; ++i)
		EXPECT_FALSE(r.has(i)) << i;
	for (uint16_t i = 3; i < 10; ++i)
		(void)r.add(fragmentOf(bytes, 100, i));
	EXPECT_TRUE(r.complete());
	EXPECT_TRUE(std::equal(r.bytes().begin(), r.bytes().end(), bytes.begin()));
}

TEST(Texture, AForgedFragmentThatCameFirstGivesWayToTheRealOne)
{
	/* Found in review: the first copy was kept and the real one refused, so one forgery cost a re-send of the rest. */
	const auto bytes = randomBytes(1000, 10);
	const SessionParams s = layeredSession(bytes, 100, { 300 });
	for (uint16_t target : { uint16_t{ 1 }, uint16_t{ 6 } }) {
		SCOPED_TRACE(target);
		TextureReassembler r;
		ASSERT_TRUE(r.begin(s).ok());
		TextureFragment forged = fragmentOf(bytes, 100, target);
		forged.data[3] ^= 0x10;
		ASSERT_TRUE(r.add(forged).ok());
		/* The real copy is refused as inconsistent, and kept aside. */
		auto real = r.add(fragmentOf(bytes, 100, target));
		ASSERT_FALSE(real.ok());
		EXPECT_EQ(real.error(), DecodeError::Inconsistent);
		for (uint16_t i = 0; i < 10; ++i) {
			if (i == target)
				continue;
			auto v = r.add(fragmentOf(bytes, 100, i));
			ASSERT_TRUE(v.ok()) << i << " " << toString(v.error());
		}
		/* The layer (fragment 1) or the whole texture (fragment 6) came out right, with nothing sent again. */
		EXPECT_EQ(r.newestLayer(), 1);
		EXPECT_TRUE(r.complete());
		EXPECT_TRUE(std::equal(r.bytes().begin(), r.bytes().end(), bytes.begin()));
	}
}
