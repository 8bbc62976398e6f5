/* SPDX-License-Identifier: MIT */
/* SenderSession and ReceiverSession over a simulated lossy link, in one process, seeded. */
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <vector>

#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/keyframe_coding.h"
#include "facewire/protocol/path_token.h"
#include "facewire/protocol/receiver_session.h"
#include "facewire/protocol/sender_session.h"

using namespace facewire::protocol;
using namespace std::chrono_literals;

namespace {

constexpr PeerId kReceiver = 1;
/* The receiver's id for the sender's address. */
constexpr PeerId kSender = 2;

SessionParams baseParams()
{
	SessionParams p;
	p.width = 512;
	p.height = 512;
	p.frameRateNum = 30;
	p.frameRateDen = 1;
	return p;
}

std::vector<uint8_t> makeTexture(std::size_t size, uint32_t seed)
{
	std::mt19937 rng(seed);
	std::vector<uint8_t> t(size);
	for (uint8_t &b : t)
		b = static_cast<uint8_t>(rng());
	return t;
}

/* A face-like record that drifts a little between keyframes. */
KeyframeRecord makeRecord(uint32_t frame, std::mt19937 &rng)
{
	std::normal_distribution<double> noise(0.0, 2.0);
	KeyframeRecord r;
	r.frame = frame;
	for (int i = 0; i < 70; i++) {
		r.coords.push_back(500 + 4 * i + static_cast<int32_t>(noise(rng)) + static_cast<int32_t>(frame / 3));
		r.coords.push_back(400 + 3 * (i % 17) + static_cast<int32_t>(noise(rng)));
	}
	return r;
}

struct Impairment {
	double loss = 0;
	double duplicate = 0;
	SessionTime maxJitter{ 0 };	/* uniform extra delay: reorders */
	SessionTime delay{ 5000 };	/* one way, before the jitter */
};

/* One direction of the link: datagrams in flight with their arrival times. */
class Pipe
{
public:
	Pipe(Impairment imp, uint32_t seed) : imp_(imp), rng_(seed) {}

	void send(std::vector<uint8_t> bytes, SessionTime now, SessionTime extra = SessionTime{ 0 })
	{
		std::uniform_real_distribution<double> u(0, 1);
		if (u(rng_) < imp_.loss)
			return;
		const int copies = u(rng_) < imp_.duplicate ? 2 : 1;
		for (int c = 0; c < copies; c++) {
			const auto jitter = SessionTime(imp_.maxJitter.count() ? rng_() % imp_.maxJitter.count() : 0);
			flight_.emplace(now + imp_.delay + extra + jitter, bytes);
		}
	}
	/* Everything that has arrived by now, in arrival order. */
	std::vector<std::vector<uint8_t>> arrived(SessionTime now)
	{
		std::vector<std::vector<uint8_t>> out;
		while (!flight_.empty() && flight_.begin()->first <= now) {
			out.push_back(std::move(flight_.begin()->second));
			flight_.erase(flight_.begin());
		}
		return out;
	}

	Impairment imp_;

private:
	std::mt19937 rng_;
	std::multimap<SessionTime, std::vector<uint8_t>> flight_;
};

/* Sender, receiver and two pipes, stepped 1 ms at a time. */
struct Link {
	Link(const SenderConfig &sc, const ReceiverConfig &rc, Impairment down, Impairment up, uint32_t seed)
		: sender(sc), receiver(rc), downPipe(down, seed), upPipe(up, seed + 1), rng(seed + 2)
	{
	}

	void step(SessionTime now)
	{
		auto sent = sender.poll(now);
		if (sender.running() && sender.nextWakeup() <= now)
			wakeupsNotAhead++;
		for (auto &o : sent) {
			sentLog.emplace_back(now, o.bytes.size());
			if (auto d = decodeDatagram(o.bytes)) {
				newestSent = d->header.sequence;
				if (!o.to && std::holds_alternative<KeyframeMessage>(d->message)) {
					keyframeSequences.push_back(d->header.sequence);
					keyframeLog.emplace_back(now, o.bytes.size() + kUdpIpv4HeaderSize);
					/* The records it is the first to carry (a backlog shares a datagram). */
					auto &fresh = newFrames[d->header.sequence];
					for (const CodedKeyframe &c : std::get<KeyframeMessage>(d->message).records)
						if (carried.insert(c.frame).second) {
							fresh.push_back(c.frame);
							intraCarried += c.coding == KeyframeCoding::Intra;
						}
				}
			}
			if (!o.to || *o.to == receiverId)
				if (receiverOn && !(dropDown && dropDown(o.bytes))) {
					const SessionTime extra = delayDown ? delayDown(o.bytes) : SessionTime{ 0 };
					downPipe.send(std::move(o.bytes), now, extra);
				}
		}
		for (auto &bytes : downPipe.arrived(now)) {
			/* Frame numbers some arriving datagram named: only those can be counted lost. */
			if (auto d = decodeDatagram(bytes); d && std::holds_alternative<KeyframeMessage>(d->message))
				for (const CodedKeyframe &c : std::get<KeyframeMessage>(d->message).records) {
					named.insert(c.frame);
					if (c.coding == KeyframeCoding::Predictive)
						named.insert(c.reference);
				}
			take(receiver.onDatagram(kSender, bytes, now));
		}
		ReceiverPoll p = receiver.poll(now);
		take(std::move(p.events));
		for (auto &o : p.send)
			upPipe.send(std::move(o.bytes), now);
		for (auto &bytes : upPipe.arrived(now))
			sender.onDatagram(receiverId, bytes, now);
	}

	void take(std::vector<ReceiverEvent> events)
	{
		for (auto &e : events) {
			if (auto *s = std::get_if<SessionStarted>(&e)) {
				sessions.push_back(s->sessionId);
				records.clear();
				texture.clear();
			} else if (auto *t = std::get_if<TextureComplete>(&e)) {
				texture = t->bytes;
				layers.push_back({ t->layer, t->last, t->elapsed, t->bytes.size() });
			} else if (auto *k = std::get_if<KeyframesReceived>(&e)) {
				for (auto &r : k->records) {
					/* Only the base frame's record comes again (with texture passes), unchanged. */
					if (records.count(r.frame)) {
						EXPECT_TRUE(r.frame == sender.params().baseFrame && records[r.frame] == r)
							<< "frame delivered twice: " << r.frame;
					}
					records[r.frame] = r;
				}
			} else if (auto *c = std::get_if<ClockReport>(&e)) {
				clocks.push_back(*c);
			} else {
				byes++;
			}
		}
	}

	/* Keyframes every 3 frames at 30 fps from t0 to t1. */
	void run(SessionTime t0, SessionTime t1, bool keyframes = true)
	{
		for (SessionTime t = t0; t < t1; t += 1ms) {
			if (keyframes && (t.count() / 1000) % periodMs == 0) {
				KeyframeRecord r = makeRecord(nextFrame, rng);
				nextFrame += 3;
				ASSERT_TRUE(sender.pushKeyframe(r, t).ok());
				pushed[r.frame] = r;
			}
			step(t);
		}
	}

	SenderSession sender;
	ReceiverSession receiver;
	Pipe downPipe, upPipe;
	std::mt19937 rng;
	bool receiverOn = true;
	std::function<bool(const std::vector<uint8_t> &)> dropDown;	/* datagrams the down pipe loses for sure */
	std::function<SessionTime(const std::vector<uint8_t> &)> delayDown;	/* and how much longer it takes some */
	int64_t periodMs = 100;
	uint32_t nextFrame = 0;
	std::map<uint32_t, KeyframeRecord> pushed;
	std::map<uint32_t, KeyframeRecord> records;
	std::vector<uint8_t> texture;
	struct Layer {
		uint8_t layer;
		bool last;
		SessionTime elapsed;
		std::size_t bytes;
	};
	std::vector<Layer> layers;	/* TextureComplete events, in order */
	int wakeupsNotAhead = 0;	/* polls after which the sender's nextWakeup() was not after now */
	std::set<uint32_t> named;
	std::vector<uint32_t> sessions;
	std::vector<ClockReport> clocks;
	int byes = 0;
	std::vector<std::pair<SessionTime, std::size_t>> sentLog;
	uint32_t newestSent = 0;
	std::vector<uint32_t> keyframeSequences;	/* the stream's KEYFRAME datagrams (short ones: their low 16 bits) */
	std::map<uint32_t, std::vector<uint32_t>> newFrames;	/* by those sequences: the frames each carried first */
	std::set<uint32_t> carried;
	std::size_t intraCarried = 0;	/* of those, intra records */
	std::vector<std::pair<SessionTime, std::size_t>> keyframeLog;	/* the stream's KEYFRAME datagrams: when, wire bytes */
	PeerId receiverId = kReceiver;	/* its address, as the sender knows it */
};

SenderConfig senderConfig(uint32_t id)
{
	SenderConfig c;
	c.sessionId = id;
	c.textureRepeat = 0s; /* a return path: repairs only */
	c.maxKbps = 200;
	return c;
}

} /* namespace */

TEST(SessionLink, TenPercentLossEveryKeyframeAndTextureViaNack)
{
	const auto tex = makeTexture(20000, 1);
	Link link(senderConfig(0xabc), {}, { 0.10, 0.05, 20ms }, { 0.10, 0.05, 20ms }, 7);
	ASSERT_TRUE(link.sender.start(baseParams(), tex, 0us).ok());
	link.run(0us, 12s);

	EXPECT_EQ(link.sessions, std::vector<uint32_t>{ 0xabc });
	EXPECT_EQ(link.texture, tex);
	EXPECT_GT(link.receiver.stats().nacksSent, 0u);
	EXPECT_GT(link.sender.stats().repairsSent, 0u);
	/* Redundancy 3: every keyframe but possibly the last two in flight, bit-exact. */
	std::size_t missing = 0;
	for (const auto &[frame, rec] : link.pushed) {
		auto it = link.records.find(frame);
		if (it == link.records.end()) {
			missing += frame + 6 < link.nextFrame ? 1 : 0;
			continue;
		}
		EXPECT_EQ(it->second, rec);
	}
	EXPECT_EQ(missing, 0u);
	EXPECT_EQ(link.receiver.stats().keyframesLost, 0u);
	EXPECT_GT(link.receiver.stats().keyframesRecovered, 0u);
	EXPECT_GT(link.receiver.stats().duplicates, 0u);
	EXPECT_GT(link.receiver.stats().reordered, 0u);
}

TEST(SessionLink, ThirtyPercentLossKeepsRunning)
{
	const auto tex = makeTexture(8000, 2);
	Link link(senderConfig(0x30), {}, { 0.30, 0.05, 30ms }, { 0.30, 0, 0ms }, 11);
	ASSERT_TRUE(link.sender.start(baseParams(), tex, 0us).ok());
	link.run(0us, 20s);
	const ReceiverStats &s = link.receiver.stats();
	EXPECT_TRUE(link.receiver.active());
	EXPECT_EQ(link.texture, tex);
	/* Most keyframes still arrive; the lost ones are counted, not guessed. */
	EXPECT_GT(link.records.size(), link.pushed.size() * 8 / 10);
	const std::size_t missing = link.pushed.size() - link.records.size();
	EXPECT_LE(s.keyframesLost, missing);
	/*
	 * Settled: older than the oldest record (R = 3, every 3 frames) of the
	 * newest datagram in, and named by a datagram that arrived (as a
	 * record or a reference): a frame whose every datagram was lost is
	 * unknown to the receiver.
	 */
	const uint32_t newest = link.records.rbegin()->first;
	std::size_t settled = 0;
	for (const auto &[frame, rec] : link.pushed)
		settled += !link.records.count(frame) && frame + 6 < newest && link.named.count(frame);
	EXPECT_GE(s.keyframesLost, settled);
	EXPECT_GT(s.sequenceLost, 0u);
}

/*
 * Corruption in flight: v1's CRC, or v2's where the transport has no
 * checksum (wireCrc), turns it into a counted drop. v2 short headers from
 * the start (longHeaderStart 0), so both header forms are corrupted.
 */
class SessionLinkGarbage : public ::testing::TestWithParam<uint8_t>
{
};

TEST_P(SessionLinkGarbage, IsCountedAndChangesNothing)
{
	const auto tex = makeTexture(5000, 3);
	SenderConfig sc = senderConfig(0x55);
	sc.wireVersion = GetParam();
	sc.wireCrc = true;
	sc.longHeaderStart = 0s;
	Link clean(sc, {}, {}, {}, 5);
	Link dirty(sc, {}, {}, {}, 5);
	ASSERT_TRUE(clean.sender.start(baseParams(), tex, 0us).ok());
	ASSERT_TRUE(dirty.sender.start(baseParams(), tex, 0us).ok());
	clean.run(0us, 3s);

	std::mt19937 rng(99);
	uint64_t fed = 0;
	for (SessionTime t = 0us; t < 3s; t += 1ms) {
		if ((t.count() / 1000) % 100 == 0) {
			KeyframeRecord r = makeRecord(dirty.nextFrame, dirty.rng);
			dirty.nextFrame += 3;
			ASSERT_TRUE(dirty.sender.pushKeyframe(r, t).ok());
		}
		/* Before the sender's own output: random bytes, and truncated or bit-flipped real datagrams. */
		for (auto &o : dirty.sender.poll(t)) {
			std::vector<uint8_t> cut(o.bytes.begin(), o.bytes.begin() + rng() % o.bytes.size());
			std::vector<uint8_t> flipped = o.bytes;
			flipped[3 + rng() % (flipped.size() - 3)] ^= static_cast<uint8_t>(1 + rng() % 255);
			std::vector<uint8_t> noise(rng() % 1400);
			for (auto &b : noise)
				b = static_cast<uint8_t>(rng());
			for (auto *g : { &cut, &flipped, &noise }) {
				dirty.take(dirty.receiver.onDatagram(kSender, *g, t));
				fed++;
			}
			dirty.take(dirty.receiver.onDatagram(kSender, o.bytes, t));
		}
		dirty.take(dirty.receiver.poll(t).events);
	}
	EXPECT_EQ(dirty.receiver.stats().malformedTotal, fed);
	EXPECT_GT(dirty.receiver.stats().malformed[static_cast<int>(DecodeError::BadChecksum)], 0u);
	EXPECT_EQ(dirty.sessions, clean.sessions);
	EXPECT_EQ(dirty.texture, clean.texture);
	EXPECT_EQ(dirty.records, clean.records);
}

