/* SPDX-License-Identifier: MIT */
/* The attacks of docs/protocol.md "Threats and what stops them", datagram by datagram against the sessions. */
#include <gtest/gtest.h>

#include <map>
#include <optional>
#include <random>
#include <vector>

#include "facewire/protocol/amplification_budget.h"
#include "facewire/protocol/keyframe_coding.h"
#include "facewire/protocol/path_token.h"
#include "facewire/protocol/receiver_session.h"
#include "facewire/protocol/sender_session.h"

using namespace facewire::protocol;
using namespace std::chrono_literals;

namespace {

constexpr PeerId kSender = 2;		/* the receiver's id for the real sender's address */
constexpr PeerId kAttacker = 66;	/* ... and for the attacker's */
constexpr PeerId kReceiver = 1;		/* the sender's id for the real receiver */

SessionParams params(uint16_t w = 512, uint16_t h = 512)
{
	SessionParams p;
	p.width = w;
	p.height = h;
	p.frameRateNum = 30;
	p.frameRateDen = 1;
	/* What a forged SESSION declares; a real sender's start() fills these from its texture. */
	p.textureSize = 1000;
	p.fragmentSize = 1000;
	p.fragmentCount = 1;
	return p;
}

std::vector<uint8_t> texture(std::size_t n)
{
	std::vector<uint8_t> t(n);
	for (std::size_t i = 0; i < n; i++)
		t[i] = static_cast<uint8_t>(i * 7 + 3);
	return t;
}

KeyframeRecord record(uint32_t frame)
{
	KeyframeRecord r;
	r.frame = frame;
	for (int i = 0; i < 70; i++) {
		r.coords.push_back(300 + 3 * i + static_cast<int32_t>(frame % 5));
		r.coords.push_back(200 + (i % 11) * 5);
	}
	return r;
}

std::vector<uint8_t> datagram(uint32_t session, uint32_t sequence, const Message &m)
{
	auto d = encodeDatagram({ 0, session, sequence }, m);
	EXPECT_TRUE(d.ok());
	return d ? *d : std::vector<uint8_t>{};
}

/*
 * A real sender and receiver on a clean link (1 ms each way, stepped by 1
 * ms), with an attacker that can inject datagrams into the receiver from
 * its own address, and who gets whatever the receiver sends it.
 */
struct Bench {
	explicit Bench(ReceiverConfig rc = {}, uint32_t id = 0x5e55)
		: sender(senderConfig(id)), receiver(rc)
	{
	}

	static SenderConfig senderConfig(uint32_t id)
	{
		SenderConfig c;
		c.sessionId = id;
		c.initialSequence = 0x7fff0000u + id;
		c.textureRepeat = 0s;
		c.tokenKey = TokenKey{ 9, 9, 9 };
		return c;
	}

	void step(SessionTime now)
	{
		if (now >= nextKeyframe && sender.running()) {
			EXPECT_TRUE(sender.pushKeyframe(record(frame), now).ok());
			pushed.push_back(frame);
			frame += 3;
			nextKeyframe = now + 100ms;
		}
		if (senderOn)
			for (auto &o : sender.poll(now))
				if (!o.to || *o.to == kReceiver)
					toReceiver.push_back(std::move(o.bytes));
		for (auto &b : toReceiver)
			take(receiver.onDatagram(kSender, b, now));
		toReceiver.clear();
		ReceiverPoll p = receiver.poll(now);
		take(std::move(p.events));
		for (auto &o : p.send) {
			ASSERT_TRUE(o.to.has_value());
			if (*o.to == kSender && senderOn)
				sender.onDatagram(kReceiver, o.bytes, now);
			else
				toOthers[*o.to] += o.bytes.size();
		}
	}

	void run(SessionTime from, SessionTime to)
	{
		for (SessionTime t = from; t < to; t += 1ms)
			step(t);
	}

	void inject(PeerId from, const std::vector<uint8_t> &bytes, SessionTime now)
	{
		fromOthers[from] += bytes.size();
		take(receiver.onDatagram(from, bytes, now));
	}

