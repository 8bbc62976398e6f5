/* SPDX-License-Identifier: MIT */
/* TextureFragmenter / TextureReassembler: order, duplicates, inconsistency, bounds. */
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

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