INSTANTIATE_TEST_SUITE_P(SessionLink, SessionLinkGarbage, ::testing::Values(kVersion, kVersion2));

TEST(SessionLink, LateReceiverWithoutReturnPathUsesRepeats)
{
	const auto tex = makeTexture(6000, 4);
	SenderConfig sc = senderConfig(0x1a7e);
	sc.textureRepeat = 2s;
	ReceiverConfig rc;
	rc.returnPath = false;
	Link link(sc, rc, {}, {}, 9);
	ASSERT_TRUE(link.sender.start(baseParams(), tex, 0us).ok());
	link.receiverOn = false;
	link.run(0us, 3s);
	link.receiverOn = true;
	link.run(3s, 8s);
	EXPECT_EQ(link.sessions.size(), 1u);
	EXPECT_EQ(link.texture, tex);
	/* Keyframes that came before the SESSION are kept and delivered after it. */
	EXPECT_GT(link.records.size(), 40u);
	EXPECT_EQ(link.receiver.stats().sent.total().datagrams, 0u);
}

TEST(SessionLink, LateReceiverWithReturnPathAsks)
{
	const auto tex = makeTexture(6000, 5);
	SenderConfig sc = senderConfig(0x1a7f);
	sc.sessionRepeat = 30s; /* so only the REQUEST can bring the SESSION */
	Link link(sc, {}, {}, {}, 10);
	ASSERT_TRUE(link.sender.start(baseParams(), tex, 0us).ok());
	link.receiverOn = false;
	link.run(0us, 2s);
	link.receiverOn = true;
	link.run(2s, 6s);
	EXPECT_EQ(link.sessions.size(), 1u);
	EXPECT_EQ(link.texture, tex);
	EXPECT_GT(link.receiver.stats().requestsSent + link.receiver.stats().nacksSent, 0u);
	EXPECT_EQ(link.sender.stats().handshakenPeers, 1u);
}

TEST(SessionLink, LateReceiverHasTheTextureWithinASecond)
{
	/* The pass is long over when the receiver comes: it must not wait for a stall to ask. */
	const auto tex = makeTexture(20000, 15);
	SenderConfig sc = senderConfig(0x1a80);
	sc.maxKbps = 0;
	Link link(sc, {}, {}, {}, 16);
	ASSERT_TRUE(link.sender.start(baseParams(), tex, 0us).ok());
	link.receiverOn = false;
	link.run(0us, 3s);
	link.receiverOn = true;
	link.run(3s, 5s);
	ASSERT_EQ(link.texture, tex);
	ASSERT_TRUE(link.receiver.stats().textureTime.has_value());
	EXPECT_LT(*link.receiver.stats().textureTime, 300ms);
	/* No capture clock was set here: SESSION replies carry none. */
	EXPECT_TRUE(link.clocks.empty());
}

TEST(SessionLink, RepairsLeaveOutWhatTheRunningPassStillSends)
{
	/* A slow link: the receiver joins while the first pass is under way. */
	const auto tex = makeTexture(12000, 17);
	SenderConfig sc = senderConfig(0x1a81);
	sc.maxKbps = 64;
	Link link(sc, {}, {}, {}, 18);
	ASSERT_TRUE(link.sender.start(baseParams(), tex, 0us).ok());
	link.receiverOn = false;
	link.run(0us, 1500ms);
	link.receiverOn = true;
	link.run(1500ms, 12s);
	ASSERT_EQ(link.texture, tex);
	const SenderStats &s = link.sender.stats();
	EXPECT_GT(s.repairsInPass, 0u);
	/* Repaired: only the fragments that went by before the join; the pass brought the rest once. */
	const std::size_t fragments = link.sender.params().fragmentCount;
	EXPECT_GT(s.repairsSent, 0u);
	EXPECT_LT(s.repairsSent, fragments);
	EXPECT_EQ(s.sent.byType[static_cast<int>(MessageType::BaseTexture)].datagrams, fragments + s.repairsSent);
}

TEST(SessionLink, ClockReportsReachTheReceiver)
{
	Link link(senderConfig(0xc10c), {}, {}, {}, 19);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 20), 0us).ok());
	link.run(0us, 1s);
	EXPECT_TRUE(link.clocks.empty()); /* nothing to report before a frame was captured */
	/* The daemon sets the clock on every frame; reports go at once, then every 5 s. */
	for (SessionTime t = 1s; t < 12s; t += 1ms) {
		if ((t.count() / 1000) % 33 == 0)
			link.sender.setCaptureClock(static_cast<uint32_t>(t.count() / 33333), 1'700'000'000'000'000ull + t.count());
		link.step(t);
	}
	ASSERT_EQ(link.clocks.size(), 3u);
	for (const ClockReport &c : link.clocks) {
		EXPECT_NEAR(static_cast<double>(c.wallMicros - 1'700'000'000'000'000ull) / 33333.0, c.frame, 1.0);
		EXPECT_GE(c.frame, 30u);
	}
	EXPECT_LT(link.clocks[0].wallMicros - 1'700'000'000'000'000ull, 1'100'000u);

	/* The source fell behind (its clock slipped): reported within a second, not at the next 5 s. */
	const std::size_t before = link.clocks.size();
	link.sender.setCaptureClock(400, 1'700'000'000'000'000ull + 13'500'000ull, true);
	for (SessionTime t = 12s; t < 13500ms; t += 1ms)
		link.step(t);
	ASSERT_EQ(link.clocks.size(), before + 1);
	EXPECT_EQ(link.clocks.back().frame, 400u);

	/* A receiver that joins late gets the clock with its SESSION reply, not 5 s later. */
	SenderConfig sc = senderConfig(0xc10d);
	sc.sessionRepeat = 30s;
	Link late(sc, {}, {}, {}, 27);
	ASSERT_TRUE(late.sender.start(baseParams(), makeTexture(3000, 28), 0us).ok());
	late.receiverOn = false;
	/* Periodic reports go at 0 s, 5 s and 10 s: one at 6.5 s can only be the reply's. */
	for (SessionTime t = 0us; t < 8s; t += 1ms) {
		if (t == 6500ms)
			late.receiverOn = true;
		if ((t.count() / 1000) % 33 == 0)
			late.sender.setCaptureClock(static_cast<uint32_t>(t.count() / 33333), 1'700'000'000'000'000ull + t.count());
		if ((t.count() / 1000) % 100 == 0) {
			ASSERT_TRUE(late.sender.pushKeyframe(makeRecord(late.nextFrame, late.rng), t).ok());
			late.nextFrame += 3;
		}
		late.step(t);
		if (!late.clocks.empty()) {
			EXPECT_GE(t, 6500ms);
			EXPECT_LT(t, 6700ms);
			break;
		}
	}
	EXPECT_FALSE(late.clocks.empty());
}

TEST(SessionLink, RedundancyFollowsTheReportedLoss)
{
	/* Clean link, a receiver that NACKs lost sequence numbers: after the hold, one record per datagram. */
	Link clean(senderConfig(0xada0), {}, {}, {}, 21);
	ASSERT_TRUE(clean.sender.start(baseParams(), makeTexture(3000, 22), 0us).ok());
	EXPECT_EQ(clean.sender.stats().redundancy, 3u);
	/* ... from its first report on, before any loss sample: nothing is lost at one record that a NACK cannot bring. */
	clean.run(0us, 1s);
	EXPECT_EQ(clean.sender.stats().redundancy, 1u);
	clean.run(1s, 8s);
	EXPECT_EQ(clean.sender.stats().redundancy, 1u);
	EXPECT_LT(clean.sender.stats().reportedLoss, 0.02);

	/* The same with a receiver that does not repair: two, never one once it has the texture. */
	ReceiverConfig noRepair;
	noRepair.sequenceRepair = false;
	Link two(senderConfig(0xada4), noRepair, {}, {}, 21);
	ASSERT_TRUE(two.sender.start(baseParams(), makeTexture(3000, 22), 0us).ok());
	two.run(0us, 8s);
	EXPECT_EQ(two.sender.stats().redundancy, 2u);
	/* ... and a sender that keeps nothing to repair from: two as well. */
	SenderConfig keepsNothing = senderConfig(0xada5);
	keepsNothing.repairHistory = 0;
	Link two2(keepsNothing, {}, {}, {}, 21);
	ASSERT_TRUE(two2.sender.start(baseParams(), makeTexture(3000, 22), 0us).ok());
	two2.run(0us, 8s);
	EXPECT_EQ(two2.sender.stats().redundancy, 2u);

	/* Then the link turns lossy: redundancy goes back up at the next reports, and little is lost for good. */
	clean.downPipe.imp_ = { 0.10, 0, 0ms };
	const uint64_t lostBefore = clean.receiver.stats().keyframesLost;
	clean.run(8s, 20s);
	EXPECT_EQ(clean.sender.stats().redundancy, 3u);
	EXPECT_GT(clean.sender.stats().reportedLoss, 0.05);
	EXPECT_LT(clean.receiver.stats().keyframesLost - lostBefore, 12u);

	/* Start-up: one record per datagram while the receiver still lacks the texture, then two. */
	SenderConfig slow = senderConfig(0xada3);
	slow.maxKbps = 24;
	Link startup(slow, noRepair, {}, {}, 31);
	ASSERT_TRUE(startup.sender.start(baseParams(), makeTexture(6000, 32), 0us).ok());
	bool singleBeforeTexture = false;
	for (SessionTime t = 0us; t < 12s; t += 1ms) {
		if ((t.count() / 1000) % 200 == 0) {
			ASSERT_TRUE(startup.sender.pushKeyframe(makeRecord(startup.nextFrame, startup.rng), t).ok());
			startup.nextFrame += 3;
		}
		startup.step(t);
		if (startup.texture.empty() && startup.sender.stats().redundancy == 1)
			singleBeforeTexture = true;
	}
	EXPECT_TRUE(singleBeforeTexture);
	ASSERT_FALSE(startup.texture.empty());
	EXPECT_EQ(startup.sender.stats().redundancy, 2u);

	/* Without a return path nothing is reported: it stays at the configured most. */
	ReceiverConfig mute;
	mute.returnPath = false;
	SenderConfig sc = senderConfig(0xada1);
	sc.textureRepeat = 2s;
	Link silent(sc, mute, {}, {}, 23);
	ASSERT_TRUE(silent.sender.start(baseParams(), makeTexture(3000, 24), 0us).ok());
	silent.run(0us, 8s);
	EXPECT_EQ(silent.sender.stats().redundancy, 3u);

	/* And it can be turned off. */
	SenderConfig fixed = senderConfig(0xada2);
	fixed.adaptiveRedundancy = false;
	Link pinned(fixed, {}, {}, {}, 25);
	ASSERT_TRUE(pinned.sender.start(baseParams(), makeTexture(3000, 26), 0us).ok());
	pinned.run(0us, 8s);
	EXPECT_EQ(pinned.sender.stats().redundancy, 3u);
}

/*
 * Strangers that see the stream (a tap, a group member) each send a
 * HEARTBEAT with a challenge every 10 ms, from addresses that sort before
 * the receiver's. The link has room for about one reply a second to all of
 * them together. As the configured destination the receiver has a share
 * of its own and gets its token at once, however many strangers asked
 * first. As a stranger itself (a group member) it is served first come,
 * first served: within one round of the strangers that asked before it.
 * The replies to the others (each a sequence number the receiver never
 * sees) must not count as its loss: the clean link goes to one record
 * while the texture is missing, as it does without them. And a reply
 * waiting for its share must not make the sender poll in a loop: its next
 * wake-up is when the share holds a reply.
 *
 * Failed before: replies went out in address order and a share-limited one
 * was forfeit, so the strangers with lower ports took every reply (the
 * handshake waited for a lucky gap: 5 s in the daemon test, 7.5 s here).
 */
struct StrangerRun {
	std::optional<SessionTime> heard, handshaken, texture;
	double worstLoss = 0;
	bool singleBeforeTexture = false;
	uint64_t challengesSent = 0, handshakes = 0;
	int wakeupsNotAhead = 0;	/* polls after which nextWakeup() was not after now */
};

StrangerRun runWithStrangers(SessionTime strangersFrom, SessionTime receiverFrom, SessionTime end, bool destinationKnown)
{
	SenderConfig c = senderConfig(0xada4);
	c.maxKbps = 16;
	/* Reports take 5-55 ms back: some are in flight when a reply goes out. */
	Link link(c, {}, {}, { 0, 0, 50ms }, 41);
	link.receiverId = 1000;
	link.receiverOn = receiverFrom == 0us;
	StrangerRun r;
	if (!link.sender.start(baseParams(), makeTexture(3000, 42), 0us).ok())
		return r;
	if (destinationKnown)
		link.sender.setDestination(link.receiverId);
	uint32_t seq = 1;
	for (SessionTime t = 0us; t < end; t += 1ms) {
		if ((t.count() / 1000) % 200 == 0) {
			(void)link.sender.pushKeyframe(makeRecord(link.nextFrame, link.rng), t);
			link.nextFrame += 3;
		}
		link.receiverOn = t >= receiverFrom;
		if (t >= strangersFrom && (t.count() / 1000) % 10 == 7 && !link.sentLog.empty())
			for (PeerId stranger = 100; stranger < 108; ++stranger) {
				Heartbeat h;
				h.role = PeerRole::Receiver;
				h.echoSequence = link.newestSent;
				h.challenge = seq;
				const auto bytes = encodeDatagram({ 0, 0xada4, seq++ }, Message{ h });
				if (bytes.ok())
					link.sender.onDatagram(stranger, *bytes, t);
			}
		link.step(t);
		if (link.sender.nextWakeup() <= t)
			r.wakeupsNotAhead++;
		r.worstLoss = std::max(r.worstLoss, link.sender.stats().reportedLoss);
		if (link.texture.empty() && link.sender.stats().redundancy == 1)
			r.singleBeforeTexture = true;
		if (!r.heard && !link.sessions.empty())
			r.heard = t;
		if (!r.handshaken && link.sender.stats().handshakes > 0)
			r.handshaken = t;
		if (!r.texture && !link.texture.empty())
			r.texture = t;
	}
	r.challengesSent = link.sender.stats().challengesSent;
	r.handshakes = link.sender.stats().handshakes;
	return r;
}

TEST(SessionLink, StrangersAskingForTokensDoNotDelayTheReceiver)
{
	/* They come just after the receiver: it asked first, it is answered first. */
	const StrangerRun soon = runWithStrangers(100ms, 0us, 10s, false);
	EXPECT_GE(soon.challengesSent, 8u);
	EXPECT_EQ(soon.handshakes, 1u);
	ASSERT_TRUE(soon.handshaken.has_value());
	EXPECT_LT(*soon.handshaken, 1s);
	EXPECT_EQ(soon.worstLoss, 0.0);
	EXPECT_TRUE(soon.singleBeforeTexture);
	ASSERT_TRUE(soon.texture.has_value());
	EXPECT_LT(*soon.texture, 6s);
	EXPECT_EQ(soon.wakeupsNotAhead, 0);

	/*
	 * They have been at it for 9 s, a stranger newcomer: at most one round
	 * of the eight before it (a reply is 91 bytes, the share 100 B/s).
	 */
	const StrangerRun before = runWithStrangers(0us, 9s, 30s, false);
	ASSERT_TRUE(before.heard.has_value());
	ASSERT_TRUE(before.handshaken.has_value());
	EXPECT_LT(*before.handshaken - *before.heard, 9 * 910ms + 300ms);
	EXPECT_EQ(before.worstLoss, 0.0);
	EXPECT_TRUE(before.texture.has_value());
	EXPECT_EQ(before.wakeupsNotAhead, 0);
	/* The same newcomer as the destination: at once. */
	const StrangerRun beforeKnown = runWithStrangers(0us, 9s, 20s, true);
	ASSERT_TRUE(beforeKnown.handshaken.has_value());
	EXPECT_LT(*beforeKnown.handshaken - *beforeKnown.heard, 500ms);

	/*
	 * They come first, all at once, and the receiver asks a few ms after
	 * them: as a stranger it would wait for all eight replies (8 s). The
	 * transport knows it is the configured destination: its own share.
	 */
	const StrangerRun first = runWithStrangers(0us, 0us, 10s, true);
	ASSERT_TRUE(first.handshaken.has_value());
	EXPECT_LT(*first.handshaken, 1s);
	EXPECT_TRUE(first.singleBeforeTexture);
	ASSERT_TRUE(first.texture.has_value());
	EXPECT_LT(*first.texture, 6s);
	EXPECT_EQ(first.wakeupsNotAhead, 0);
	const StrangerRun unknown = runWithStrangers(0us, 0us, 10s, false);
	ASSERT_TRUE(unknown.handshaken.has_value());
	EXPECT_GT(*unknown.handshaken, 5s) << "the strangers did not come first: the case above tests nothing";
	EXPECT_LT(*unknown.handshaken, 9 * 910ms + 300ms);
}

/*
 * A long call's steady state: once the destination answers (handshaken,
 * it asks for what it lacks) the texture is not sent again and the clock
 * goes out less often. A destination that never answers (no return path),
 * an unknown destination and a group keep the repeats.
 */
TEST(SessionLink, RepeatsStopWhileTheDestinationAnswers)
{
	struct Case {
		bool destinationKnown, returnPath, group;
		bool repeats;
	};
	for (const Case k : { Case{ true, true, false, false }, Case{ true, false, false, true },
			      Case{ false, true, false, true }, Case{ true, true, true, true } }) {
		SCOPED_TRACE(::testing::Message() << "destination known " << k.destinationKnown << ", return path "
						  << k.returnPath << ", group " << k.group);
		SenderConfig c = senderConfig(0xada5);
		c.textureRepeat = 2s;
		c.groupDestination = k.group;
		c.clockReportInterval = 1s;
		c.clockReportIntervalAnswered = 4s;
		ReceiverConfig rc;
		rc.returnPath = k.returnPath;
		Link link(c, rc, {}, {}, 51);
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 52), 0us).ok());
		if (k.destinationKnown)
			link.sender.setDestination(kReceiver);
		std::size_t clocksBefore = 0;
		for (SessionTime t = 0us; t < 20s; t += 1ms) {
			if ((t.count() / 1000) % 100 == 0) {
				ASSERT_TRUE(link.sender.pushKeyframe(makeRecord(link.nextFrame, link.rng), t).ok());
				link.sender.setCaptureClock(link.nextFrame, 1'000'000'000 + uint64_t(t.count()));
				link.nextFrame += 3;
			}
			link.step(t);
			if (t == 8s)
				clocksBefore = link.clocks.size();
		}
		EXPECT_FALSE(link.texture.empty());
		const SenderStats &s = link.sender.stats();
		if (k.repeats) {
			EXPECT_GE(s.texturePasses, 5u);
			EXPECT_EQ(s.textureRepeatsSkipped, 0u);
		} else {
			EXPECT_EQ(s.texturePasses, 1u);
			EXPECT_GE(s.textureRepeatsSkipped, 5u);
			/* 12 s at one report each 4 s, not each 1 s. */
			EXPECT_LE(link.clocks.size() - clocksBefore, 4u);
			EXPECT_GE(link.clocks.size() - clocksBefore, 2u);
		}
	}
}

/*
 * With repeats off (the destination answers), a receiver that restarts at
 * the same address (the sender's peer stays handshaken) has only its own
 * asking to get the texture again: SESSION, challenge, NACK, repairs.
 */
TEST(SessionLink, ARestartedDestinationAsksForTheTextureAgain)
{
	SenderConfig c = senderConfig(0xada6);
	c.textureRepeat = 2s;
	Link link(c, {}, {}, {}, 61);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(6000, 62), 0us).ok());
	link.sender.setDestination(kReceiver);
	link.run(0us, 6s);
	ASSERT_FALSE(link.texture.empty());
	const uint64_t skippedBefore = link.sender.stats().textureRepeatsSkipped;
	EXPECT_GT(skippedBefore, 0u);
	/* A new process: a new challenge key (the daemon draws one per run), so a new challenge. */
	ReceiverConfig restarted;
	restarted.challengeKey = randomTokenKey();
	link.receiver = ReceiverSession(restarted);
	link.texture.clear();
	link.run(6s, 12s);
	const ReceiverStats &rs = link.receiver.stats();
	EXPECT_EQ(link.texture, makeTexture(6000, 62)) << "the restarted receiver never got the texture back: sessions "
						       << rs.sessionsStarted << ", requests " << rs.requestsSent << ", nacks "
						       << rs.nacksSent << ", no session " << rs.noSession << ", validations "
						       << rs.validations << ", handshakes " << link.sender.stats().handshakes
						       << ", challenges " << link.sender.stats().challengesSent << ", refused "
						       << link.sender.stats().refused;
	EXPECT_EQ(link.sender.stats().texturePasses, 1u);
	EXPECT_GT(link.sender.stats().repairsSent, 0u);
	/* ... and the base frame's points, without which the texture maps nothing. */
	EXPECT_EQ(link.records.count(link.sender.params().baseFrame), 1u) << "no base keyframe after the restart";
}

TEST(SessionLink, NextWakeupIsAheadAfterEveryPoll)
{
	/* A slow texture keeps both sides busy for seconds: their daemons must sleep, not spin. */
	SenderConfig sc = senderConfig(0x51ee);
	sc.maxKbps = 16;
	Link link(sc, {}, {}, {}, 29);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 30), 0us).ok());
	std::size_t wakeupsInPast = 0;
	for (SessionTime t = 0us; t < 15s; t += 1ms) {
		if ((t.count() / 1000) % 300 == 0) {
			ASSERT_TRUE(link.sender.pushKeyframe(makeRecord(link.nextFrame, link.rng), t).ok());
			link.nextFrame += 3;
		}
		link.step(t);
		wakeupsInPast += link.receiver.nextWakeup() <= t;
		wakeupsInPast += link.sender.nextWakeup() <= t;
	}
	EXPECT_EQ(wakeupsInPast, 0u);
	EXPECT_FALSE(link.texture.empty());
}