	void take(std::vector<ReceiverEvent> events)
	{
		for (auto &e : events) {
			if (auto *s = std::get_if<SessionStarted>(&e))
				sessions.push_back(s->sessionId);
			else if (auto *k = std::get_if<KeyframesReceived>(&e))
				for (auto &r : k->records)
					frames.push_back(r.frame);
			else if (std::holds_alternative<SessionEnded>(e))
				byes++;
			else if (std::holds_alternative<TextureComplete>(e))
				textures++;
		}
	}

	SenderSession sender;
	ReceiverSession receiver;
	bool senderOn = true;
	std::vector<std::vector<uint8_t>> toReceiver;
	std::map<PeerId, uint64_t> toOthers, fromOthers;
	std::vector<uint32_t> sessions;
	std::vector<uint32_t> frames, pushed;
	int byes = 0, textures = 0;
	uint32_t frame = 0;
	SessionTime nextKeyframe{ 0 };
};

} /* namespace */

TEST(AmplificationBudget, ThreeTimesUntilValidated)
{
	AmplificationBudget b;
	EXPECT_FALSE(b.allows(1));
	b.onReceived(10);
	EXPECT_TRUE(b.allows(30));
	EXPECT_FALSE(b.allows(31));
	b.onSent(30);
	EXPECT_FALSE(b.allows(1));
	b.validate();
	EXPECT_TRUE(b.allows(100000));
}

TEST(PathToken, KeyedBoundToPeerAndSessionNeverZero)
{
	const TokenKey k1{ 1 }, k2{ 2 };
	EXPECT_EQ(pathToken(k1, 5, 7), pathToken(k1, 5, 7));
	EXPECT_NE(pathToken(k1, 5, 7), pathToken(k1, 6, 7));
	EXPECT_NE(pathToken(k1, 5, 7), pathToken(k1, 5, 8));
	EXPECT_NE(pathToken(k1, 5, 7), pathToken(k2, 5, 7));
	for (uint64_t p = 0; p < 1000; p++)
		EXPECT_NE(pathToken(k1, p, 1), 0u);
	EXPECT_NE(randomTokenKey(), randomTokenKey());
}

TEST(SessionThreats, ForgedSessionMidStreamTakesNothingOver)
{
	Bench b;
	ASSERT_TRUE(b.sender.start(params(), texture(5000), 0us).ok());
	b.run(0us, 2s);
	ASSERT_EQ(b.sessions, std::vector<uint32_t>{ 0x5e55 });
	ASSERT_EQ(b.textures, 1);

	/* A new id from another address, bigger picture: the attack of issue 8, item 1. */
	for (int i = 0; i < 50; i++)
		b.inject(kAttacker, datagram(0xbad, static_cast<uint32_t>(i), Message{ params(64, 64) }), 2s + i * 10ms);
	/* Its BYE, and a BYE of the live session id from the attacker's address. */
	b.inject(kAttacker, datagram(0xbad, 99, Message{ Bye{ 0, ByeReason::Normal } }), 2500ms);
	b.inject(kAttacker, datagram(0x5e55, 0x7fff0000u + 0x5e55 + 5000, Message{ Bye{ 0, ByeReason::Normal } }), 2500ms);
	const std::size_t before = b.frames.size();
	b.run(2s, 6s);
	EXPECT_EQ(b.sessions, std::vector<uint32_t>{ 0x5e55 });
	EXPECT_EQ(b.receiver.sessionId(), 0x5e55u);
	EXPECT_EQ(b.byes, 0);
	EXPECT_EQ(b.receiver.stats().takeovers, 0u);
	EXPECT_GE(b.receiver.stats().candidates, 1u);
	EXPECT_GE(b.receiver.stats().wrongAddress, 1u);
	/* Keyframes kept flowing: about 40 in 4 s. */
	EXPECT_GE(b.frames.size(), before + 35);
	/* The attacker got back at most 3x what it sent. */
	EXPECT_LE(b.toOthers[kAttacker], AmplificationBudget::kFactor * b.fromOthers[kAttacker]);
}

