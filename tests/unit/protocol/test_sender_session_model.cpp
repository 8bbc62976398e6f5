/* SPDX-License-Identifier: MIT */
/* A v2 sender session with a shape model: SESSION names it, a pass sends it, peers repair and report it. */
#include <gtest/gtest.h>

#include <chrono>

#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/datagram.h"
#include "facewire/protocol/path_token.h"
#include "facewire/protocol/sender_session.h"

using namespace std::chrono_literals;

namespace facewire::protocol {
namespace {

constexpr PeerId kPeer = 1;
constexpr uint32_t kId = 0x5e55;

SenderConfig config()
{
	SenderConfig c;
	c.sessionId = kId;
	c.initialSequence = 1000;
	c.textureRepeat = 0s;
	c.tokenKey = TokenKey{ 4, 5, 6 };
	c.fragmentSize = 500;
	return c;
}

SessionParams params()
{
	SessionParams p;
	p.width = 512;
	p.height = 512;
	p.frameRateNum = 30;
	return p;
}

std::vector<uint8_t> bytes(std::size_t n, uint8_t seed)
{
	std::vector<uint8_t> b(n);
	for (std::size_t i = 0; i < n; i++)
		b[i] = static_cast<uint8_t>(i * 13 + seed);
	return b;
}

ModelRecordPriors priors(std::size_t k)
{
	ModelRecordPriors p;
	p.coefficients.resize(k);
	return p;
}

/* A receiver's v2 datagram to the sender. */
std::vector<uint8_t> fromPeer(uint32_t sequence, const Message &m)
{
	auto d = encodeDatagram(DatagramHeader{ kFlagLong, kId, sequence, kVersion2 }, m);
	EXPECT_TRUE(d.ok());
	return d ? *d : std::vector<uint8_t>{};
}

struct Seen {
	std::vector<SessionParams> sessions;
	std::vector<ShapeModelFragment> fragments;
	std::vector<ShapeModelFragment> repairs;
	uint32_t lastSequence = 0;
};

void take(const std::vector<Outgoing> &out, Seen &seen, const ModelDirectory *dir = nullptr)
{
	for (const Outgoing &o : out) {
		auto d = decodeDatagram(o.bytes, {}, dir);
		ASSERT_TRUE(d.ok());
		if (!d->header.shortForm())
			seen.lastSequence = d->header.sequence;
		if (auto *s = std::get_if<SessionParams>(&d->message))
			seen.sessions.push_back(*s);
		if (auto *f = std::get_if<ShapeModelFragment>(&d->message))
			(o.to ? seen.repairs : seen.fragments).push_back(*f);
	}
}

/* Polls every 10 ms over [from, to). */
void run(SenderSession &s, Seen &seen, SessionTime from, SessionTime to)
{
	for (SessionTime t = from; t < to; t += 10ms)
		take(s.poll(t), seen);
}

/* Proves kPeer's address: an echo of a sequence we sent, then our token back. */
void handshake(SenderSession &s, Seen &seen, uint32_t echo, SessionTime now, uint8_t state = kStateHasSession)
{
	Heartbeat h;
	h.echoSequence = echo;
	h.challenge = 99;
	h.state = state;
	s.onDatagram(kPeer, fromPeer(1, Message{ h }), now);
	take(s.poll(now), seen);
	h.response = pathToken(config().tokenKey, kPeer, kId);
	s.onDatagram(kPeer, fromPeer(2, Message{ h }), now);
	take(s.poll(now), seen);
}

TEST(SenderSessionModel, SessionNamesTheModelAndAPassSendsItAfterTheTexture)
{
	SenderSession s(config());
	Seen seen;
	ASSERT_TRUE(s.start(params(), bytes(1200, 1), 0us).ok());
	run(s, seen, 0us, 100ms);
	const std::vector<uint8_t> object = bytes(1100, 7);
	auto n = s.setModel(1, object, priors(3), 100ms);
	ASSERT_TRUE(n.ok());
	EXPECT_EQ(*n, 3u); /* 500-byte pieces */
	run(s, seen, 100ms, 300ms);
	ASSERT_GE(seen.sessions.size(), 2u);
	const SessionParams &named = seen.sessions.back();
	EXPECT_EQ(named.modelId, 1);
	EXPECT_EQ(named.modelSize, 1100);
	EXPECT_EQ(named.modelFragments, 3);
	EXPECT_EQ(named.modelCrc, crc32c(object));
	ASSERT_EQ(seen.fragments.size(), 3u);
	std::vector<uint8_t> joined;
	for (const ShapeModelFragment &f : seen.fragments) {
		EXPECT_EQ(f.modelId, 1);
		EXPECT_EQ(f.count, 3);
		joined.insert(joined.end(), f.data.begin(), f.data.end());
	}
	EXPECT_EQ(joined, object);
	EXPECT_EQ(s.stats().modelPasses, 1u);
	/* Nobody reports: the model is taken as held modelHold after its pass. */
	EXPECT_FALSE(s.modelReady(1, 1s));
	EXPECT_TRUE(s.modelReady(1, 3s));
	EXPECT_FALSE(s.modelReady(2, 3s));
}

TEST(SenderSessionModel, RefusesWhatTheWireCannotCarry)
{
	SenderConfig v1 = config();
	v1.wireVersion = kVersion;
	SenderSession old(v1);
	ASSERT_TRUE(old.start(params(), bytes(800, 1), 0us).ok());
	EXPECT_EQ(old.setModel(1, bytes(100, 1), priors(2), 0us).error(), EncodeError::BadValue);

	SenderSession s(config());
	EXPECT_EQ(s.setModel(1, bytes(100, 1), priors(2), 0us).error(), EncodeError::BadValue); /* not started */
	ASSERT_TRUE(s.start(params(), bytes(800, 1), 0us).ok());
	EXPECT_EQ(s.setModel(0, bytes(100, 1), priors(2), 0us).error(), EncodeError::BadValue);
	EXPECT_EQ(s.setModel(1, {}, priors(2), 0us).error(), EncodeError::BadValue);
	EXPECT_EQ(s.setModel(1, bytes(kMaxModelSize + 1, 1), priors(2), 0us).error(), EncodeError::BadValue);
	EXPECT_EQ(s.setModel(1, bytes(100, 1), priors(0), 0us).error(), EncodeError::BadValue);
	ASSERT_TRUE(s.setModel(5, bytes(100, 1), priors(2), 0us).ok()); /* the first may be any id */
	EXPECT_EQ(s.setModel(7, bytes(100, 1), priors(2), 0us).error(), EncodeError::BadValue);
	EXPECT_TRUE(s.setModel(6, bytes(100, 1), priors(2), 0us).ok());
}

TEST(SenderSessionModel, APeerReportsTheModelOnlyAfterItsSession)
{
	SenderSession s(config());
	Seen seen;
	ASSERT_TRUE(s.start(params(), bytes(900, 1), 0us).ok());
	run(s, seen, 0us, 50ms);
	handshake(s, seen, seen.lastSequence, 50ms, kStateHasSession | kStateTextureComplete);
	ASSERT_EQ(s.stats().handshakes, 1u);
	const uint32_t beforeModel = seen.lastSequence;
	ASSERT_TRUE(s.setModel(1, bytes(700, 3), priors(2), 60ms).ok());
	run(s, seen, 60ms, 200ms);
	/* A handshaken peer exists: only its report makes the model ready, however long ago the pass was. */
	EXPECT_FALSE(s.modelReady(1, 10s));
	Heartbeat h;
	h.state = kStateHasSession | kStateTextureComplete | kStateHasModel;
	/* A bit sent before it saw the SESSION naming model 1 speaks of an older model. */
	h.echoSequence = beforeModel;
	s.onDatagram(kPeer, fromPeer(3, Message{ h }), 300ms);
	EXPECT_FALSE(s.modelReady(1, 300ms));
	h.echoSequence = seen.lastSequence;
	s.onDatagram(kPeer, fromPeer(4, Message{ h }), 310ms);
	EXPECT_TRUE(s.modelReady(1, 310ms));
	/* A new model: the old one stays usable (records in flight), the new one waits for its report. */
	ASSERT_TRUE(s.setModel(2, bytes(600, 4), priors(2), 400ms).ok());
	EXPECT_TRUE(s.modelReady(1, 400ms));
	EXPECT_FALSE(s.modelReady(2, 400ms));
	/* A receiver that lost it (restart) reports the bit clear: not ready. */
	run(s, seen, 400ms, 500ms);
	h.echoSequence = seen.lastSequence;
	s.onDatagram(kPeer, fromPeer(5, Message{ h }), 510ms);
	EXPECT_TRUE(s.modelReady(2, 510ms));
	h.state = kStateHasSession;
	s.onDatagram(kPeer, fromPeer(6, Message{ h }), 520ms);
	EXPECT_FALSE(s.modelReady(2, 520ms));
}

TEST(SenderSessionModel, NackAndRequestRepairTheModelForHandshakenPeersOnly)
{
	SenderSession s(config());
	Seen seen;
	ASSERT_TRUE(s.start(params(), bytes(900, 1), 0us).ok());
	run(s, seen, 0us, 50ms);
	ASSERT_TRUE(s.setModel(1, bytes(1400, 9), priors(2), 50ms).ok());
	run(s, seen, 50ms, 200ms);
	ASSERT_EQ(seen.fragments.size(), 3u);

	/* A stranger's NACK is refused. */
	Nack n{ 3, { { 1, 1 } }, kNackModel };
	s.onDatagram(kPeer, fromPeer(1, Message{ n }), 200ms);
	run(s, seen, 200ms, 300ms);
	EXPECT_TRUE(seen.repairs.empty());

	handshake(s, seen, seen.lastSequence, 300ms);
	s.onDatagram(kPeer, fromPeer(3, Message{ n }), 310ms);
	run(s, seen, 310ms, 400ms);
	ASSERT_EQ(seen.repairs.size(), 1u);
	EXPECT_EQ(seen.repairs[0].index, 1);
	EXPECT_EQ(seen.repairs[0].data, seen.fragments[1].data);
	/* A model NACK with another fragment count names another model: nothing. */
	s.onDatagram(kPeer, fromPeer(4, Message{ Nack{ 4, { { 0, 1 } }, kNackModel } }), 400ms);
	run(s, seen, 400ms, 500ms);
	EXPECT_EQ(seen.repairs.size(), 1u);
	/* REQUEST model: the whole object. */
	s.onDatagram(kPeer, fromPeer(5, Message{ Request{ kRequestModel } }), 500ms);
	run(s, seen, 500ms, 600ms);
	EXPECT_EQ(seen.repairs.size(), 4u);
	EXPECT_EQ(s.stats().modelRepairsSent, 4u);
}

TEST(SenderSessionModel, ModelKeyframesGoCodedWithTheModelsPriors)
{
	SenderSession s(config());
	Seen seen;
	ASSERT_TRUE(s.start(params(), bytes(900, 1), 0us).ok());
	run(s, seen, 0us, 50ms);
	const ModelRecordPriors pr = priors(2);
	ASSERT_TRUE(s.setModel(2, bytes(300, 2), pr, 50ms).ok());
	KeyframeRecord r;
	r.frame = 10;
	r.coords.assign(140, 100);
	r.model = KeyframeModelCodes{ 2, { 10, 0, 50, 60, 1, -1 }, { { 3, 2, -2 } } };
	ASSERT_TRUE(s.pushKeyframe(r, 60ms).ok());
	ModelDirectory dir;
	dir.byTag[2] = pr;
	bool found = false;
	for (SessionTime t = 60ms; t < 200ms; t += 10ms)
		for (const Outgoing &o : s.poll(t)) {
			if (o.type != MessageType::Keyframe)
				continue;
			EXPECT_EQ(decodeDatagram(o.bytes).error(), DecodeError::UnknownModel);
			auto d = decodeDatagram(o.bytes, {}, &dir);
			ASSERT_TRUE(d.ok());
			const auto &k = std::get<KeyframeMessage>(d->message);
			ASSERT_FALSE(k.records.empty());
			EXPECT_EQ(k.records[0].coding, KeyframeCoding::ModelIntra);
			EXPECT_EQ(k.records[0].modelTag, 2);
			EXPECT_EQ(k.records[0].model.residual.size(), 1u);
			found = true;
		}
	EXPECT_TRUE(found);
}

/*
 * Under --max-kbps the model's pass waits behind the texture's. Meanwhile
 * the sender sleeps until the rate or the pass lets it go on. Found in
 * review: nextWakeup() asked for an immediate poll until the texture's pass
 * ended, a tight loop (every poll of this event loop was "in the past").
 */
TEST(SenderSessionModel, AModelPassWaitingBehindTheTextureDoesNotSpin)
{
	SenderConfig c = config();
	c.maxKbps = 16;
	c.fragmentSize = 0;
	SenderSession s(c);
	Seen seen;
	ASSERT_TRUE(s.start(params(), bytes(6000, 1), 0us).ok());
	take(s.poll(0us), seen);
	ASSERT_TRUE(s.setModel(1, bytes(1100, 7), priors(3), 10ms).ok());
	SessionTime t = 10ms;
	unsigned polls = 0, inPast = 0;
	while (t < 8s && polls < 100000) {
		take(s.poll(t), seen);
		polls++;
		SessionTime next = s.nextWakeup();
		if (next <= t) {
			inPast++;
			next = t + 1ms;
		}
		t = next;
	}
	EXPECT_EQ(s.stats().texturePasses, 1u);
	EXPECT_EQ(s.stats().modelPasses, 1u);
	EXPECT_LT(inPast, 5u);
	EXPECT_LT(polls, 2000u);
}

} /* namespace */
} /* namespace facewire::protocol */