TEST(SessionLink, NewSessionIdResetsReceiver)
{
	const auto texA = makeTexture(3000, 6), texB = makeTexture(4000, 7);
	Link link(senderConfig(0xaaaa), {}, {}, {}, 12);
	ASSERT_TRUE(link.sender.start(baseParams(), texA, 0us).ok());
	link.run(0us, 2s);
	ASSERT_EQ(link.texture, texA);

	/* The sender restarts (no BYE: it crashed) with a new id and restarts its frame count. */
	SenderSession old = std::move(link.sender);
	link.sender = SenderSession(senderConfig(0xbbbb));
	ASSERT_TRUE(link.sender.start(baseParams(), texB, 2s).ok());
	link.nextFrame = 0;
	link.pushed.clear();
	/* The newcomer proves its path at once but waits for the old one's silence. */
	link.run(2s, 2s + 1400ms);
	EXPECT_EQ(link.receiver.sessionId(), 0xaaaau);
	EXPECT_GT(link.receiver.stats().validations, 1u);
	link.run(2s + 1400ms, 2s + 1600ms);
	EXPECT_EQ(link.receiver.sessionId(), 0xbbbbu);
	EXPECT_EQ(link.receiver.stats().takeovers, 1u);
	const std::size_t before = link.pushed.size();
	link.run(2s + 1600ms, 6s);
	EXPECT_EQ(link.sessions, (std::vector<uint32_t>{ 0xaaaa, 0xbbbb }));
	EXPECT_EQ(link.texture, texB);
	/* From the takeover on, every keyframe (the last two may be in flight). */
	std::size_t missing = 0;
	std::size_t i = 0;
	for (const auto &[frame, rec] : link.pushed)
		if (i++ >= before)
			missing += link.records.count(frame) == 0;
	EXPECT_LE(missing, 2u);

	/* A delayed datagram of the old session changes nothing now: it is a newcomer, and ours is live. */
	const uint64_t seen = link.receiver.stats().candidates;
	for (auto &o : old.poll(10s))
		link.take(link.receiver.onDatagram(kSender, o.bytes, 6s));
	EXPECT_GT(link.receiver.stats().candidates, seen);
	EXPECT_EQ(link.receiver.sessionId(), 0xbbbbu);
	EXPECT_EQ(link.receiver.stats().takeovers, 1u);
}

TEST(SessionLink, NoAmplificationToUnknownPeers)
{
	SenderSession s(senderConfig(0x5eed));
	ASSERT_TRUE(s.start(baseParams(), makeTexture(20000, 8), 0us).ok());
	for (SessionTime t = 0us; t < 5s; t += 10ms)
		(void)s.poll(t); /* the texture pass is done */

	constexpr PeerId kStranger = 66;
	const auto req = encodeDatagram({ 0, 0x5eed, 0 }, Message{ Request{ kRequestKnown } });
	Nack all{ s.params().fragmentCount, { { 0, s.params().fragmentCount } } };
	const auto nack = encodeDatagram({ 0, 0x5eed, 1 }, Message{ all });
	/* A forged HEARTBEAT that does not echo a sequence we sent proves nothing. */
	Heartbeat h;
	h.echoSequence = 123456;
	const auto hb = encodeDatagram({ 0, 0x5eed, 2 }, Message{ h });
	ASSERT_TRUE(req && nack && hb);

	std::size_t toStranger = 0, toStream = 0;
	SessionTime t = 5s;
	for (int i = 0; i < 100; i++, t += 10ms) {
		s.onDatagram(kStranger, *hb, t);
		s.onDatagram(kStranger, *req, t);
		s.onDatagram(kStranger, *nack, t);
		for (auto &o : s.poll(t)) {
			if (o.to)
				toStranger += o.bytes.size();
			else
				toStream += o.bytes.size();
		}
	}
	EXPECT_EQ(toStranger, 0u);
	EXPECT_EQ(s.stats().repairsSent, 0u);
	EXPECT_GT(s.stats().refused, 0u);
	/* The only effect: SESSION repeats to the stream, at most one per minSessionGap. */
	EXPECT_LE(toStream, (1s / s.config().minSessionGap + 1) * (kOverhead + kSessionBodySize) + 200);

	/*
	 * Echoing a sequence it saw is not enough: it gets our token for its
	 * address (within 3x what it sent), and only echoing that back makes
	 * it a peer whose NACKs are served, within the per-fragment cap.
	 */
	Heartbeat real;
	real.echoSequence = s.stats().sent.total().datagrams - 1;
	real.challenge = 0x1234;
	const auto realHb = *encodeDatagram({ 0, 0x5eed, 3 }, Message{ real });
	s.onDatagram(kStranger, realHb, t);
	std::optional<Heartbeat> reply;
	for (auto &o : s.poll(t)) {
		ASSERT_TRUE(o.to.has_value() ? *o.to == kStranger : true);
		if (o.to) {
			toStranger += o.bytes.size();
			auto d = decodeDatagram(o.bytes);
			ASSERT_TRUE(d.ok());
			reply = std::get<Heartbeat>(d->message);
		}
	}
	ASSERT_TRUE(reply.has_value());
	EXPECT_EQ(reply->response, 0x1234u);
	EXPECT_NE(reply->challenge, 0u);
	EXPECT_EQ(s.stats().handshakenPeers, 0u);
	real.response = reply->challenge;
	const auto proved = *encodeDatagram({ 0, 0x5eed, 4 }, Message{ real });
	std::size_t repaired = 0;
	for (SessionTime u = t; u < t + 5s; u += 10ms) {
		s.onDatagram(kStranger, *hb, u);
		s.onDatagram(kStranger, proved, u);
		s.onDatagram(kStranger, *nack, u);
		for (auto &o : s.poll(u))
			repaired += o.to && o.type == MessageType::BaseTexture;
	}
	EXPECT_EQ(s.stats().handshakes, 1u);
	EXPECT_EQ(repaired, std::size_t{ s.params().fragmentCount } * s.config().maxRepairsPerFragment);
}