TEST(SessionThreats, NewcomerTakesOverOnlyOnceProvenAndTheLiveOneSilent)
{
	Bench b;
	ASSERT_TRUE(b.sender.start(params(), texture(5000), 0us).ok());
	b.run(0us, 1s);
	/* An unproven newcomer (it never answers the challenge) keeps sending while the live one dies. */
	b.senderOn = false;
	for (int i = 0; i < 400; i++) {
		const SessionTime t = 1s + i * 10ms;
		b.inject(kAttacker, datagram(0xbad, static_cast<uint32_t>(i), Message{ params() }), t);
		b.step(t);
	}
	EXPECT_EQ(b.receiver.sessionId(), 0x5e55u);
	EXPECT_EQ(b.receiver.stats().takeovers, 0u);
	EXPECT_LE(b.toOthers[kAttacker], AmplificationBudget::kFactor * b.fromOthers[kAttacker]);
	EXPECT_GT(b.toOthers[kAttacker], 0u); /* it was challenged */
}

TEST(SessionThreats, WithoutAReturnPathANewcomerWaitsForSilence)
{
	ReceiverConfig rc;
	rc.returnPath = false;
	Bench b(rc);
	ASSERT_TRUE(b.sender.start(params(), texture(3000), 0us).ok());
	b.run(0us, 1s);
	const auto forged = datagram(0xbad, 1, Message{ params(64, 64) });
	b.inject(kAttacker, forged, 1s);
	b.run(1s, 3s);
	EXPECT_EQ(b.receiver.sessionId(), 0x5e55u);
	/* Silence, then the newcomer is heard again: now it may take over (plain mode cannot tell more). */
	b.senderOn = false;
	b.run(3s, 3s + 1600ms);
	b.inject(kAttacker, datagram(0xbad, 2, Message{ params(64, 64) }), 3s + 1600ms);
	EXPECT_EQ(b.receiver.sessionId(), 0xbadu);
	EXPECT_EQ(b.receiver.stats().takeovers, 1u);
	EXPECT_TRUE(b.toOthers.empty());
}

TEST(SessionThreats, SecureModeRefusesARecordingWithoutAFreshClock)
{
	/* A receiver-only (multicast) receiver in the secure mode: freshness from the sealed clock report. */
	ReceiverConfig rc;
	rc.returnPath = false;
	rc.requireFresh = true;
	rc.wallClockAtZero = 1'800'000'000'000'000;	/* 2027-01-15 */
	Bench b(rc);
	Heartbeat old;
	old.role = PeerRole::Sender;
	old.clockFrame = 10;
	old.clockTime = rc.wallClockAtZero - 3600'000'000ll; /* recorded an hour ago */
	for (int i = 0; i < 20; i++) {
		b.inject(kAttacker, datagram(0x01d, static_cast<uint32_t>(2 * i), Message{ params() }), i * 100ms);
		b.inject(kAttacker, datagram(0x01d, static_cast<uint32_t>(2 * i + 1), Message{ old }), i * 100ms);
		b.step(i * 100ms);
	}
	EXPECT_FALSE(b.receiver.senderPeer().has_value());
	EXPECT_GT(b.receiver.stats().notFresh, 0u);
	EXPECT_TRUE(b.sessions.empty());

	/* A live sender's clock is within the skew: taken at once (nothing else is live). */
	Heartbeat now = old;
	now.clockTime = rc.wallClockAtZero + 2'000'000;
	b.inject(kSender, datagram(0x11ce, 0, Message{ params() }), 2s);
	b.inject(kSender, datagram(0x11ce, 1, Message{ now }), 2s);
	b.step(2s);
	EXPECT_EQ(b.receiver.sessionId(), 0x11ceu);
	EXPECT_EQ(b.sessions, std::vector<uint32_t>{ 0x11ce });
}

TEST(SessionThreats, SecureModeWithAReturnPathNeedsOurChallengeEchoed)
{
	ReceiverConfig rc;
	rc.requireFresh = true;
	rc.challengeKey = TokenKey{ 4, 2 };
	Bench b(rc);
	/* A recorded reply of an earlier run echoes that run's challenge, not ours. */
	Heartbeat replayed;
	replayed.role = PeerRole::Sender;
	replayed.response = pathToken(TokenKey{ 7, 7 }, kSender, 0x5e55);
	replayed.challenge = 0x1234;
	b.inject(kSender, datagram(0x5e55, 0, Message{ params() }), 0us);
	b.inject(kSender, datagram(0x5e55, 1, Message{ replayed }), 0us);
	b.step(0us);
	EXPECT_FALSE(b.receiver.senderPeer().has_value());
	/* The real sender answers: taken within a few round trips, and the texture follows. */
	ASSERT_TRUE(b.sender.start(params(), texture(4000), 1s).ok());
	b.run(1s, 2s);
	EXPECT_EQ(b.receiver.sessionId(), 0x5e55u);
	EXPECT_TRUE(b.receiver.senderValidated());
	EXPECT_EQ(b.textures, 1);
	EXPECT_GT(b.frames.size(), 5u);
}