TEST(SessionLink, RateNeverExceededKeyframesKeepFlowing)
{
	const auto tex = makeTexture(6000, 9);
	SenderConfig sc = senderConfig(0x16);
	sc.maxKbps = 16;
	sc.textureRepeat = 5s;
	Link link(sc, {}, {}, {}, 13);
	/* 4 keyframes/s with redundancy 3 use about half of 16 kbit/s. */
	link.periodMs = 250;
	ASSERT_TRUE(link.sender.start(baseParams(), tex, 0us).ok());
	link.run(0us, 20s);

	/* Every window of one second ending at a send: at most 2000 bytes, headers included. */
	const auto &log = link.sentLog;
	std::size_t worst = 0;
	for (std::size_t i = 0, j = 0; i < log.size(); i++) {
		static std::size_t sum = 0;
		if (i == 0)
			sum = 0;
		sum += log[i].second + kUdpIpv4HeaderSize;
		while (log[j].first + 1s <= log[i].first)
			sum -= log[j++].second + kUdpIpv4HeaderSize;
		worst = std::max(worst, sum);
	}
	EXPECT_LE(worst, 2000u);
	EXPECT_GT(worst, 1500u); /* and the budget is used */
	EXPECT_EQ(link.texture, tex);
	ASSERT_TRUE(link.receiver.stats().textureTime.has_value());
	/* 6000 bytes beside ~9 kbit/s of (noisy, redundant) keyframes; docs/protocol.md quotes these. */
	EXPECT_LT(*link.receiver.stats().textureTime, 15s);
	EXPECT_EQ(link.sender.stats().keyframesDropped, 0u);
	EXPECT_LT(link.sender.stats().maxKeyframeDelay, 150ms);
	RecordProperty("texture_ms", static_cast<int>(link.receiver.stats().textureTime->count() / 1000));
	RecordProperty("busiest_second_bytes", static_cast<int>(worst));
	RecordProperty("max_keyframe_delay_ms", static_cast<int>(link.sender.stats().maxKeyframeDelay.count() / 1000));
	EXPECT_GE(link.records.size() + 2, link.pushed.size());
	const auto &sent = link.sender.stats().sent;
	EXPECT_EQ(sent[MessageType::Keyframe].wireBytes,
		  sent[MessageType::Keyframe].bytes + kUdpIpv4HeaderSize * sent[MessageType::Keyframe].datagrams);
}

namespace {

struct HeldRun {
	std::size_t keyframeDatagrams = 0, keyframeWireBytes = 0, missing = 0, wakeupsInPast = 0;
	uint64_t lost = 0;
	SessionTime maxDelay{ 0 };
	bool lastArrived = false;
};

/* Keyframes every 60 ms (the paper's ~2-5 frame gaps at 30 fps) for 12 s through a lossy link. */
HeldRun runHeld(SessionTime maxDelay, double loss, uint32_t seed)
{
	SenderConfig sc = senderConfig(0x4e1d);
	sc.maxDelay = maxDelay;
	Link link(sc, {}, { loss, 0.02, 20ms }, { loss, 0.02, 20ms }, seed);
	link.periodMs = 60;
	EXPECT_TRUE(link.sender.start(baseParams(), makeTexture(4000, seed), 0us).ok());
	HeldRun r;
	SessionTime t = 0us;
	for (; t < 12s; t += 1ms) {
		if ((t.count() / 1000) % link.periodMs == 0) {
			KeyframeRecord rec = makeRecord(link.nextFrame, link.rng);
			link.nextFrame += 2;
			EXPECT_TRUE(link.sender.pushKeyframe(rec, t).ok());
			link.pushed[rec.frame] = rec;
		}
		link.step(t);
		r.wakeupsInPast += link.sender.nextWakeup() <= t;
	}
	/* The end of the input: what is still held goes before the BYE. */
	for (auto &o : link.sender.stop(t))
		link.downPipe.send(std::move(o.bytes), t);
	for (SessionTime e = t; e < t + 200ms; e += 1ms)
		link.step(e);
	for (const auto &[frame, rec] : link.pushed) {
		auto it = link.records.find(frame);
		if (it == link.records.end() || it->second != rec)
			r.missing += frame + 12 < link.nextFrame ? 1 : 0;
	}
	r.lastArrived = link.records.count(link.nextFrame - 2) > 0;
	const auto &kf = link.sender.stats().sent[MessageType::Keyframe];
	r.keyframeDatagrams = kf.datagrams;
	r.keyframeWireBytes = kf.wireBytes;
	r.lost = link.receiver.stats().keyframesLost;
	r.maxDelay = link.sender.stats().maxKeyframeDelay;
	return r;
}

} /* namespace */

TEST(SessionLink, KeyframesShareDatagramsWithinMaxDelay)
{
	const HeldRun alone = runHeld(0ms, 0.0, 41), held = runHeld(100ms, 0.0, 41);
	EXPECT_EQ(alone.missing, 0u);
	EXPECT_EQ(held.missing, 0u);
	EXPECT_TRUE(held.lastArrived);
	/* 60 ms apart, held up to 100 ms: two to a datagram. */
	EXPECT_LT(held.keyframeDatagrams, alone.keyframeDatagrams * 6 / 10);
	EXPECT_LT(held.keyframeWireBytes, alone.keyframeWireBytes * 9 / 10);
	EXPECT_LE(held.maxDelay, 100ms);
	EXPECT_EQ(held.wakeupsInPast, 0u);
	EXPECT_EQ(alone.wakeupsInPast, 0u);
	RecordProperty("keyframe_wire_bytes_alone", std::to_string(alone.keyframeWireBytes));
	RecordProperty("keyframe_wire_bytes_held", std::to_string(held.keyframeWireBytes));
}

TEST(SessionLink, AKeyframeWaitsUntilItsSendByAndNoLonger)
{
	/* maxDelay 0: only sendBy holds a record; the lookahead (5 frames at 30 fps) caps it. */
	SenderConfig sc = senderConfig(0x5e7d);
	Link link(sc, {}, {}, {}, 51);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(600, 52), 0us).ok());
	link.step(0us);
	const auto datagramsCarrying = [&](uint32_t frame) {
		std::size_t n = 0;
		for (const auto &[seq, frames] : link.newFrames)
			n += std::count(frames.begin(), frames.end(), frame) > 0;
		return n;
	};
	const auto at = [&](SessionTime t0, SessionTime t1) {
		for (SessionTime t = t0; t < t1; t += 1ms)
			link.step(t);
	};
	/* The first goes at once; the second waits for its sendBy; the third, due earlier, takes both along. */
	ASSERT_TRUE(link.sender.pushKeyframe(makeRecord(0, link.rng), 10ms, 10ms).ok());
	at(10ms, 20ms);
	EXPECT_EQ(datagramsCarrying(0), 1u);
	ASSERT_TRUE(link.sender.pushKeyframe(makeRecord(2, link.rng), 20ms, 150ms).ok());
	at(20ms, 60ms);
	ASSERT_TRUE(link.sender.pushKeyframe(makeRecord(4, link.rng), 60ms, 120ms).ok());
	at(60ms, 120ms);
	EXPECT_EQ(datagramsCarrying(2), 0u);
	EXPECT_GT(link.sender.nextWakeup(), 119ms);
	EXPECT_LE(link.sender.nextWakeup(), 120ms);
	at(120ms, 130ms);
	ASSERT_EQ(datagramsCarrying(2), 1u);
	EXPECT_EQ(datagramsCarrying(4), 1u);
	for (const auto &[seq, frames] : link.newFrames)
		if (std::count(frames.begin(), frames.end(), 2u))
			EXPECT_EQ(frames, (std::vector<uint32_t>{ 4, 2 }));
	/* A sendBy already past goes at the next poll; one far ahead waits only the lookahead's 5 frames. */
	ASSERT_TRUE(link.sender.pushKeyframe(makeRecord(6, link.rng), 300ms, 250ms).ok());
	at(300ms, 302ms);
	EXPECT_EQ(datagramsCarrying(6), 1u);
	ASSERT_TRUE(link.sender.pushKeyframe(makeRecord(8, link.rng), 400ms, 10s).ok());
	at(400ms, 566ms);
	EXPECT_EQ(datagramsCarrying(8), 0u);
	at(566ms, 568ms);
	EXPECT_EQ(datagramsCarrying(8), 1u);
	EXPECT_EQ(link.wakeupsNotAhead, 0);
	at(568ms, 700ms);
	for (uint32_t f : { 0u, 2u, 4u, 6u, 8u })
		EXPECT_TRUE(link.records.count(f)) << f;

	/* With maxDelay the cap is maxDelay plus the lookahead: due 10 + 50 + 166.7 ms. */
	sc.maxDelay = 50ms;
	Link held(sc, {}, {}, {}, 53);
	ASSERT_TRUE(held.sender.start(baseParams(), makeTexture(600, 54), 0us).ok());
	for (SessionTime t = 0us; t < 10ms; t += 1ms)
		held.step(t);
	ASSERT_TRUE(held.sender.pushKeyframe(makeRecord(3, held.rng), 10ms, 10s).ok());
	for (SessionTime t = 10ms; t < 400ms; t += 1ms) {
		held.step(t);
		const bool sent = !held.newFrames.empty();
		EXPECT_EQ(sent, t >= 227ms) << t.count();
		if (sent)
			break;
	}
}

TEST(SessionLink, HeldKeyframesSurviveTenPercentLoss)
{
	/* The redundancy is the new records of the datagrams before: a lost datagram's keyframes come with the next. */
	for (uint32_t seed : { 43u, 44u, 45u }) {
		const HeldRun r = runHeld(100ms, 0.10, seed);
		EXPECT_EQ(r.missing, 0u) << seed;
		EXPECT_EQ(r.lost, 0u) << seed;
		EXPECT_EQ(r.wakeupsInPast, 0u) << seed;
	}
}

TEST(SessionLink, NextWakeupIsAheadDuringRepeatedPassesToAGroup)
{
	/* Found in review: a repeat pass held back by the rate kept its start time as the wake-up, and the sender spun. */
	for (const SessionTime maxDelay : { 0ms, 100ms }) {
		SenderConfig sc = senderConfig(0x51ef);
		sc.maxKbps = 32;
		sc.groupDestination = true;
		sc.textureRepeat = 2s;
		sc.maxDelay = maxDelay;
		Link link(sc, {}, {}, {}, 31);
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 32), 0us).ok());
		std::size_t wakeupsInPast = 0;
		for (SessionTime t = 0us; t < 15s; t += 1ms) {
			if ((t.count() / 1000) % 150 == 0) {
				ASSERT_TRUE(link.sender.pushKeyframe(makeRecord(link.nextFrame, link.rng), t).ok());
				link.nextFrame += 3;
			}
			link.step(t);
			wakeupsInPast += link.sender.nextWakeup() <= t;
		}
		EXPECT_EQ(wakeupsInPast, 0u) << maxDelay.count();
		EXPECT_GE(link.sender.stats().texturePasses, 3u) << maxDelay.count();
	}
}

/* ---- wire format v2 (docs/protocol.md section 11) ------------------------- */

namespace {

struct FormCount {
	std::size_t longForm = 0, shortForm = 0, v1 = 0;
	SessionTime longestGapBetweenLong{ 0 };
};

/* Runs a link and tallies the header forms the sender used, after `from`. */
FormCount runCountingForms(Link &link, SessionTime t0, SessionTime t1, SessionTime from)
{
	FormCount c;
	SessionTime lastLong = from;
	for (SessionTime t = t0; t < t1; t += 1ms) {
		if ((t.count() / 1000) % link.periodMs == 0) {
			KeyframeRecord r = makeRecord(link.nextFrame, link.rng);
			link.nextFrame += 3;
			EXPECT_TRUE(link.sender.pushKeyframe(r, t).ok());
			link.pushed[r.frame] = r;
		}
		for (auto &o : link.sender.poll(t)) {
			auto d = decodeDatagram(o.bytes);
			EXPECT_TRUE(d.ok());
			if (d && t >= from) {
				if (d->header.version == kVersion)
					c.v1++;
				else if (d->header.shortForm())
					c.shortForm++;
				else {
					c.longForm++;
					c.longestGapBetweenLong = std::max(c.longestGapBetweenLong, t - lastLong);
					lastLong = t;
				}
			}
			if (!o.to || *o.to == link.receiverId)
				if (link.receiverOn)
					link.downPipe.send(std::move(o.bytes), t);
		}
		for (auto &bytes : link.downPipe.arrived(t))
			link.take(link.receiver.onDatagram(kSender, bytes, t));
		ReceiverPoll p = link.receiver.poll(t);
		link.take(std::move(p.events));
		for (auto &o : p.send)
			link.upPipe.send(std::move(o.bytes), t);
		for (auto &bytes : link.upPipe.arrived(t))
			link.sender.onDatagram(link.receiverId, bytes, t);
	}
	return c;
}

/* The parts of the KEYFRAME bytes add up to them, and redundancy is there. */
void expectPartsAddUp(const SenderStats &s)
{
	const auto &k = s.keyframeParts;
	const TypeCounters &kf = s.sent.byType[static_cast<int>(MessageType::Keyframe)];
	EXPECT_EQ(k.header + k.fixed + k.newRecords + k.redundant, kf.bytes);
	EXPECT_GT(k.newRecords, 0u);
	EXPECT_GT(k.redundant, 0u);
}

} /* namespace */

TEST(SessionLinkV2, ShortHeadersOnceEstablishedLongOnesEverySecond)
{
	SenderConfig sc = senderConfig(0x2a2a0001);
	/* Across the 16-bit wrap of the sequence, and then the 32-bit one. */
	sc.initialSequence = 0xffffff80;
	sc.maxDelay = 100ms;
	Link link(sc, {}, { 0.10, 0.05, 20ms }, { 0.10, 0, 0ms }, 41);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(6000, 42), 0us).ok());
	const FormCount c = runCountingForms(link, 0us, 12s, 4s);
	EXPECT_EQ(c.v1, 0u);
	/* Here SESSION repeats every second and keyframes share datagrams (5 a second): the rest is short. */
	EXPECT_GE(c.shortForm, 4 * c.longForm) << c.longForm;
	/* At least one long header a second (plus the 20 ms of jitter and a poll step). */
	EXPECT_LE(c.longestGapBetweenLong, 1100ms);
	EXPECT_EQ(link.receiver.params().maxDelayMs, 100);
	EXPECT_EQ(link.receiver.stats().unknownTag, 0u);
	expectPartsAddUp(link.sender.stats());
	/* Mostly short headers: under 9 bytes a datagram on average (7 short, 11 long). */
	const auto &kp = link.sender.stats().keyframeParts;
	EXPECT_LT(kp.header, 9 * link.sender.stats().sent.byType[static_cast<int>(MessageType::Keyframe)].datagrams);
	EXPECT_EQ(link.receiver.stats().keyframesLost, 0u);
	std::size_t missing = 0;
	for (const auto &[frame, rec] : link.pushed) {
		auto it = link.records.find(frame);
		if (it == link.records.end())
			missing += frame + 12 < link.nextFrame ? 1 : 0;
		else
			EXPECT_EQ(it->second, rec);
	}
	EXPECT_EQ(missing, 0u);
}

TEST(SessionLinkV2, LateJoinerAsksWithTheTagAndGetsTheSession)
{
	SenderConfig sc = senderConfig(0x2a2a0002);
	/* No repeat would come for half a minute: only the late joiner's short REQUEST brings it. */
	sc.sessionRepeat = 30s;
	sc.sessionRepeatHandshaken = 30s;
	sc.heartbeatInterval = 0s;
	sc.longHeaderInterval = 30s;
	Link link(sc, {}, {}, {}, 43);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 44), 0us).ok());
	link.receiverOn = false;
	link.run(0us, 5s);
	link.receiverOn = true;
	const uint64_t requestsBefore = link.receiver.stats().requestsSent;
	SessionTime joined = 0us;
	for (SessionTime t = 5s; t < 8s && joined == 0us; t += 1ms) {
		link.run(t, t + 1ms);
		if (link.receiver.active())
			joined = t;
	}
	ASSERT_TRUE(link.receiver.active());
	EXPECT_LT(joined - 5s, 300ms);
	EXPECT_GT(link.receiver.stats().unknownTag, 0u);
	EXPECT_GT(link.receiver.stats().requestsSent, requestsBefore);
	EXPECT_GT(link.sender.stats().refused, 0u);
}

TEST(SessionLinkV2, ShortDatagramsOfAnotherTagOrAddressAreCountedNotTaken)
{
	SenderConfig sc = senderConfig(0x2a2a0003);
	sc.longHeaderStart = 0s;
	Link link(sc, {}, {}, {}, 45);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 46), 0us).ok());
	link.run(0us, 2s);
	ASSERT_TRUE(link.receiver.active());
	const auto records = link.records;
	KeyframeMessage m;
	m.records.push_back(codeIntra(makeRecord(link.nextFrame + 3, link.rng)));
	/* The live tag from another address, and another tag from the sender's. */
	const DatagramHeader wrongTag{ 0, 0x2a2a0003 ^ 0x1, 0, kVersion2 };
	const DatagramHeader liveTag{ 0, 0x2a2a0003, 0, kVersion2 };
	const auto a = encodeDatagram(wrongTag, Message{ m });
	const auto b = encodeDatagram(liveTag, Message{ m });
	ASSERT_TRUE(a.ok() && b.ok());
	const uint64_t before = link.receiver.stats().unknownTag;
	link.take(link.receiver.onDatagram(kSender, *a, 2s));
	link.take(link.receiver.onDatagram(kSender + 7, *b, 2s));
	EXPECT_EQ(link.receiver.stats().unknownTag, before + 2);
	EXPECT_EQ(link.records, records);
}

TEST(SessionLinkV2, VersionOneStillWorksEndToEnd)
{
	SenderConfig sc = senderConfig(0x2a2a0004);
	sc.wireVersion = kVersion;
	sc.maxDelay = 100ms;
	Link link(sc, {}, { 0.10, 0.05, 20ms }, { 0.10, 0, 0ms }, 47);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(6000, 48), 0us).ok());
	const FormCount c = runCountingForms(link, 0us, 6s, 0us);
	EXPECT_EQ(c.longForm + c.shortForm, 0u);
	EXPECT_GT(c.v1, 0u);
	/* v1's SESSION cannot say it: receivers must be told (--jitter-ms). */
	EXPECT_EQ(link.receiver.params().maxDelayMs, 0);
	EXPECT_EQ(link.receiver.stats().keyframesLost, 0u);
	expectPartsAddUp(link.sender.stats());
	EXPECT_EQ(link.sender.stats().keyframeParts.header,
		  kOverhead * link.sender.stats().sent.byType[static_cast<int>(MessageType::Keyframe)].datagrams);
}

/*
 * Found in review: one datagram 1025-4096 sequence numbers ahead, from the
 * sender's address, moved the window past the real stream, which then came
 * in as tooOld for minutes. A jump is taken only within the window's reach.
 */
TEST(SessionLinkV2, ADatagramFarAheadDoesNotLeaveTheStreamBehind)
{
	for (const uint32_t jump : { 1025u, 2000u, 4000u, 0x7fffu }) {
		SCOPED_TRACE(jump);
		SenderConfig sc = senderConfig(0x2a2a0005);
		sc.longHeaderStart = 0s;
		Link link(sc, {}, {}, {}, 49);
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 50), 0us).ok());
		link.run(0us, 2s);
		ASSERT_TRUE(link.receiver.active());
		Heartbeat h;
		h.role = PeerRole::Sender;
		/* Both forms: a v1 one with the full id, and v2's short one cannot be a HEARTBEAT. */
		const auto forged = encodeDatagram({ 0, sc.sessionId, link.newestSent + jump }, Message{ h });
		ASSERT_TRUE(forged.ok());
		link.take(link.receiver.onDatagram(kSender, *forged, 2s));
		const std::size_t before = link.records.size();
		link.run(2s, 4s);
		EXPECT_GE(link.records.size(), before + 18);
		EXPECT_EQ(link.receiver.stats().tooOld, 0u);
		EXPECT_GE(link.receiver.stats().tooFar, 1u);
	}
}

/* ---- sequence repair (docs/protocol.md 11.15) ---------------------------- */

namespace {

/* Every keyframe pushed arrived bit-exact, but those of the last 6 frames (in flight). */
std::size_t missingKeyframes(const Link &link)
{
	std::size_t missing = 0;
	for (const auto &[frame, rec] : link.pushed) {
		auto it = link.records.find(frame);
		if (it == link.records.end()) {
			missing += frame + 6 < link.nextFrame ? 1 : 0;
			continue;
		}
		EXPECT_EQ(it->second, rec) << "frame " << frame;
	}
	return missing;
}

} /* namespace */

/*
 * 1% loss each way: too little to raise redundancy, so the sender sends
 * one record per datagram, and each keyframe lost on the way comes back
 * on a NACK of its sequence number. Failed before there was a repair:
 * the predictive chain broke at every loss until an intra keyframe.
 */
TEST(SessionLinkV2, OneRecordPerDatagramAndLostKeyframesComeBackOnNack)
{
	Link link(senderConfig(0x5e01), {}, { 0.01, 0, 0ms }, { 0.01, 0, 0ms }, 41);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 42), 0us).ok());
	link.run(0us, 60s);
	EXPECT_EQ(link.sender.stats().redundancy, 1u);
	EXPECT_EQ(missingKeyframes(link), 0u);
	EXPECT_EQ(link.receiver.stats().keyframesLost, 0u);
	EXPECT_GT(link.receiver.stats().sequenceNacks, 0u);
	EXPECT_GT(link.receiver.stats().keyframesRepaired, 0u);
	EXPECT_GT(link.sender.stats().sequenceRepairs, 0u);
	EXPECT_EQ(link.receiver.stats().sequenceRepairsAbandoned, 0u);
	/* Fewer records went than at two per datagram: the copies are gone but for repairs. */

}

/*
 * Periodic intra records are for receivers that cannot ask: while the
 * receiver repairs by sequence and reports little loss they come 256
 * records apart, and every keyframe still arrives; a receiver that does
 * not repair, or reports 2% loss or more, gets them every 32.
 */
TEST(SessionLinkV2, PeriodicIntraRecordsStretchWhileEveryReceiverRepairs)
{
	std::size_t stretched = 0;
	{
		Link link(senderConfig(0x5e11), {}, { 0.01, 0, 0ms }, { 0.01, 0, 0ms }, 45);
		link.sender.setDestination(link.receiverId);
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 46), 0us).ok());
		link.run(0us, 30s);
		EXPECT_EQ(link.sender.stats().intraPeriod, 256u);
		EXPECT_EQ(missingKeyframes(link), 0u);
		EXPECT_EQ(link.receiver.stats().keyframesLost, 0u);
		stretched = link.intraCarried;
		/* 30 s of keyframes every 3 frames at 30 fps: 300 records, so 2 intra ones (and any REQUESTed). */
		EXPECT_LE(stretched, 4u);
		/* A restarted session knows no peer yet: back to every 32. */
		link.sender.stop(30s);
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 46), 30s).ok());
		EXPECT_EQ(link.sender.stats().intraPeriod, 32u);
	}
	{
		ReceiverConfig rc;
		rc.sequenceRepair = false;
		Link link(senderConfig(0x5e12), rc, { 0.01, 0, 0ms }, { 0.01, 0, 0ms }, 45);
		link.sender.setDestination(link.receiverId);
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 46), 0us).ok());
		link.run(0us, 30s);
		EXPECT_EQ(link.sender.stats().intraPeriod, 32u);
		EXPECT_GE(link.intraCarried, 9u);
		EXPECT_GT(link.intraCarried, stretched + 4);
	}
	{
		Link link(senderConfig(0x5e13), {}, { 0.10, 0, 0ms }, { 0.10, 0, 0ms }, 45);
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 46), 0us).ok());
		link.run(0us, 30s);
		EXPECT_EQ(link.sender.stats().intraPeriod, 32u);
		EXPECT_EQ(missingKeyframes(link), 0u);
	}
	{
		SenderConfig sc = senderConfig(0x5e14);
		sc.intraPeriodRepaired = 0;
		Link link(sc, {}, {}, {}, 45);
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 46), 0us).ok());
		link.run(0us, 10s);
		EXPECT_EQ(link.sender.stats().intraPeriod, 32u);
	}
	{
		/* To a group: members that cannot report are invisible, so no report stretches the period. */
		SenderConfig sc = senderConfig(0x5e16);
		sc.groupDestination = true;
		Link link(sc, {}, {}, {}, 45);
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 46), 0us).ok());
		link.run(0us, 10s);
		EXPECT_GT(link.sender.stats().handshakenPeers, 0u);
		EXPECT_EQ(link.sender.stats().intraPeriod, 32u);
	}
	{
		/* The receiver that repairs is not the destination, which says nothing: it gets every 32nd. */
		Link link(senderConfig(0x5e15), {}, {}, {}, 45);
		link.sender.setDestination(PeerId{ 0x7777 });
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 46), 0us).ok());
		link.run(0us, 10s);
		EXPECT_GT(link.sender.stats().handshakenPeers, 0u);
		EXPECT_EQ(link.sender.stats().intraPeriod, 32u);
	}
}

/*
 * One record per datagram, pinned, through 10% loss down and up, reordering
 * and duplicates: repairs alone bring every keyframe (a repair or its NACK
 * lost is asked for again).
 */
TEST(SessionLinkV2, RepairsAloneCarryTenPercentLoss)
{
	SenderConfig sc = senderConfig(0x5e02);
	sc.redundancy = 1;
	sc.adaptiveRedundancy = false;
	Link link(sc, {}, { 0.10, 0.02, 10ms }, { 0.10, 0, 0ms }, 43);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 44), 0us).ok());
	link.run(0us, 40s);
	EXPECT_EQ(missingKeyframes(link), 0u);
	EXPECT_EQ(link.receiver.stats().keyframesLost, 0u);
	EXPECT_GT(link.receiver.stats().keyframesRepaired, 30u);

	/* A number is NACKed again only while nothing answered it: not three times for each. */
	EXPECT_LT(link.sender.stats().sequenceRepairs, link.receiver.stats().keyframesRepaired * 2);
}

/* Without the receiver's NACKs a pinned single record loses keyframes: the test above measures something. */
TEST(SessionLinkV2, WithoutRepairsOneRecordLosesKeyframes)
{
	SenderConfig sc = senderConfig(0x5e03);
	sc.redundancy = 1;
	sc.adaptiveRedundancy = false;
	ReceiverConfig rc;
	rc.sequenceRepair = false;
	Link link(sc, rc, { 0.10, 0.02, 10ms }, { 0.10, 0, 0ms }, 43);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 44), 0us).ok());
	link.run(0us, 40s);
	EXPECT_GT(missingKeyframes(link), 10u);
	EXPECT_EQ(link.sender.stats().sequenceRepairs, 0u);
}

/*
 * A keyframe lost while the handshake is still going (a slow return path)
 * is NACKed once it is done and comes back, and with it every record that
 * was waiting for it as a reference. CI caught the receiver forgetting such
 * losses: the chain then waited for an intra record that came too late.
 */
TEST(SessionLinkV2, AKeyframeLostBeforeTheHandshakeIsRepairedAfterIt)
{
	SenderConfig sc = senderConfig(0x5e04);
	sc.redundancy = 1;
	sc.adaptiveRedundancy = false;
	Link link(sc, {}, { 0, 0, 0ms }, { 0, 0, 0ms, 500ms }, 45);
	/* Its first copy only: the repair must get through. */
	link.dropDown = [dropped = false](const std::vector<uint8_t> &bytes) mutable {
		auto d = decodeDatagram(bytes);
		const bool first = !dropped && d && std::holds_alternative<KeyframeMessage>(d->message) &&
				   std::get<KeyframeMessage>(d->message).records.front().frame == 3;
		dropped = dropped || first;
		return first;
	};
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 46), 0us).ok());
	link.run(0us, 400ms);
	/* Lost, and the receiver cannot ask yet: the sender has not handshaken it. */
	ASSERT_TRUE(link.pushed.count(3));
	EXPECT_FALSE(link.records.count(3));
	EXPECT_EQ(link.sender.stats().handshakes, 0u);
	link.run(400ms, 10s);
	EXPECT_EQ(link.sender.stats().handshakes, 1u);
	EXPECT_EQ(missingKeyframes(link), 0u);
	EXPECT_TRUE(link.records.count(3));
	EXPECT_EQ(link.records[3], link.pushed[3]);
	EXPECT_GT(link.receiver.stats().keyframesRepaired, 0u);
	EXPECT_EQ(link.receiver.stats().sequenceRepairsAbandoned, 0u);
	EXPECT_EQ(link.receiver.stats().keyframesLost, 0u);
}