TEST(SessionThreats, GarbageFromANewAddressGetsNothingBack)
{
	Bench b;
	ASSERT_TRUE(b.sender.start(params(), texture(3000), 0us).ok());
	b.run(0us, 1s);
	for (int i = 0; i < 100; i++) {
		b.inject(kAttacker, std::vector<uint8_t>{ 0x42 }, 1s + i * 10ms);
		b.step(1s + i * 10ms);
	}
	EXPECT_EQ(b.toOthers[kAttacker], 0u);
	EXPECT_EQ(b.receiver.stats().malformedTotal, 100u);
}

TEST(SessionThreats, DeclaredSizesBeyondTheLimitsAreRefused)
{
	ReceiverConfig rc;
	rc.returnPath = false;
	ReceiverSession r(rc);
	/* 24000 x 24000: 576 Mpx, beyond the 8.3 Mpx default. */
	(void)r.onDatagram(kSender, datagram(1, 0, Message{ params(24000, 24000) }), 0us);
	EXPECT_FALSE(r.active());
	EXPECT_EQ(r.stats().sessionsRefused, 1u);
	uint32_t seq = 1;
	for (auto [num, den] : { std::pair{ 1u, 2u }, { 241u, 1u }, { 1000000u, 1u } }) {
		SessionParams p = params();
		p.frameRateNum = num;
		p.frameRateDen = den;
		(void)r.onDatagram(kSender, datagram(1, seq++, Message{ p }), 0us);
		EXPECT_FALSE(r.active()) << num << "/" << den;
	}
	EXPECT_EQ(r.stats().sessionsRefused, 4u);
	SessionParams ok = params();
	ok.frameRateNum = 30000;
	ok.frameRateDen = 1001;
	(void)r.onDatagram(kSender, datagram(1, seq++, Message{ ok }), 0us);
	EXPECT_TRUE(r.active());
}