/*
 * A lost keyframe that nothing names yet, whose repair is lost too: when the
 * next records resolve, its number goes quiet rather than away, and the
 * record that finally names it (here late, reordered) wakes it. Found in CI
 * under TSan: forgotten, the number was never asked for again, and the
 * chain waited for an intra record.
 */
TEST(SessionLinkV2, ALostRepairIsAskedForAgainWhenItsFrameIsNamedLate)
{
	SenderConfig sc = senderConfig(0x5e05);
	sc.redundancy = 1;
	sc.adaptiveRedundancy = false;
	/* 0 intra, 3 from 0, 6 from 3, 9 intra, 12 from 9, ...: 9 and 12 resolve without naming 3. */
	sc.intraPeriod = 3;
	sc.intraPeriodRepaired = 0;
	Link link(sc, {}, { 0, 0, 0ms }, { 0, 0, 0ms }, 47);
	auto carries = [](const std::vector<uint8_t> &bytes, uint32_t frame) {
		auto d = decodeDatagram(bytes);
		if (!d || !std::holds_alternative<KeyframeMessage>(d->message))
			return false;
		const auto &records = std::get<KeyframeMessage>(d->message).records;
		return std::any_of(records.begin(), records.end(), [&](const CodedKeyframe &c) { return c.frame == frame; });
	};
	/* Frame 3's first copy and its first repair are lost; frame 6's first copy comes 800 ms late. */
	link.dropDown = [&, copies = 0](const std::vector<uint8_t> &bytes) mutable {
		return carries(bytes, 3) && ++copies <= 2;
	};
	link.delayDown = [&, first = true](const std::vector<uint8_t> &bytes) mutable {
		const bool late = first && carries(bytes, 6);
		first = first && !late;
		return late ? SessionTime{ 800ms } : SessionTime{ 0 };
	};
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 48), 0us).ok());
	/* The handshake first: keyframes from 2 s on (frame 3 at 2.1 s, 6 at 2.2 s, arriving at 3.0 s). */
	link.run(0us, 2s, false);
	ASSERT_EQ(link.sender.stats().handshakes, 1u);
	link.run(2s, 2500ms);
	/* Frame 3's number was NACKed and repaired (the repair lost), then went quiet: asked for no more. */
	const uint64_t nacked = link.receiver.stats().sequenceNacks;
	EXPECT_GE(nacked, 1u);
	EXPECT_FALSE(link.records.count(3));
	link.run(2500ms, 2950ms);
	EXPECT_EQ(link.receiver.stats().sequenceNacks, nacked);
	EXPECT_GT(link.receiver.nextWakeup(), 2949ms);	/* quiet numbers ask for no wake-up */
	/* Frame 6 names it: woken, asked for again, repaired. */
	link.run(2950ms, 10s);
	EXPECT_GT(link.receiver.stats().sequenceNacks, nacked);
	EXPECT_EQ(missingKeyframes(link), 0u);
	ASSERT_TRUE(link.pushed.count(3) && link.pushed.count(6));
	EXPECT_TRUE(link.records.count(3));
	EXPECT_TRUE(link.records.count(6));
	EXPECT_EQ(link.receiver.stats().sequenceRepairsAbandoned, 0u);
	EXPECT_GE(link.sender.stats().sequenceRepairs, 2u);
}

/*
 * A quiet number is not kept for ever: once sequenceRepairWait has passed
 * since its last NACK it has left the list, and a record that names its
 * frame later asks for an intra record instead of NACKing it again.
 */
TEST(SessionLinkV2, AQuietNumberLeavesAndALaterNamingAsksForIntra)
{
	SenderConfig sc = senderConfig(0x5e06);
	sc.redundancy = 1;
	sc.adaptiveRedundancy = false;
	sc.intraPeriod = 3;
	sc.intraPeriodRepaired = 0;
	Link link(sc, {}, { 0, 0, 0ms }, { 0, 0, 0ms }, 49);
	auto carries = [](const std::vector<uint8_t> &bytes, uint32_t frame) {
		auto d = decodeDatagram(bytes);
		if (!d || !std::holds_alternative<KeyframeMessage>(d->message))
			return false;
		const auto &records = std::get<KeyframeMessage>(d->message).records;
		return std::any_of(records.begin(), records.end(), [&](const CodedKeyframe &c) { return c.frame == frame; });
	};
	/* Frame 3's first copy and first repair are lost; frame 6's repairs too, and its first copy comes 2.5 s late. */
	link.dropDown = [&, copies3 = 0, copies6 = 0](const std::vector<uint8_t> &bytes) mutable {
		if (carries(bytes, 3))
			return ++copies3 <= 2;
		return carries(bytes, 6) && ++copies6 >= 2;
	};
	link.delayDown = [&, first = true](const std::vector<uint8_t> &bytes) mutable {
		const bool late = first && carries(bytes, 6);
		first = first && !late;
		return late ? SessionTime{ 2500ms } : SessionTime{ 0 };
	};
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 50), 0us).ok());
	link.run(0us, 2s, false);
	ASSERT_EQ(link.sender.stats().handshakes, 1u);
	/* Frame 6 goes at 2.2 s and arrives at 4.7 s; frame 3's number is quiet from about 2.3 s. */
	link.run(2s, 4600ms);
	ASSERT_FALSE(link.records.count(3));
	ASSERT_FALSE(link.records.count(6));
	const uint64_t nacked = link.receiver.stats().sequenceNacks;
	const uint64_t requests = link.receiver.stats().requestsSent;
	const uint64_t missing = link.receiver.stats().missingReference;
	link.run(4600ms, 6s);
	EXPECT_GT(link.receiver.stats().missingReference, missing) << "frame 6's late copy named frame 3";
	EXPECT_EQ(link.receiver.stats().sequenceNacks, nacked) << "frame 3's number had left the list";
	EXPECT_GT(link.receiver.stats().requestsSent, requests) << "an intra record asked for instead";
}

/*
 * A late copy of frames delivered already, whose reference has left the
 * decoder's history, is a duplicate: it asks for no intra record and NACKs
 * nothing.
 */
TEST(SessionLinkV2, ALateCopyOfDeliveredFramesAsksForNothing)
{
	SenderConfig sc = senderConfig(0x5e07);
	sc.redundancy = 1;
	sc.adaptiveRedundancy = false;
	sc.intraPeriod = 3;
	sc.intraPeriodRepaired = 0;
	Link link(sc, {}, { 0, 0, 0ms }, { 0, 0, 0ms }, 51);
	auto carries = [](const std::vector<uint8_t> &bytes, uint32_t frame) {
		auto d = decodeDatagram(bytes);
		if (!d || !std::holds_alternative<KeyframeMessage>(d->message))
			return false;
		const auto &records = std::get<KeyframeMessage>(d->message).records;
		return std::any_of(records.begin(), records.end(), [&](const CodedKeyframe &c) { return c.frame == frame; });
	};
	/* Frame 6's first copy comes 3 s late; its sequence repair delivers it long before. */
	link.delayDown = [&, first = true](const std::vector<uint8_t> &bytes) mutable {
		const bool late = first && carries(bytes, 6);
		first = first && !late;
		return late ? SessionTime{ 3s } : SessionTime{ 0 };
	};
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 52), 0us).ok());
	link.run(0us, 2s, false);
	ASSERT_EQ(link.sender.stats().handshakes, 1u);
	link.run(2s, 5100ms);
	ASSERT_TRUE(link.records.count(6)) << "repaired";
	const ReceiverStats before = link.receiver.stats();
	link.run(5100ms, 6s);
	const ReceiverStats &after = link.receiver.stats();
	EXPECT_GT(after.missingReference, before.missingReference) << "its reference had left the history";
	EXPECT_GT(after.duplicates, before.duplicates);
	EXPECT_EQ(after.requestsSent, before.requestsSent);
	EXPECT_EQ(after.sequenceNacks, before.sequenceNacks);
	EXPECT_EQ(missingKeyframes(link), 0u);
}

/*
 * What a sequence NACK can make the sender do: resend the records of its
 * own recent KEYFRAME datagrams, to a handshaken peer, a few times each.
 */
TEST(SessionLinkV2, SequenceNacksAreBoundedAndOnlyForHandshakenPeers)
{
	Link link(senderConfig(0x5e04), {}, {}, {}, 45);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 46), 0us).ok());
	link.run(0us, 4s);
	ASSERT_GE(link.sender.stats().handshakenPeers, 1u);
	ASSERT_GE(link.keyframeSequences.size(), 10u);
	const uint32_t session = 0x5e04;
	auto nack = [&](PeerId from, uint32_t base, std::vector<NackRange> ranges, SessionTime now) {
		auto bytes = encodeDatagram(DatagramHeader{ kFlagLong, session, 1000, kVersion2 },
					    Message{ Nack{ static_cast<uint16_t>(base & 0xffff), std::move(ranges), kNackSequence } });
		ASSERT_TRUE(bytes.ok());
		link.sender.onDatagram(from, *bytes, now);
	};
	auto repairsTo = [&](PeerId to, SessionTime now, std::size_t &records) {
		std::size_t datagrams = 0;
		for (auto &o : link.sender.poll(now)) {
			auto d = decodeDatagram(o.bytes);
			if (o.to == to && d && std::holds_alternative<KeyframeMessage>(d->message)) {
				datagrams++;
				records += std::get<KeyframeMessage>(d->message).records.size();
			}
		}
		return datagrams;
	};
	/* A stranger: refused, nothing sent. */
	const uint64_t refused = link.sender.stats().refused;
	nack(77, link.keyframeSequences[5], { { 0, 1 } }, 4s);
	std::size_t records = 0;
	EXPECT_EQ(repairsTo(77, 4s, records), 0u);
	EXPECT_EQ(link.sender.stats().refused, refused + 1);

	/* The receiver, for one keyframe datagram and the 9 after it (not all keyframes): one datagram back. */
	const uint32_t first = link.keyframeSequences[link.keyframeSequences.size() - 6];
	const uint64_t unknown = link.sender.stats().sequenceRepairsUnknown;
	nack(kReceiver, first, { { 0, 10 } }, 4s);
	records = 0;
	EXPECT_EQ(repairsTo(kReceiver, 4s, records), 1u);
	EXPECT_GE(records, 1u);
	EXPECT_LE(records, kMaxRecords);
	EXPECT_GT(link.sender.stats().sequenceRepairsUnknown, unknown);
	/* Asked again while queued: once. Five times each at most, however often it asks. */
	for (int i = 0; i < 3; i++)
		nack(kReceiver, first, { { 0, 1 } }, 4s);
	records = 0;
	EXPECT_EQ(repairsTo(kReceiver, 4s, records), 1u);
	std::size_t again = 0;
	for (int i = 0; i < 6; i++) {
		nack(kReceiver, first, { { 0, 1 } }, 4s);
		again += repairsTo(kReceiver, 4s, records);
	}
	EXPECT_EQ(again, 3u);
	EXPECT_EQ(link.sender.stats().sequenceRepairsCapped, 3u);
	/* A datagram long gone from the history (or never sent) is nothing to repair. */
	nack(kReceiver, link.keyframeSequences.front() - 40000, { { 0, 3 } }, 4s + 2ms);
	records = 0;
	EXPECT_EQ(repairsTo(kReceiver, 4s + 2ms, records), 0u);
}

/*
 * A thin link and intra records of ~240 bytes: one NACK naming 8 keyframe
 * datagrams needs several repair datagrams, and the rate limit stops the
 * run midway. Each record still goes once, and all of them go. Failed
 * before (found in review): the records sent one by one were sent again
 * from the first at every poll, without end, and the later ones never.
 */
TEST(SessionLinkV2, RepairsStoppedByTheRateLimitGoOnWhereTheyStopped)
{
	SenderConfig sc = senderConfig(0x5e05);
	sc.intraPeriod = 1;
	sc.intraPeriodRepaired = 0;
	sc.maxKbps = 20;
	Link link(sc, {}, {}, {}, 47);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 48), 0us).ok());
	std::mt19937 rng(5);
	for (SessionTime t = 0us; t < 10s; t += 1ms) {
		if ((t.count() / 1000) % 100 == 0) {
			KeyframeRecord r;
			r.frame = link.nextFrame;
			link.nextFrame += 3;
			for (int i = 0; i < 140; i++)
				r.coords.push_back(static_cast<int32_t>(rng() % 4000));
			ASSERT_TRUE(link.sender.pushKeyframe(r, t).ok());
		}
		link.step(t);
	}
	ASSERT_GE(link.sender.stats().handshakenPeers, 1u);
	const std::size_t n = link.keyframeSequences.size();
	ASSERT_GE(n, 20u);
	const uint32_t first = link.keyframeSequences[n - 8], last = link.keyframeSequences[n - 1];
	auto bytes = encodeDatagram(DatagramHeader{ kFlagLong, 0x5e05, 1000, kVersion2 },
				    Message{ Nack{ static_cast<uint16_t>(first & 0xffff),
						   { { 0, static_cast<uint16_t>(last - first + 1) } }, kNackSequence } });
	ASSERT_TRUE(bytes.ok());
	link.sender.onDatagram(kReceiver, *bytes, 10s);
	std::map<uint32_t, int> times;
	std::size_t datagrams = 0;
	for (SessionTime t = 10s; t < 16s; t += 1ms)
		for (auto &o : link.sender.poll(t)) {
			auto d = decodeDatagram(o.bytes);
			if (o.to == kReceiver && d && std::holds_alternative<KeyframeMessage>(d->message)) {
				datagrams++;
				for (const CodedKeyframe &c : std::get<KeyframeMessage>(d->message).records)
					if (c.frame != link.sender.params().baseFrame)	/* its own repeats, to a peer that asked for SESSION */
						times[c.frame]++;
			}
		}
	std::size_t expected = 0;
	for (std::size_t i = n - 8; i < n; i++)
		expected += link.newFrames[link.keyframeSequences[i]].size();
	EXPECT_GE(expected, 8u);
	EXPECT_EQ(times.size(), expected);
	EXPECT_GE(datagrams, 2u);
	for (const auto &[frame, count] : times)
		EXPECT_EQ(count, 1) << "frame " << frame;
}

/*
 * A NACK naming 2^16 numbers costs the history times its ranges, and counts
 * the numbers it named that are no kept KEYFRAME datagram (found in review:
 * each number was looked up, 1.5 ms a NACK).
 */
TEST(SessionLinkV2, AWideSequenceNackIsCountedNotWalked)
{
	Link link(senderConfig(0x5e06), {}, {}, {}, 49);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 50), 0us).ok());
	link.run(0us, 4s);
	ASSERT_GE(link.sender.stats().handshakenPeers, 1u);
	std::vector<NackRange> ranges;
	for (uint32_t i = 0; i < kMaxNackRanges; i++)
		ranges.push_back({ static_cast<uint16_t>(i * 2048), 2047 });
	const uint32_t base = link.newestSent - 0xfff0;
	auto bytes = encodeDatagram(DatagramHeader{ kFlagLong, 0x5e06, 1000, kVersion2 },
				    Message{ Nack{ static_cast<uint16_t>(base & 0xffff), ranges, kNackSequence } });
	ASSERT_TRUE(bytes.ok());
	const uint64_t unknown = link.sender.stats().sequenceRepairsUnknown;
	link.sender.onDatagram(kReceiver, *bytes, 4s);
	/* Everything kept (64 datagrams at most) is in some range or not: the rest is counted, once each. */
	const uint64_t counted = link.sender.stats().sequenceRepairsUnknown - unknown;
	EXPECT_GE(counted, 32u * 2047 - 64);
	EXPECT_LE(counted, 32u * 2047);
}

/*
 * A repair of a keyframe that left the decoder's history (16 records) is
 * not delivered a second time: each frame once per session (the Link's
 * take() checks it). Failed before (found in review).
 */
TEST(SessionLinkV2, ARepairOfAnOldKeyframeIsNotDeliveredAgain)
{
	/* Intra records: an old one resolves without its reference, as the base frame's and every 32nd do. */
	SenderConfig sc = senderConfig(0x5e07);
	sc.intraPeriod = 1;
	sc.intraPeriodRepaired = 0;
	Link link(sc, {}, {}, {}, 51);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 52), 0us).ok());
	link.run(0us, 8s);
	const std::size_t n = link.keyframeSequences.size();
	ASSERT_GE(n, 60u);
	const uint64_t duplicates = link.receiver.stats().duplicates;
	const std::size_t delivered = link.records.size();
	/* The receiver's NACK, as if it had lost one of 40 keyframe datagrams back. */
	const uint32_t old = link.keyframeSequences[n - 40];
	auto bytes = encodeDatagram(DatagramHeader{ kFlagLong, 0x5e07, 1000, kVersion2 },
				    Message{ Nack{ static_cast<uint16_t>(old & 0xffff), { { 0, 1 } }, kNackSequence } });
	ASSERT_TRUE(bytes.ok());
	link.sender.onDatagram(kReceiver, *bytes, 8s);
	link.run(8s, 9s, false);
	EXPECT_EQ(link.sender.stats().sequenceRepairs, 1u);
	EXPECT_EQ(link.records.size(), delivered);
	EXPECT_GT(link.receiver.stats().duplicates, duplicates);
}

/*
 * Forged by whoever can send as the sender (plain mode, its address): one
 * KEYFRAME after a gap, with an intra record of a frame older than every
 * frame remembered as delivered and a record whose reference never came.
 * Found in review: the old record resolved, left the decoder's history and
 * was "delivered" again at every pass of the waiting ones, without end.
 * Now it is a duplicate, the waiting one waits, and the stream goes on.
 */
TEST(SessionLinkV2, AnOldRecordBesideAMissingReferenceDoesNotLoopTheReceiver)
{
	Link link(senderConfig(0x5e08), {}, {}, {}, 53);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(3000, 54), 0us).ok());
	link.run(0us, 106s);
	ASSERT_GT(link.records.size(), 1030u);
	const std::size_t delivered = link.records.size();
	const uint64_t duplicates = link.receiver.stats().duplicates;
	std::mt19937 rng(55);
	const KeyframeRecord old = makeRecord(3, rng);
	const KeyframeRecord missing = makeRecord(link.nextFrame + 3, rng);
	const KeyframeRecord next = makeRecord(link.nextFrame + 6, rng);
	KeyframeMessage m{ kSchemeDlib68Iris2Points, { codePredictive(next, missing), codeIntra(old) } };
	/* Two ahead of the newest: the number between is given up on and NACKed. */
	auto bytes = encodeDatagram(DatagramHeader{ kFlagLong, 0x5e08, link.newestSent + 2, kVersion2 }, Message{ m });
	ASSERT_TRUE(bytes.ok());
	link.take(link.receiver.onDatagram(kSender, *bytes, 106s));
	link.run(106s, 106s + 50ms, false);
	EXPECT_EQ(link.records.size(), delivered);
	EXPECT_GT(link.receiver.stats().duplicates, duplicates);
	EXPECT_EQ(link.records.count(3), 1u);
	link.run(106s + 50ms, 109s);
	EXPECT_GT(link.records.size(), delivered);
}

/* A layered texture (docs/protocol.md 11.16) on a 4 kbit/s link: the coarse layer first, in about a second. */
TEST(SessionLinkV2, TheCoarseLayerArrivesFirstOnAThinLink)
{
	SenderConfig sc = senderConfig(0xc0a5e);
	sc.wireVersion = kVersion2;
	sc.maxKbps = 4;
	sc.keyframeShare = 0.5; /* as the daemon's below 12 kbit/s (sender::linkBudget) */
	sc.redundancy = 1;
	sc.sessionRepeatHandshaken = 30s; /* as the daemon's to a unicast destination */
	const auto tex = makeTexture(4000, 9);
	SessionParams p = baseParams();
	p.textureLayers = 2;
	p.layerEnd[0] = 500;
	p.layerCrc[0] = crc32c(std::span<const uint8_t>(tex).first(500));
	p.cropX = 64;
	p.cropY = 32;
	p.cropWidth = 384;
	p.cropHeight = 448;
	/* In order: a fragment ahead of the SESSION is dropped, and its repair waits for the NACK. */
	Link link(sc, {}, {}, {}, 3);
	ASSERT_TRUE(link.sender.start(p, tex, 0us).ok());
	link.sender.setDestination(link.receiverId);
	/* As the daemon: a capture clock, whose report waits behind the coarse layer too. */
	link.sender.setCaptureClock(0, 1'700'000'000'000'000ull);
	/* A keyframe a second: what 4 kbit/s carries beside a texture (the real stream needs the budget knob). */
	link.periodMs = 1000;
	link.run(0us, 40s);

	ASSERT_EQ(link.layers.size(), 2u);
	EXPECT_EQ(link.layers[0].layer, 0);
	EXPECT_FALSE(link.layers[0].last);
	EXPECT_EQ(link.layers[0].bytes, 500u);
	/* SESSION, the base keyframe and 3 fragments of 167 (the challenge reply after them): two windows, the second at 1 s. */
	EXPECT_LT(link.layers[0].elapsed, 1500ms);
	EXPECT_EQ(link.layers[1].layer, 1);
	EXPECT_TRUE(link.layers[1].last);
	/* The rest at what the keyframes leave of the link: a fragment of 167 bytes a second. */
	EXPECT_LT(link.layers[1].elapsed, 30s);
	EXPECT_EQ(link.texture, std::vector<uint8_t>(tex.begin() + 500, tex.end()));
	EXPECT_EQ(link.receiver.params().cropWidth, 384);
	/* Never over the link, and the keyframes held behind the coarse layer all came in. */
	EXPECT_LE(link.sender.stats().maxWindowBytes, 500u);
	/* Nothing held behind the coarse layer makes the sender spin. */
	EXPECT_EQ(link.wakeupsNotAhead, 0);
	EXPECT_EQ(link.sender.stats().keyframesDropped, 0u);
	for (const auto &[frame, r] : link.pushed)
		EXPECT_TRUE(link.records.count(frame)) << frame;
}

/*
 * The one knob (docs/operations.md, "One knob"): a keyframe stream twice
 * as fast as a 4 kbit/s link. Beside the texture's pass the keyframes keep
 * to their share, so the texture still comes; the backlog goes in shared
 * datagrams; and the keyframes dropped to fit were never references, so
 * every one that arrives decodes bit-exactly.
 */
namespace {

struct ShareRun {
	std::optional<SessionTime> textureTime;
	std::size_t received = 0, wrong = 0, keyframeDatagrams = 0, maxWindow = 0;
	double longestGap = 0, share = 0, passSeconds = 0, keyframeBytesDuringPass = 0;
	uint64_t dropped = 0, shareLimited = 0, missingReference = 0, splitTotal = 0, sentTotal = 0;
	int wakeupsNotAhead = 0;
};

ShareRun runShare(double share)
{
	SenderConfig sc = senderConfig(0x5ba7e);
	sc.wireVersion = kVersion2;
	sc.maxKbps = 4;
	sc.redundancy = 1;
	sc.keyframeShare = share;
	sc.sessionRepeatHandshaken = 30s;
	/* As the daemon holds them at 4 kbit/s (sender::linkBudget). */
	sc.maxDelay = 500ms;
	const auto tex = makeTexture(2000, 21);
	Link link(sc, {}, {}, {}, 17);
	EXPECT_TRUE(link.sender.start(baseParams(), tex, 0us).ok());
	link.sender.setDestination(link.receiverId);
	/* Ten keyframes a second, each alone ~110 bytes on the wire: ~8.8 kbit/s. */
	link.periodMs = 100;
	link.run(0us, 30s);
	/* The end of the input waits for room for its three BYEs: they keep to the rate too (maxWindow below). */
	EXPECT_FALSE(link.sender.stop(link.sender.byeReady(3, 30s), ByeReason::Normal, 3).empty());
	ShareRun r;
	r.share = link.sender.keyframeShare();
	if (link.receiver.stats().textureTime) {
		r.passSeconds = std::chrono::duration<double>(*link.receiver.stats().textureTime).count();
		for (const auto &[t, size] : link.keyframeLog)
			if (t < *link.receiver.stats().textureTime - 10ms)
				r.keyframeBytesDuringPass += double(size);
	}
	/* Thinned, not stopped: the longest stretch of frames without a keyframe, in seconds of the clip. */
	uint32_t previous = 0;
	for (const auto &[frame, rec] : link.records) {
		r.longestGap = std::max(r.longestGap, (frame - previous) / 30.0);
		previous = frame;
	}
	r.textureTime = link.receiver.stats().textureTime;
	for (const auto &[frame, rec] : link.records) {
		r.received++;
		r.wrong += link.pushed.at(frame) != rec;
	}
	const auto &s = link.sender.stats();
	r.keyframeDatagrams = s.sent[MessageType::Keyframe].datagrams;
	r.maxWindow = s.maxWindowBytes;
	r.dropped = s.keyframesDropped;
	r.shareLimited = s.keyframesShareLimited;
	r.missingReference = link.receiver.stats().missingReference;
	r.splitTotal = s.split.total();
	r.sentTotal = s.sent.total().wireBytes;
	r.wakeupsNotAhead = link.wakeupsNotAhead;
	return r;
}

} /* namespace */

TEST(SessionLinkV2, AKeyframeStreamFasterThanTheLinkLeavesTheTextureItsShare)
{
	const ShareRun shared = runShare(0.5), greedy = runShare(1.0);
	/* Keyframes that take what they need leave the texture nothing it can use in 30 s. */
	EXPECT_FALSE(greedy.textureTime.has_value());
	ASSERT_TRUE(shared.textureTime.has_value());
	EXPECT_LT(*shared.textureTime, 25s);
	/* While the texture came, the keyframes kept to their share (a full bucket to start, and one datagram's debt). */
	EXPECT_LE(shared.keyframeBytesDuringPass, shared.share * 500 * shared.passSeconds + 2 * 500 * shared.share + 300);
	for (const ShareRun *r : { &shared, &greedy }) {
		EXPECT_LE(r->maxWindow, 500u);
		/* Dropped to fit, never a reference: what arrives is what was pushed. */
		EXPECT_GT(r->dropped, 0u);
		EXPECT_EQ(r->wrong, 0u);
		EXPECT_EQ(r->missingReference, 0u);
		/* The backlog shares datagrams. */
		EXPECT_LT(r->keyframeDatagrams * 2, r->received);
		EXPECT_EQ(r->splitTotal, r->sentTotal);
		EXPECT_EQ(r->wakeupsNotAhead, 0);
	}
	/* A keyframe at least every 2 s beside the texture (3 frames apart when all go). */
	EXPECT_LT(shared.longestGap, 2.0);
	RecordProperty("texture_ms", static_cast<int>(shared.textureTime->count() / 1000));
	RecordProperty("keyframes_received", static_cast<int>(shared.received));
	RecordProperty("keyframes_dropped", static_cast<int>(shared.dropped));
}

TEST(SessionLink, AFullQueueDropsTheKeyframeTheReceiverMissesLeast)
{
	/*
	 * Frames 0..27 on one straight line but frame 21 far off it (a blink,
	 * say), all pushed at once into a queue of 4. Dropping the oldest that
	 * may go would keep 0, 21, 24, 27; dropping the second newest 0, 3, 6,
	 * 27 (the blink lost). Dropping the one nearest its neighbours' line
	 * loses nothing the receiver's interpolation cannot redo until the
	 * blink, then the frame halfway down from it: 0, 18, 21, 27.
	 */
	const auto record = [](uint32_t frame) {
		KeyframeRecord r;
		r.frame = frame;
		for (int i = 0; i < 70; i++) {
			r.coords.push_back(300 + 4 * i + 2 * int32_t(frame) + (frame == 21 ? 40 : 0));
			r.coords.push_back(300 + 3 * (i % 17) + int32_t(frame));
		}
		return r;
	};
	SenderConfig sc = senderConfig(0xd40b);
	sc.maxKbps = 2;
	sc.redundancy = 1;
	sc.keyframeQueue = 4;
	Link link(sc, {}, {}, {}, 23);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(300, 5), 0us).ok());
	for (uint32_t f = 0; f < 30; f += 3) {
		link.pushed[f] = record(f);
		ASSERT_TRUE(link.sender.pushKeyframe(link.pushed[f], 0us).ok());
	}
	link.run(0us, 15s, false);
	EXPECT_EQ(link.sender.stats().keyframesDropped, 6u);
	std::vector<uint32_t> got;
	for (const auto &[frame, rec] : link.records) {
		got.push_back(frame);
		EXPECT_EQ(rec, link.pushed.at(frame));
	}
	EXPECT_EQ(got, (std::vector<uint32_t>{ 0, 18, 21, 27 }));
	EXPECT_EQ(link.receiver.stats().missingReference, 0u);
}