TEST(SessionThreats, AKeyframeFarAheadOfTheStreamIsRefused)
{
	ReceiverConfig rc;
	rc.returnPath = false;
	ReceiverSession r(rc);
	uint32_t seq = 0;
	(void)r.onDatagram(kSender, datagram(1, seq++, Message{ params() }), 0us);
	std::vector<uint32_t> got;
	auto feed = [&](const KeyframeMessage &m, SessionTime t) {
		for (auto &e : r.onDatagram(kSender, datagram(1, seq++, Message{ m }), t))
			if (auto *k = std::get_if<KeyframesReceived>(&e))
				for (auto &rec : k->records)
					got.push_back(rec.frame);
	};
	/* The base frame (0) anchors nothing for long: the stream's next keyframe does. */
	KeyframeMessage first{ 70, { codeIntra(record(0)) } };
	feed(first, 0us);
	KeyframeMessage second{ 70, { codeIntra(record(4)) } };
	feed(second, 50ms);
	/* Frames 20,000,000 and 0 in one datagram (issue 8, item 3), and 2e9: refused. */
	KeyframeMessage burst{ 70, { codeIntra(record(20'000'000)), codeIntra(record(0)) } };
	feed(burst, 100ms);
	KeyframeMessage far{ 70, { codeIntra(record(2'000'000'000)) } };
	feed(far, 200ms);
	EXPECT_EQ(r.stats().framesOutOfWindow, 2u);
	/* A frame the stream's clock allows (10 s lead at 30 fps: 300 frames) is fine. */
	KeyframeMessage next{ 70, { codeIntra(record(250)) } };
	feed(next, 300ms);
	EXPECT_EQ(got, (std::vector<uint32_t>{ 0, 4, 250 }));
}

TEST(SessionThreats, SenderEchoOfSequenceZeroOrAGuessProvesNothing)
{
	SenderConfig c = Bench::senderConfig(0x5e55);
	SenderSession s(c);
	ASSERT_TRUE(s.start(params(), texture(3000), 0us).ok());
	for (SessionTime t = 0us; t < 1s; t += 10ms)
		(void)s.poll(t);
	/* The sequence starts at a random value: echo 0 (the old first sequence) is no proof. */
	Heartbeat h;
	h.echoSequence = 0;
	h.challenge = 77;
	std::size_t out = 0, in = 0;
	for (int i = 0; i < 100; i++) {
		const auto d = datagram(0x5e55, static_cast<uint32_t>(i), Message{ h });
		in += d.size();
		s.onDatagram(kReceiver, d, 1s + i * 10ms);
		for (auto &o : s.poll(1s + i * 10ms))
			out += o.to ? o.bytes.size() : 0;
	}
	EXPECT_EQ(out, 0u);
	EXPECT_EQ(s.stats().handshakes, 0u);
	/* An echo of a real sequence but no token: a challenge back, within 3x, and still no handshake. */
	h.echoSequence = c.initialSequence + 3;
	for (int i = 0; i < 100; i++) {
		const auto d = datagram(0x5e55, static_cast<uint32_t>(200 + i), Message{ h });
		in += d.size();
		s.onDatagram(kReceiver, d, 2s + i * 10ms);
		for (auto &o : s.poll(2s + i * 10ms)) {
			if (!o.to)
				continue;
			EXPECT_EQ(o.type, MessageType::Heartbeat);
			out += o.bytes.size();
		}
	}
	EXPECT_GT(out, 0u);
	EXPECT_LE(out, AmplificationBudget::kFactor * in);
	EXPECT_EQ(s.stats().handshakes, 0u);
	/* A guessed token is refused too. */
	h.response = 0x1234567890abcdefull;
	s.onDatagram(kReceiver, datagram(0x5e55, 400, Message{ h }), 3s);
	EXPECT_EQ(s.stats().handshakes, 0u);
	h.response = pathToken(c.tokenKey, kReceiver, 0x5e55);
	s.onDatagram(kReceiver, datagram(0x5e55, 401, Message{ h }), 3s);
	EXPECT_EQ(s.stats().handshakes, 1u);
	/* The token is bound to the address: the same HEARTBEAT from elsewhere proves nothing. */
	s.onDatagram(kAttacker, datagram(0x5e55, 402, Message{ h }), 3s);
	EXPECT_EQ(s.stats().handshakes, 1u);
}

TEST(SessionThreats, AmplificationOfRequestsIsBoundedByTheBudget)
{
	/* An address that knows the session id and the sequence numbers (a group member, an observer). */
	SenderConfig c = Bench::senderConfig(0x5e55);
	SenderSession s(c);
	ASSERT_TRUE(s.start(params(), texture(20000), 0us).ok());
	for (SessionTime t = 0us; t < 1s; t += 10ms)
		(void)s.poll(t);
	Heartbeat h;
	h.echoSequence = c.initialSequence + 5;
	const auto req = datagram(0x5e55, 1, Message{ Request{ kRequestKnown } });
	std::size_t in = 0, out = 0;
	for (int i = 0; i < 200; i++) {
		const auto hb = datagram(0x5e55, static_cast<uint32_t>(10 + i), Message{ h });
		s.onDatagram(kAttacker, hb, 1s + i * 5ms);
		s.onDatagram(kAttacker, req, 1s + i * 5ms);
		in += hb.size() + req.size();
		for (auto &o : s.poll(1s + i * 5ms))
			out += o.to ? o.bytes.size() : 0;
	}
	EXPECT_LE(out, AmplificationBudget::kFactor * in);
	EXPECT_EQ(s.stats().repairsSent, 0u);
}

TEST(SessionThreats, GroupReportsNeverLowerRedundancyAndIntraIsCapped)
{
	SenderConfig c = Bench::senderConfig(0x5e55);
	c.groupDestination = true;
	SenderSession s(c);
	ASSERT_TRUE(s.start(params(), texture(3000), 0us).ok());
	uint32_t frame = 0;
	std::vector<uint8_t> last;
	auto pump = [&](SessionTime t) {
		for (auto &o : s.poll(t))
			if (!o.to)
				last = o.bytes;
	};
	for (SessionTime t = 0us; t < 500ms; t += 10ms)
		pump(t);
	/* A member proves itself, then reports "no texture, no loss" every second for 10 s. */
	Heartbeat h;
	h.echoSequence = c.initialSequence + 2;
	h.response = pathToken(c.tokenKey, kAttacker, 0x5e55);
	uint32_t n = 0;
	for (SessionTime t = 500ms; t < 11s; t += 10ms) {
		if (t.count() % 100000 == 0) {
			ASSERT_TRUE(s.pushKeyframe(record(frame += 3), t).ok());
		}
		if (t.count() % 1000000 == 0) {
			h.datagrams = n += 30;
			s.onDatagram(kAttacker, datagram(0x5e55, n, Message{ h }), t);
			s.onDatagram(kAttacker, datagram(0x5e55, n + 1, Message{ Request{ kRequestIntra } }), t);
			s.onDatagram(kAttacker, datagram(0x5e55, n + 2, Message{ Request{ kRequestIntra } }), t);
		}
		pump(t);
	}
	EXPECT_EQ(s.stats().handshakes, 1u);
	EXPECT_EQ(s.stats().redundancy, c.redundancy);
	EXPECT_EQ(s.stats().intraPeriod, c.intraPeriod);
	EXPECT_GT(s.stats().intraRequestsIgnored, 0u);
}

TEST(SessionThreats, ASessionGivesWayBeforeItsSequenceWraps)
{
	SenderConfig c = Bench::senderConfig(0x5e55);
	c.initialSequence = 0xfffffff0u;
	c.maxDatagrams = 40;
	SenderSession s(c);
	ASSERT_TRUE(s.start(params(), texture(60000), 0us).ok());
	std::size_t sent = 0;
	for (SessionTime t = 0us; t < 1s; t += 10ms)
		sent += s.poll(t).size();
	EXPECT_EQ(sent, 40u);
	EXPECT_TRUE(s.exhausted());
	/* BYE still goes, once. */
	EXPECT_EQ(s.stop(1s).size(), 1u);
}

TEST(SessionThreats, ForgedSessionRequestsKeepToTheLinksShareOfRepeats)
{
	/*
	 * Anyone can ask for the SESSION: a stranger's REQUEST (long form, any
	 * address) and a late joiner's short one (16-bit tag) bring the next
	 * repeat forward without a reply of their own. Flooding either must not
	 * make repeats come more often than a tenth of a 4 kbit/s link (~100 B
	 * every 2 s), nor more often than once a second on a fast one.
	 */
	for (const double kbps : { 4.0, 0.0 }) {
		for (const bool shortForm : { false, true }) {
			SenderConfig c = Bench::senderConfig(0x5e57);
			c.wireVersion = kVersion2;
			c.maxKbps = kbps;
			c.sessionRepeat = 10s;
			SenderSession s(c);
			ASSERT_TRUE(s.start(params(), texture(600), 0us).ok());
			const DatagramHeader h = shortForm ? DatagramHeader{ 0, 0x5e57 & 0xffff, 1, kVersion2 }
							   : DatagramHeader{ kFlagLong, 0x5e57, 1, kVersion2 };
			const auto req = encodeDatagram(h, Request{ kRequestSession });
			ASSERT_TRUE(req.ok());
			uint64_t refused = 0;
			for (SessionTime t = 0us; t < 10s; t += 10ms) {
				if (t >= 100ms) {
					s.onDatagram(kAttacker, *req, t);
					refused++;
				}
				for (auto &o : s.poll(t))
					EXPECT_FALSE(o.to.has_value()) << "a reply to an unproven address";
			}
			const uint64_t sessions = s.stats().sent[MessageType::Session].datagrams;
			EXPECT_EQ(s.stats().refused, refused) << kbps << " kbit/s, short " << shortForm;
			if (kbps > 0) {
				EXPECT_LE(sessions, 6u) << "short " << shortForm;
				EXPECT_GE(sessions, 4u) << "short " << shortForm;
			} else {
				EXPECT_LE(sessions, 11u) << "short " << shortForm;
				EXPECT_GE(sessions, 9u) << "short " << shortForm;
			}
		}
	}
}