/*
 * 2 kbit/s: the keyframes' share is half the 250-byte window, 125 bytes,
 * less than an intra record (the first, and every 32nd: about 230 bytes on
 * the wire). Each goes when the share's bucket is full, leaving a
 * debt the next ones wait for, and the texture gets the rest.
 */
TEST(SessionLink, AKeyframeBiggerThanTheShareGoesAsOftenAsTheShareAllows)
{
	SenderConfig sc = senderConfig(0x2b17);
	sc.maxKbps = 2;
	sc.redundancy = 1;
	sc.keyframeShare = 0.5; /* as the daemon's below 12 kbit/s (sender::linkBudget) */
	sc.sessionRepeatHandshaken = 30s;
	const auto tex = makeTexture(800, 31);
	Link link(sc, {}, {}, {}, 29);
	ASSERT_TRUE(link.sender.start(baseParams(), tex, 0us).ok());
	link.sender.setDestination(link.receiverId);
	/* The automatic fragment (51 bytes) fits the other half beside the control messages' slack. */
	EXPECT_EQ(link.sender.params().fragmentSize, 51u);
	EXPECT_DOUBLE_EQ(link.sender.keyframeShare(), 0.5);
	link.run(0us, 40s);
	ASSERT_TRUE(link.receiver.stats().textureTime.has_value());
	const auto &s = link.sender.stats();
	EXPECT_LE(s.maxWindowBytes, 250u);
	/* While the texture came, at most the share (a full bucket to start, and one record's debt). */
	const double passSeconds = std::chrono::duration<double>(*link.receiver.stats().textureTime).count();
	std::size_t during = 0, records = 0;
	for (const auto &[t, size] : link.keyframeLog)
		if (t < *link.receiver.stats().textureTime - 10ms) {
			during += size;
			records++;
		}
	EXPECT_GT(records, 2u);
	EXPECT_LE(double(during), 0.5 * 250 * passSeconds + 2 * 250);
	/* The first record and, past the 33rd sent, a periodic intra one went. */
	EXPECT_TRUE(link.records.count(0));
	EXPECT_GT(s.keyframesSent, 40u);
	EXPECT_GT(s.keyframesDropped, 0u);
	EXPECT_EQ(link.receiver.stats().missingReference, 0u);
	for (const auto &[frame, rec] : link.records)
		EXPECT_EQ(rec, link.pushed.at(frame));
	RecordProperty("texture_ms", static_cast<int>(passSeconds * 1000));
	RecordProperty("keyframes_received", static_cast<int>(link.records.size()));
}

/*
 * Sealed datagrams grow by 12 bytes: the automatic fragment is sized from
 * the rate with that counted, never the 1167 bytes of an unrated secure
 * session (1228 on the wire would never fit a 4 kbit/s window).
 */
TEST(SessionLink, SealedFragmentsAreSizedFromTheRate)
{
	for (const double kbps : { 2.0, 4.0, 16.0, 0.0 }) {
		SenderConfig sc = senderConfig(0x5ea1);
		sc.maxKbps = kbps;
		sc.keyframeShare = kbps < 12 ? 0.5 : 0.75;
		sc.sealGrowth = 12;
		sc.sessionSealGrowth = 28;
		SenderSession s(sc);
		ASSERT_TRUE(s.start(baseParams(), makeTexture(3000, 7), 0us).ok()) << kbps;
		const std::size_t fragment = s.params().fragmentSize;
		EXPECT_LE(fragment + kOverhead + kFragmentHeaderSize + 12, kMaxDatagramSize) << kbps;
		if (kbps > 0) {
			const double window = kbps * 1000 / 8;
			EXPECT_LE(double(fragment + kOverhead + kFragmentHeaderSize + 12 + kUdpIpv4HeaderSize),
				  (1 - sc.keyframeShare) * window) << kbps;
			EXPECT_DOUBLE_EQ(s.keyframeShare(), sc.keyframeShare) << kbps;
		}
	}
}

/*
 * A minute at 4 kbit/s as the daemon sets it up (sender::linkBudget: half
 * the link beside the texture, a 4-deep queue, keyframes held 500 ms; a
 * layered texture; the destination answers): the whole texture comes well
 * within the call, every keyframe that went arrives, and the link is never
 * exceeded.
 */
TEST(SessionLinkV2, AMinuteAtFourKbitCarriesTheTextureAndTheKeyframes)
{
	SenderConfig sc = senderConfig(0x60c4);
	sc.wireVersion = kVersion2;
	sc.maxKbps = 4;
	sc.keyframeShare = 0.5;
	sc.keyframeQueue = 4;
	sc.maxDelay = 500ms;
	sc.sessionRepeatHandshaken = 30s;
	const auto tex = makeTexture(3900, 61);
	SessionParams p = baseParams();
	p.textureLayers = 2;
	p.layerEnd[0] = 490;
	p.layerCrc[0] = crc32c(std::span<const uint8_t>(tex).first(490));
	Link link(sc, {}, {}, {}, 67);
	ASSERT_TRUE(link.sender.start(p, tex, 0us).ok());
	link.sender.setDestination(link.receiverId);
	link.sender.setCaptureClock(0, 1'700'000'000'000'000ull);
	link.periodMs = 140; /* about the paper's rate on the shared clips: 7 a second */
	link.run(0us, 60s);
	const auto &s = link.sender.stats();
	const auto &r = link.receiver.stats();
	ASSERT_TRUE(r.textureTime.has_value());
	EXPECT_LT(*r.textureTime, 40s);
	ASSERT_EQ(link.layers.size(), 2u);
	EXPECT_LT(link.layers[0].elapsed, 1500ms);
	EXPECT_LE(s.maxWindowBytes, 500u);
	EXPECT_EQ(r.keyframesLost, 0u);
	EXPECT_EQ(r.missingReference, 0u);
	/* None waits long: the hold, then at most a share's second or two (the bucket fills while the window is full). */
	EXPECT_LT(s.maxKeyframeDelay, 2500ms);
	/* Thinned beside the texture, whole after it: over the minute more than a third of them arrive, bit-exact. */
	EXPECT_GT(link.records.size() * 3, link.pushed.size());
	for (const auto &[frame, rec] : link.records)
		EXPECT_EQ(rec, link.pushed.at(frame));
	RecordProperty("texture_ms", static_cast<int>(r.textureTime->count() / 1000));
	RecordProperty("keyframes_received", static_cast<int>(link.records.size()));
	RecordProperty("keyframes_pushed", static_cast<int>(link.pushed.size()));
}

/* The input ends while the texture still comes: what is queued goes within the hold and the share's second, not at the BYE. */
TEST(SessionLinkV2, KeyframesQueuedWhenTheInputEndsGoBesideTheTexture)
{
	SenderConfig sc = senderConfig(0xe0d);
	sc.wireVersion = kVersion2;
	sc.maxKbps = 4;
	sc.keyframeShare = 0.5;
	sc.keyframeQueue = 4;
	sc.maxDelay = 500ms;
	sc.sessionRepeatHandshaken = 30s;
	const auto tex = makeTexture(3900, 71);
	Link link(sc, {}, {}, {}, 73);
	ASSERT_TRUE(link.sender.start(baseParams(), tex, 0us).ok());
	link.sender.setDestination(link.receiverId);
	link.periodMs = 140;
	link.run(0us, 3s);
	link.run(3s, 20s, false);
	EXPECT_FALSE(link.receiver.stats().textureTime.has_value() && *link.receiver.stats().textureTime < 5s);
	EXPECT_LT(link.sender.stats().maxKeyframeDelay, 2s);
	EXPECT_EQ(link.records.size() + link.sender.stats().keyframesDropped, link.pushed.size());
}

/*
 * 2 kbit/s to a group: a SESSION every second (106 bytes) and the first,
 * intra record (about 230) never share the 250-byte window, and the repeat
 * fell due each time the last one left it, so no keyframe went, ever (found
 * in review). A keyframe datagram waiting for room now goes before a repeat.
 */
TEST(SessionLink, AThinGroupLinkStillCarriesKeyframesBesideTheSessionRepeats)
{
	SenderConfig sc = senderConfig(0x9a0b);
	sc.maxKbps = 2;
	sc.redundancy = 1;
	sc.keyframeShare = 0.5;
	sc.keyframeQueue = 4;
	sc.groupDestination = true;
	sc.sessionRepeat = 1s;
	sc.textureRepeat = 0s;
	Link link(sc, {}, {}, {}, 79);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(600, 81), 0us).ok());
	link.periodMs = 140;
	link.run(0us, 30s);
	EXPECT_GT(link.sender.stats().keyframesSent, 20u);
	EXPECT_TRUE(link.records.count(0));
	EXPECT_LE(link.sender.stats().maxWindowBytes, 250u);
	EXPECT_LT(link.sender.stats().maxKeyframeDelay, 4s);
	/*
	 * At one a second the repeats took 42% of the link and not one texture
	 * fragment went in 30 s; at a tenth of it (one every 4-5 s, as a repeat
	 * slips behind a waiting keyframe) the texture gets its turn.
	 */
	const TypeCounters &sessions = link.sender.stats().sent[MessageType::Session];
	EXPECT_GE(sessions.datagrams, 5u);
	EXPECT_LE(sessions.datagrams, 9u);
	EXPECT_LE(double(sessions.wireBytes) / 30.0, 0.1 * 250 * 1.1);
	/*
	 * And the pass alone brings it, each fragment once. Before, the
	 * receiver took a fragment every second or two for a stalled pass,
	 * NACKed what the pass had yet to send (refused) until those NACKs ran
	 * out, then asked for the whole texture, and the sender resent what it
	 * held: in 45 s, 21 such repairs against 7 fragments of the pass, and
	 * the texture not complete (measured by hand before the change).
	 */
	EXPECT_EQ(link.texture, makeTexture(600, 81));
	EXPECT_EQ(link.sender.stats().repairsSent, 0u);
	EXPECT_EQ(link.receiver.stats().received[MessageType::BaseTexture].datagrams, link.sender.params().fragmentCount);
}

/*
 * A REQUEST for the texture during the first pass, from a peer that holds
 * as many fragments as the pass has sent, resends nothing: it holds them
 * all. One that holds fewer gets them again (all the pass has sent).
 */
TEST(SessionLink, ATextureRequestFromAPeerHoldingThePassResendsNothing)
{
	/* holdsAll: its HEARTBEAT (with its token) says it holds what the pass sent; forged: the same count without the token. */
	enum class Case { HoldsAll, HoldsFewer, Forged };
	for (const Case c : { Case::HoldsAll, Case::HoldsFewer, Case::Forged }) {
		SenderConfig sc = senderConfig(0x9a0e);
		sc.maxKbps = 16;
		Link link(sc, {}, {}, {}, 91);
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(30000, 93), 0us).ok());
		link.run(0us, 4s);
		ASSERT_EQ(link.sender.stats().handshakenPeers, 1u);
		ASSERT_EQ(link.sender.stats().texturePasses, 0u) << "the pass still runs";
		ASSERT_EQ(link.sender.stats().repairsSent, 0u);
		/* What the pass has sent (no loss on this link, so the receiver holds it all once it lands). */
		const auto sent = static_cast<uint16_t>(link.sender.stats().sent[MessageType::BaseTexture].datagrams);
		ASSERT_GT(sent, 2u);
		Heartbeat h;
		h.role = PeerRole::Receiver;
		h.echoSequence = link.keyframeSequences.back();
		h.fragmentsHeld = c == Case::HoldsFewer ? static_cast<uint16_t>(sent - 1) : sent;
		h.response = c == Case::Forged ? 0 : pathToken(sc.tokenKey, kReceiver, 0x9a0e);
		const auto hb = encodeDatagram(DatagramHeader{ kFlagLong, 0x9a0e, 5000, kVersion2 }, Message{ h });
		const auto req = encodeDatagram(DatagramHeader{ kFlagLong, 0x9a0e, 5001, kVersion2 },
						Message{ Request{ kRequestTexture } });
		ASSERT_TRUE(hb.ok() && req.ok());
		link.sender.onDatagram(kReceiver, *hb, 4s);
		link.sender.onDatagram(kReceiver, *req, 4s);
		link.run(4s, 6s);
		if (c == Case::HoldsAll) {
			EXPECT_EQ(link.sender.stats().requestsInPass, 1u);
			EXPECT_EQ(link.sender.stats().repairsSent, 0u);
		} else {
			/* Fewer, or a count without the token (an older, true one stands): the pass's fragments go again. */
			EXPECT_EQ(link.sender.stats().requestsInPass, 0u) << int(c);
			EXPECT_GT(link.sender.stats().repairsSent, 0u) << int(c);
		}
	}
}

/* Without a rate, and where the link is wide enough, the configured interval stands. */
TEST(SessionLink, SessionRepeatsStretchOnlyWhereTheyWouldTakeMoreThanTheirShare)
{
	for (const double kbps : { 0.0, 8.0, 64.0 }) {
		SenderConfig sc = senderConfig(0x9a0c);
		sc.maxKbps = kbps;
		sc.groupDestination = true;
		sc.sessionRepeat = 1s;
		sc.textureRepeat = 0s;
		Link link(sc, {}, {}, {}, 83);
		ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(600, 85), 0us).ok());
		link.run(0us, 10s, false);
		const uint64_t sessions = link.sender.stats().sent[MessageType::Session].datagrams;
		EXPECT_GE(sessions, 10u) << kbps << " kbit/s";
		EXPECT_LE(sessions, 11u) << kbps << " kbit/s";
	}
	/* 4 kbit/s: ~100 B every 2 s. */
	SenderConfig sc = senderConfig(0x9a0d);
	sc.maxKbps = 4;
	sc.groupDestination = true;
	sc.sessionRepeat = 1s;
	sc.textureRepeat = 0s;
	Link link(sc, {}, {}, {}, 87);
	ASSERT_TRUE(link.sender.start(baseParams(), makeTexture(600, 89), 0us).ok());
	link.run(0us, 10s, false);
	const uint64_t sessions = link.sender.stats().sent[MessageType::Session].datagrams;
	EXPECT_GE(sessions, 5u);
	EXPECT_LE(sessions, 6u);
}
