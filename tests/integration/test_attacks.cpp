/* SPDX-License-Identifier: MIT */
/* Issue 8's attacks on the real daemons over 127.0.0.1: hand-built datagrams from a socket of the test's own. */
#include "forge.h"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sys/stat.h>

namespace {

using namespace facewire_test;
using namespace facewire_test::forge;

constexpr long kRssLimitKb = 300 * 1024;
constexpr auto kSigintLimit = std::chrono::seconds(2);
/* Long enough to attack mid-stream and still see the stream's own end: 6 s of clip. */
constexpr int kStreamFrames = 180;

/*
 * These runs attack a stream of 6-10 s: they need a shared clip (the
 * generated fallback is 2 s long). Tests that need no sender do without.
 */
#define REQUIRE_LONG_CLIP() \
	if (!fs::exists(kShared / "clips/talk_d3.mp4")) \
		GTEST_SKIP() << "no ../shared/clips/talk_d3.mp4"

/*
 * A fresh directory per test: every y4m in it is the receiver's. Removed
 * when the test passed (some runs write hundreds of MB); kept to look at
 * when it failed.
 */
struct ScratchDir {
	explicit ScratchDir(const std::string &name) : path(scratch() / ("attack-" + name))
	{
		fs::remove_all(path);
		fs::create_directories(path);
	}
	~ScratchDir()
	{
		if (!::testing::Test::HasFailure())
			fs::remove_all(path);
	}
	ScratchDir(const ScratchDir &) = delete;
	ScratchDir &operator=(const ScratchDir &) = delete;

	const fs::path path;
};

std::string udp(uint16_t port) { return "udp://127.0.0.1:" + std::to_string(port); }

std::vector<std::string> receiverArgs(const std::string &listen, const fs::path &dir, bool exitAfterBye = true,
				      std::vector<std::string> extra = {})
{
	std::vector<std::string> a = { "--listen", listen, "--sink", "y4m:" + (dir / "out.y4m").string(),
				       "--stats-json", (dir / "rx.json").string(), "--stats-interval", "0" };
	if (exitAfterBye)
		a.push_back("--exit-after-bye");
	a.insert(a.end(), extra.begin(), extra.end());
	return a;
}

std::vector<std::string> senderArgs(const std::string &dest, const fs::path &dir, int frames = kStreamFrames,
				    std::vector<std::string> extra = {})
{
	std::vector<std::string> a = { "--input", clip().string(), "--frames", std::to_string(frames), "--dest", dest,
				       "--stats-json", (dir / "tx.json").string(), "--stats-interval", "0" };
	a.insert(a.end(), extra.begin(), extra.end());
	return a;
}

bool listening(const fs::path &log) { return readText(log).find("listening on") != std::string::npos; }

/* The stream is on: the receiver has written this many frames of it. */
bool streaming(const fs::path &dir, std::size_t frames = 15)
{
	return y4mFrameCount(dir / "out.y4m") >= frames;
}

std::string logs(const fs::path &dir)
{
	return "\n--- rx.log\n" + readText(dir / "rx.log") + "--- tx.log\n" + readText(dir / "tx.log");
}

/* A counter of a stats file, or -1 when the file or the field is missing (a daemon that crashed writes none). */
long field(const json &j, std::initializer_list<const char *> path)
{
	const json *at = &j;
	for (const char *key : path) {
		if (!at->is_object() || !at->contains(key))
			return -1;
		at = &(*at)[key];
	}
	return at->is_number() ? at->get<long>() : -1;
}

/* One member of a stats file as text, "null" when absent. */
std::string part(const json &j, std::initializer_list<const char *> path)
{
	const json *at = &j;
	for (const char *key : path) {
		if (!at->is_object() || !at->contains(key))
			return "null";
		at = &(*at)[key];
	}
	return at->dump();
}

/*
 * What must hold after every attack on a live stream: the sender ended
 * normally, the receiver left on the real BYE, and every frame the sender
 * analysed is in the one recording the receiver started (no numbered file
 * next to it: nothing was split off or truncated). `takeovers`: 1 in the
 * secure mode, where even the first sender is a newcomer until it proved
 * itself fresh.
 */
void expectWholeStream(Child &tx, Child &rx, const fs::path &dir, int takeovers = 0)
{
	EXPECT_EQ(tx.wait(Ms(60000)), 0) << logs(dir);
	EXPECT_EQ(rx.wait(Ms(10000)), 0) << "the receiver did not leave on the real BYE" << logs(dir);
	const json txs = readJson(dir / "tx.json"), rxs = readJson(dir / "rx.json");
	EXPECT_EQ(filesIn(dir, ".y4m"), std::vector<std::string>{ "out.y4m" }) << rxs.dump(1);
	const Y4m out = readY4m(dir / "out.y4m");
	EXPECT_EQ(static_cast<long>(out.frames.size()), field(txs, { "frames" })) << rxs.dump(1);
	EXPECT_EQ(field(rxs, { "frames", "without_texture" }), 0) << rxs.dump(1);
	/*
	 * A frame count alone would hide a gap (playout interpolates across it):
	 * every keyframe sent came in (a texture pass repeats the base frame's, so
	 * a long run may count one more).
	 */
	EXPECT_GE(field(rxs, { "keyframes", "received" }), field(txs, { "keyframes" })) << rxs.dump(1);
	EXPECT_EQ(field(rxs, { "keyframes", "lost" }), 0) << rxs.dump(1);
	EXPECT_EQ(field(rxs, { "sessions" }), 1) << rxs.dump(1);
	EXPECT_EQ(field(rxs, { "newcomers", "took_over" }), takeovers) << rxs.dump(1);
}

/* A sender HEARTBEAT echoing a receiver's challenge: what a host that really receives at its address can send. */
Bytes answerChallenge(std::span<const uint8_t> bytes, uint32_t sequence)
{
	auto d = proto::decodeDatagram(bytes);
	if (!d)
		return {};
	const auto *h = std::get_if<proto::Heartbeat>(&d->message);
	if (!h || h->role != proto::PeerRole::Receiver || h->challenge == 0)
		return {};
	proto::Heartbeat reply;
	reply.role = proto::PeerRole::Sender;
	reply.response = h->challenge;
	return encode(d->header.session, sequence, proto::Message{ reply });
}

/* A 512x512 JPEG: a texture the receiver will take for a session of that size. */
Bytes jpegTexture()
{
	cv::Mat img(512, 512, CV_8UC3);
	cv::randu(img, cv::Scalar::all(60), cv::Scalar::all(200));
	std::vector<uint8_t> out;
	cv::imencode(".jpg", img, out, { cv::IMWRITE_JPEG_QUALITY, 30 });
	return out;
}

/* SIGINT, and how long it took to exit (or -1 s when it did not within 5 s), with the exit code. */
std::pair<std::chrono::duration<double>, int> timeSigint(Child &c)
{
	const auto t0 = SteadyClock::now();
	c.signal(SIGINT);
	const int code = c.wait(Ms(5000));
	if (code < 0)
		return { std::chrono::duration<double>(-1), code };
	return { SteadyClock::now() - t0, code };
}

} /* namespace */

/*
 * Issue 8, 1: a SESSION with a new id and another size, mid-stream, from
 * another address; then a BYE of that id and a BYE of the live id, from
 * there too. The forger even answers the receiver's path challenge, as a
 * real host at its address can: proven or not, a newcomer takes nothing
 * over while the live sender streams.
 */
TEST(Attacks, ForgedSessionAndByesFromAnotherAddressTruncateNothing)
{
	REQUIRE_LONG_CLIP();
	const ScratchDir scratchDir("forged-session");
	const fs::path &dir = scratchDir.path;
	const uint16_t port = pickPort();
	Child rx("facewire-receiver", receiverArgs(udp(port), dir), (dir / "rx.log").string());
	ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);
	Child tx("facewire-sender", senderArgs(udp(port), dir), (dir / "tx.log").string());
	ASSERT_TRUE(waitUntil([&] { return streaming(dir); }, Ms(30000))) << logs(dir);
	const auto live = loggedSessionId(dir / "tx.log");
	ASSERT_TRUE(live) << logs(dir);

	UdpPeer attacker;
	ASSERT_TRUE(attacker.ok());
	std::atomic<uint32_t> sequence{ 100 };
	std::atomic<int> challenges{ 0 };
	attacker.drain([&](uint16_t from, std::span<const uint8_t> bytes) {
		if (Bytes reply = answerChallenge(bytes, sequence++); !reply.empty()) {
			challenges++;
			attacker.sendTo(from, reply);
		}
	});
	const uint32_t forged = *live ^ 0x5a5a5a5au;
	const std::size_t before = y4mFrameCount(dir / "out.y4m");
	/* One and a half seconds of a forged session of its own: SESSION repeats (320x240) and keyframes. */
	for (uint32_t i = 0; i < 15; ++i) {
		attacker.sendTo(port, rawSession(forged, sequence++, 320, 240));
		attacker.sendTo(port, keyframe(forged, sequence++, { 3 * i }));
		std::this_thread::sleep_for(Ms(100));
	}
	/* Its own BYE, then one in the live session's name. */
	attacker.sendTo(port, rawBye(forged, sequence++, 45, 0));
	attacker.sendTo(port, rawBye(*live, 0x40000000u, 10, 0));
	attacker.sendTo(port, rawBye(*live, 0, 10, 0));
	std::this_thread::sleep_for(Ms(800));
	EXPECT_FALSE(rx.exited()) << "a forged BYE ended the receiver" << logs(dir);
	EXPECT_GT(y4mFrameCount(dir / "out.y4m"), before) << "the first recording stopped growing" << logs(dir);
	attacker.stop();
	/* The receiver did speak to the forger (its challenge), so the forgery was seen, and not followed. */
	EXPECT_GT(challenges.load(), 0) << logs(dir);

	expectWholeStream(tx, rx, dir);
	const json rxs = readJson(dir / "rx.json");
	EXPECT_GE(field(rxs, { "refused", "wrong_address" }), 2) << rxs.dump(1);
	EXPECT_GE(field(rxs, { "newcomers", "seen" }), 1) << rxs.dump(1);
	/* The real sender's path and the forger's: proven, and still not followed while the live one streams. */
	EXPECT_GE(field(rxs, { "newcomers", "paths_validated" }), 2) << rxs.dump(1);
	const Y4m out = readY4m(dir / "out.y4m");
	EXPECT_NE(out.width, 320);
}

/*
 * Issue 8, 2: the secure mode. Every sealed datagram of a complete earlier
 * run, recorded as anyone on its path saw it, replayed at a receiver in the
 * middle of a real stream under the same key: at its recorded pace from one
 * address, then at once from a fresh port.
 */
TEST(Attacks, SecureReplayOfAnEarlierRunChangesNothing)
{
	REQUIRE_LONG_CLIP();
	const ScratchDir scratchDir("secure-replay");
	const fs::path &dir = scratchDir.path;
	const fs::path key = dir / "key";
	{
		std::random_device rd;
		std::ofstream k(key);
		for (int i = 0; i < 32; ++i) {
			char hex[3];
			std::snprintf(hex, sizeof(hex), "%02x", static_cast<unsigned>(rd() & 0xff));
			k << hex;
		}
		k << "\n";
	}
	ASSERT_EQ(chmod(key.c_str(), 0600), 0);

	/* The recording: a whole run of 60 frames to a socket that only listens. */
	UdpPeer recorder;
	ASSERT_TRUE(recorder.ok());
	recorder.drain();
	{
		Child rec("facewire-sender",
			  { "--input", clip().string(), "--frames", "60", "--dest", udp(recorder.port()), "--key-file",
			    key.string(), "--stats-interval", "0" },
			  (dir / "recorded-tx.log").string());
		ASSERT_EQ(rec.wait(Ms(60000)), 0) << readText(dir / "recorded-tx.log");
	}
	std::this_thread::sleep_for(Ms(200));
	recorder.stop();
	const auto recording = recorder.datagrams();
	ASSERT_GT(recording.size(), 30u);
	bool sealed = true, hasSession = false, hasBye = false;
	for (const auto &[at, d] : recording) {
		const auto h = peek(d);
		sealed = sealed && h && (h->flags & 1);
		hasSession = hasSession || (h && h->type == 1);
		hasBye = hasBye || (h && h->type == 4);
	}
	ASSERT_TRUE(sealed && hasSession && hasBye) << "the recording is not a complete sealed run";

	const uint16_t port = pickPort();
	Child rx("facewire-receiver", receiverArgs(udp(port), dir, true, { "--key-file", key.string() }),
		 (dir / "rx.log").string());
	ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);
	Child tx("facewire-sender", senderArgs(udp(port), dir, kStreamFrames, { "--key-file", key.string() }),
		 (dir / "tx.log").string());
	ASSERT_TRUE(waitUntil([&] { return streaming(dir); }, Ms(30000))) << logs(dir);

	const std::size_t before = y4mFrameCount(dir / "out.y4m");
	{
		UdpPeer replayer;
		const auto t0 = SteadyClock::now();
		const auto r0 = recording.front().first;
		for (const auto &[at, d] : recording) {
			std::this_thread::sleep_until(t0 + (at - r0));
			replayer.sendTo(port, d);
		}
	}
	{
		UdpPeer fresh;
		for (const auto &[at, d] : recording) {
			fresh.sendTo(port, d);
			std::this_thread::sleep_for(Ms(1));
		}
	}
	std::this_thread::sleep_for(Ms(500));
	EXPECT_FALSE(rx.exited()) << "the recorded BYE ended the receiver" << logs(dir);
	EXPECT_GT(y4mFrameCount(dir / "out.y4m"), before) << "the first recording stopped growing" << logs(dir);
	expectWholeStream(tx, rx, dir, 1);
	const json rxs = readJson(dir / "rx.json");
	/* The fresh port's copies, at least, stopped at the replay window. */
	EXPECT_GT(field(rxs, { "secure_open_errors" }), 0) << rxs.dump(1);
}

/*
 * Issue 8, 3, at an idle receiver: the forgery is the first datagram it
 * ever gets, so nothing is live to protect. A SESSION of 24000x24000; a
 * KEYFRAME for frames 20,000,000 and 0; one for frame 2,000,000,000. Each
 * keyframe attack then goes on as a whole session of the attacker's own
 * (SESSION 512x512, a texture that decodes, the base frame's points), so
 * playout really runs across the frame numbers. The receiver stays under
 * 300 MB and leaves within 2 s of SIGINT.
 */
TEST(Attacks, HugeSessionAndFarFramesAtAnIdleReceiver)
{
	const Bytes texture = jpegTexture();
	const uint32_t id = 0x0badf00du;
	struct Case {
		std::string name;
		std::vector<Bytes> datagrams;
	};
	std::vector<Case> cases;
	cases.push_back({ "session-24000", { rawSession(id, 0, 24000, 24000) } });
	{
		std::vector<Bytes> d = { keyframe(id, 0, { 20000000u, 0u }) };
		for (Bytes &b : rawStream(id, 1, 512, 512, texture))
			d.push_back(std::move(b));
		cases.push_back({ "keyframe-20M-and-0", std::move(d) });
	}
	{
		std::vector<Bytes> d = { keyframe(id, 0, { 2000000000u }), keyframe(id, 1, { 0u }) };
		for (Bytes &b : rawStream(id, 2, 512, 512, texture))
			d.push_back(std::move(b));
		d.push_back(keyframe(id, 100, { 2000000001u, 2000000000u }));
		cases.push_back({ "keyframe-2e9", std::move(d) });
	}
	{
		std::vector<Bytes> d = { keyframe(id, 0, { 2000000000u, 0u }) };
		for (Bytes &b : rawStream(id, 1, 512, 512, texture))
			d.push_back(std::move(b));
		cases.push_back({ "keyframe-2e9-and-0", std::move(d) });
	}
	for (const Case &c : cases) {
		SCOPED_TRACE(c.name);
		const ScratchDir scratchDir("idle-" + c.name);
		const fs::path &dir = scratchDir.path;
		const uint16_t port = pickPort();
		Child rx("facewire-receiver", receiverArgs(udp(port), dir, false), (dir / "rx.log").string());
		ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);
		UdpPeer attacker;
		for (const Bytes &d : c.datagrams) {
			attacker.sendTo(port, d);
			std::this_thread::sleep_for(Ms(2));
		}
		/* Playout has long been due for every frame it would render. */
		std::this_thread::sleep_for(Ms(1500));
		const long hwm = rx.statusKb("VmHWM");
		EXPECT_GT(hwm, 0);
		EXPECT_LT(hwm, kRssLimitKb) << "peak RSS " << hwm / 1024 << " MB" << logs(dir);
		const auto [took, code] = timeSigint(rx);
		EXPECT_EQ(code, 0) << logs(dir);
		EXPECT_GE(took.count(), 0.0) << "still running 5 s after SIGINT" << logs(dir);
		EXPECT_LT(took, kSigintLimit) << logs(dir);
		const json rxs = readJson(dir / "rx.json");
		if (c.name == "session-24000") {
			EXPECT_GE(field(rxs, { "refused", "sessions_over_limits" }), 1) << rxs.dump(1);
		}
		RecordProperty(c.name + "_peak_rss_kb", std::to_string(hwm));
	}
}

/*
 * Issue 8, 3, mid-stream: the same forgeries while a real stream runs.
 * From another address (a new session id for the SESSION, the live id for
 * the keyframes); and the keyframes again from the live sender's own
 * address (a tap relays the stream, so its socket is that address to the
 * receiver: what an attacker on the path or one spoofing the source does).
 */
TEST(Attacks, HugeSessionAndFarFramesMidStream)
{
	REQUIRE_LONG_CLIP();
	const ScratchDir scratchDir("midstream-far");
	const fs::path &dir = scratchDir.path;
	const uint16_t port = pickPort();
	Child rx("facewire-receiver", receiverArgs(udp(port), dir, false), (dir / "rx.log").string());
	ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);
	Tap tap(port);
	Child tx("facewire-sender", senderArgs(udp(tap.port()), dir), (dir / "tx.log").string());
	ASSERT_TRUE(waitUntil([&] { return streaming(dir) && tap.sawSession(); }, Ms(30000))) << logs(dir);
	const auto live = tap.live();
	ASSERT_TRUE(live);

	UdpPeer attacker;
	attacker.sendTo(port, rawSession(live->session ^ 0x33333333u, 0, 24000, 24000));
	attacker.sendTo(port, keyframe(live->session, live->newestSequence + 1, { 20000000u, 0u }));
	attacker.sendTo(port, keyframe(live->session, live->newestSequence + 2, { 2000000000u }));
	std::this_thread::sleep_for(Ms(300));
	/* As the sender, a little ahead of its sequence (the real datagrams of those numbers become duplicates). */
	const auto now = tap.live();
	tap.inject(keyframe(now->session, now->newestSequence + 3, { 20000000u, 0u }));
	tap.inject(keyframe(now->session, now->newestSequence + 4, { 2000000000u }));
	tap.inject(rawSession(now->session, now->newestSequence + 5, 24000, 24000));
	std::this_thread::sleep_for(Ms(1500));
	const long hwm = rx.statusKb("VmHWM");
	EXPECT_GT(hwm, 0);
	EXPECT_LT(hwm, kRssLimitKb) << "peak RSS " << hwm / 1024 << " MB" << logs(dir);
	const auto [took, code] = timeSigint(rx);
	EXPECT_EQ(code, 0) << logs(dir);
	EXPECT_GE(took.count(), 0.0) << "still running 5 s after SIGINT" << logs(dir);
	EXPECT_LT(took, kSigintLimit) << logs(dir);
	const json rxs = readJson(dir / "rx.json");
	/* The keyframes from the sender's address were refused by the frame window, not played. */
	EXPECT_GE(field(rxs, { "refused", "frames_out_of_window" }), 1) << rxs.dump(1);
	EXPECT_GE(field(rxs, { "refused", "wrong_address" }), 1) << rxs.dump(1);
	EXPECT_EQ(field(rxs, { "frames", "skipped" }), 0) << rxs.dump(1);
	EXPECT_EQ(filesIn(dir, ".y4m"), std::vector<std::string>{ "out.y4m" });
	RecordProperty("peak_rss_kb", std::to_string(hwm));
	tx.signal(SIGTERM);
	tx.wait(Ms(5000));
}

/*
 * Issue 8, 4: what an address that never proved itself gets back. One
 * garbage byte: nothing, from either daemon. Datagrams naming the live
 * session id and a sequence the sender really sent (read off the stream by
 * a tap): at most 3 times the bytes it sent, from the sender and from the
 * receiver, counted at the attacker's socket. And its BYE changes nothing.
 */
TEST(Attacks, UnprovenAddressGetsNothingForGarbageAndAtMostThreeTimesItsBytes)
{
	REQUIRE_LONG_CLIP();
	const ScratchDir scratchDir("amplification");
	const fs::path &dir = scratchDir.path;
	const uint16_t port = pickPort();
	Child rx("facewire-receiver", receiverArgs(udp(port), dir), (dir / "rx.log").string());
	ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);
	Tap tap(port);
	/* A longer stream: the garbage wait takes 3 s before the real attack starts. */
	Child tx("facewire-sender", senderArgs(udp(tap.port()), dir, 300), (dir / "tx.log").string());
	ASSERT_TRUE(waitUntil([&] { return streaming(dir) && tap.sawSession(); }, Ms(30000))) << logs(dir);
	const auto live = tap.live();
	ASSERT_TRUE(live);
	const uint16_t senderPort = live->senderPort;
	const uint16_t fragments = get16(live->sessionDatagram, 11 + 30);

	UdpPeer attacker;
	attacker.drain();
	const Bytes garbage = { 0x42 };
	attacker.sendTo(port, garbage);
	attacker.sendTo(senderPort, garbage);
	std::this_thread::sleep_for(Ms(3000));
	EXPECT_EQ(attacker.receivedTotal(), 0u) << "one garbage byte got an answer";

	/* Two seconds of everything a receiver may send, in the live session's name, echoing live sequences. */
	uint32_t seq = 7;
	std::mt19937 rng(8);
	for (int round = 0; round < 20; ++round) {
		const auto now = tap.live();
		proto::Heartbeat hb;
		hb.role = proto::PeerRole::Receiver;
		hb.state = proto::kStateHasSession;
		hb.echoSequence = now->newestSequence;
		hb.datagrams = 100 + round;
		hb.lost = 50;	/* "heavy loss": would raise redundancy if it counted */
		hb.challenge = (uint64_t{ rng() } << 32) | rng();
		attacker.sendTo(senderPort, encode(now->session, seq++, proto::Message{ hb }));
		attacker.sendTo(senderPort, encode(now->session, seq++, proto::Message{ proto::Request{ proto::kRequestKnown } }));
		proto::Nack nack;
		nack.fragmentCount = fragments;
		nack.ranges = { { 0, fragments } };
		attacker.sendTo(senderPort, encode(now->session, seq++, proto::Message{ nack }));
		/* At the receiver: its sender's own SESSION, a sender HEARTBEAT and a keyframe, from here. */
		attacker.sendTo(port, now->sessionDatagram);
		proto::Heartbeat shb;
		shb.role = proto::PeerRole::Sender;
		shb.datagrams = now->newestSequence;
		attacker.sendTo(port, encode(now->session, now->newestSequence + 1, proto::Message{ shb }));
		attacker.sendTo(port, keyframe(now->session, now->newestSequence + 2, { 1u }));
		std::this_thread::sleep_for(Ms(100));
	}
	/* A BYE in the live session's name, just ahead of its sequence. */
	const auto now = tap.live();
	attacker.sendTo(port, rawBye(now->session, now->newestSequence + 1, 30, 0));
	attacker.sendTo(port, rawBye(now->session, now->newestSequence + 2, 30, 0));
	std::this_thread::sleep_for(Ms(1500));
	attacker.stop();
	EXPECT_FALSE(rx.exited()) << "a BYE from an unproven address ended the receiver" << logs(dir);

	const uint64_t toSender = attacker.sentTo(senderPort), fromSender = attacker.receivedFrom(senderPort);
	const uint64_t toReceiver = attacker.sentTo(port), fromReceiver = attacker.receivedFrom(port);
	EXPECT_LE(fromSender, 3 * toSender) << "sent the sender " << toSender << " bytes, got " << fromSender;
	EXPECT_LE(fromReceiver, 3 * toReceiver) << "sent the receiver " << toReceiver << " bytes, got " << fromReceiver;
	RecordProperty("to_sender", std::to_string(toSender));
	RecordProperty("from_sender", std::to_string(fromSender));
	RecordProperty("to_receiver", std::to_string(toReceiver));
	RecordProperty("from_receiver", std::to_string(fromReceiver));
	/* Nothing else came from anywhere. */
	EXPECT_EQ(attacker.receivedTotal(), fromSender + fromReceiver);

	expectWholeStream(tx, rx, dir);
	const json txs = readJson(dir / "tx.json");
	/* Only the real receiver (through the tap) ever handshook; the attacker's requests were refused. */
	EXPECT_EQ(field(txs, { "handshake", "handshakes" }), 1) << txs.dump(1);
	EXPECT_GE(field(txs, { "refused" }), 20) << txs.dump(1);
	EXPECT_EQ(field(txs, { "repairs_sent" }), 0) << txs.dump(1);
}

/*
 * Issue 8, 4, in the secure mode: at a receiver with a key, one garbage
 * byte gets nothing back; datagrams that only look sealed (the encrypted
 * flag, a 16-byte "tag", session ids it holds no key for, so it asks their
 * source for the SESSION) get at most 3 times their bytes; a forged sealed
 * SESSION (its tag cannot verify) gets nothing.
 */
TEST(Attacks, SecureReceiverAnswersUnreadableDatagramsWithinThreeTimesTheirBytes)
{
	const ScratchDir scratchDir("secure-unreadable");
	const fs::path &dir = scratchDir.path;
	const fs::path key = dir / "key";
	std::ofstream(key) << std::string(64, 'c') << "\n";
	ASSERT_EQ(chmod(key.c_str(), 0600), 0);
	const uint16_t port = pickPort();
	Child rx("facewire-receiver", receiverArgs(udp(port), dir, false, { "--key-file", key.string() }),
		 (dir / "rx.log").string());
	ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);

	UdpPeer garbage;
	garbage.drain();
	garbage.sendTo(port, Bytes{ 0x42 });
	std::mt19937 rng(3);
	Bytes forgedSession = header(1, 0x01020304u, 0, 0x01);
	for (int i = 0; i < 16 + 40 + 16; ++i)
		forgedSession.push_back(static_cast<uint8_t>(rng()));
	garbage.sendTo(port, forgedSession);
	std::this_thread::sleep_for(Ms(3000));
	garbage.stop();
	EXPECT_EQ(garbage.receivedTotal(), 0u) << "garbage or a forged SESSION got an answer" << logs(dir);

	UdpPeer attacker;
	attacker.drain();
	for (uint32_t i = 0; i < 60; ++i) {
		for (uint32_t s = 0; s < 8; ++s) {
			Bytes d = header(3, 0x7000u + s + 8 * (i % 3), i, 0x01);
			for (int t = 0; t < 16; ++t)
				d.push_back(static_cast<uint8_t>(rng()));
			attacker.sendTo(port, d);
		}
		std::this_thread::sleep_for(Ms(50));
	}
	std::this_thread::sleep_for(Ms(1500));
	attacker.stop();
	const uint64_t sent = attacker.sentTo(port), got = attacker.receivedFrom(port);
	EXPECT_LE(got, 3 * sent) << "sent " << sent << " bytes, got " << got;
	RecordProperty("unreadable_sent", std::to_string(sent));
	RecordProperty("unreadable_got", std::to_string(got));
	const auto [took, code] = timeSigint(rx);
	EXPECT_EQ(code, 0);
}

/* Holds `count` idle TCP connections to `port`; with `comeBack`, each one the receiver closes is opened again at once. */
class Squatters
{
public:
	/* From 127.0.0.2: another host than the real sender's (127.0.0.1), as an attacker's would be. */
	static constexpr uint32_t kAttackerHost = 0x7f000002;

	Squatters(uint16_t port, int count, bool comeBack) : port_(port), comeBack_(comeBack)
	{
		for (int i = 0; i < count; ++i)
			fds_.push_back(tcpConnect(port, true, 0, kAttackerHost));
		allConnected_ = std::all_of(fds_.begin(), fds_.end(), [](int fd) { return fd >= 0; });
		thread_ = std::thread([this] { run(); });
	}
	~Squatters()
	{
		running_ = false;
		thread_.join();
		for (int fd : fds_)
			if (fd >= 0)
				close(fd);
	}
	bool allConnected() const { return allConnected_; }
	int closedByReceiver() const { return closed_; }

private:
	void run()
	{
		while (running_) {
			std::vector<pollfd> p;
			for (int fd : fds_)
				p.push_back({ fd, POLLIN, 0 });
			poll(p.data(), p.size(), 20);
			for (std::size_t i = 0; i < p.size(); ++i) {
				if (fds_[i] < 0 || !(p[i].revents & (POLLIN | POLLHUP | POLLERR)))
					continue;
				char b[64];
				if (read(fds_[i], b, sizeof(b)) > 0)
					continue;
				close(fds_[i]);
				closed_++;
				fds_[i] = comeBack_ ? tcpConnect(port_, true, 0, kAttackerHost) : -1;
			}
		}
	}

	uint16_t port_;
	bool comeBack_;
	std::vector<int> fds_;
	bool allConnected_ = false;
	std::atomic<int> closed_{ 0 };
	std::atomic<bool> running_{ true };
	std::thread thread_;
};

/* A TCP receiver with `count` idle connections opened before the sender comes: every frame still arrives. */
void idleTcpConnectionsRun(const std::string &name, int count, bool comeBack)
{
	const ScratchDir scratchDir(name);
	const fs::path &dir = scratchDir.path;
	const uint16_t port = pickPort();
	const std::string addr = "tcp://127.0.0.1:" + std::to_string(port);
	Child rx("facewire-receiver", receiverArgs(addr, dir), (dir / "rx.log").string());
	ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);
	Squatters squatters(port, count, comeBack);
	ASSERT_TRUE(squatters.allConnected());
	/* The receiver has accepted them all (and evicted the ones past its cap). */
	std::this_thread::sleep_for(Ms(300));
	Child tx("facewire-sender", senderArgs(addr, dir, 150), (dir / "tx.log").string());
	const int txCode = tx.wait(Ms(60000));
	const int rxCode = rx.wait(Ms(10000));
	EXPECT_EQ(txCode, 0) << logs(dir);
	EXPECT_EQ(rxCode, 0) << "the receiver never saw the sender's BYE" << logs(dir);
	/* The cap was reached: squatters were evicted (or timed out). */
	EXPECT_GE(squatters.closedByReceiver(), count - 64);
	const json txs = readJson(dir / "tx.json"), rxs = readJson(dir / "rx.json");
	const Y4m out = readY4m(dir / "out.y4m");
	EXPECT_EQ(static_cast<long>(out.frames.size()), field(txs, { "frames" }))
		<< "the sender's link wrote " << part(txs, { "link" }) << "; the receiver got "
		<< part(rxs, { "received" }) << logs(dir);
	EXPECT_GE(field(rxs, { "keyframes", "received" }), field(txs, { "keyframes" })) << logs(dir);
	EXPECT_EQ(field(rxs, { "keyframes", "lost" }), 0) << logs(dir);
	EXPECT_EQ(filesIn(dir, ".y4m"), std::vector<std::string>{ "out.y4m" });
}

/* Issue 8, 5: 80 idle TCP connections opened to the receiver first (64 were enough to lock the sender out). */
TEST(Attacks, EightyIdleTcpConnectionsDoNotLockTheSenderOut)
{
	REQUIRE_LONG_CLIP();
	idleTcpConnectionsRun("tcp-idle", 80, false);
}

/*
 * Beyond the list: the same 80, but each one the receiver closes comes
 * back at once (one socket call), so the table is always full of fresh
 * unconfirmed squatters. A sender that has not yet said anything on its
 * connection is just the newest of them.
 *
 * Failed before the fix: the sender's connection was evicted as the oldest
 * unconfirmed one within milliseconds, again at every reconnect (its link
 * wrote 3-5 datagrams of 60). Now at the cap the host holding the most
 * unconfirmed connections gives one up, so squatters churn their own slots.
 * (Squatters from as many hosts as there are slots would still win: per-host
 * fairness is what a receiver can do without knowing the key.)
 */
TEST(Attacks, IdleTcpConnectionsThatComeBackDoNotLockTheSenderOut)
{
	REQUIRE_LONG_CLIP();
	idleTcpConnectionsRun("tcp-idle-returning", 80, true);
}

/*
 * Issue 8, 6: the preview page. 16 idle /stream.mjpg connections that
 * never read, then 40 silent connections: a new viewer still gets the page
 * and a JPEG part of the stream; a foreign Host header gets no 200.
 */
TEST(Attacks, PreviewServesANewViewerPastIdleStreamsAndRefusesForeignHosts)
{
	REQUIRE_LONG_CLIP();
	const ScratchDir scratchDir("preview");
	const fs::path &dir = scratchDir.path;
	const uint16_t port = pickPort(), http = pickPort();
	const std::string host = "127.0.0.1:" + std::to_string(http);
	Child rx("facewire-receiver",
		 receiverArgs(udp(port), dir, true, { "--sink", "http://" + host }), (dir / "rx.log").string());
	ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);
	Child tx("facewire-sender", senderArgs(udp(port), dir, 300), (dir / "tx.log").string());
	ASSERT_TRUE(waitUntil([&] { return streaming(dir); }, Ms(30000))) << logs(dir);

	const auto get = [&](const std::string &path, const std::string &hostHeader) {
		return "GET " + path + " HTTP/1.1\r\nHost: " + hostHeader + "\r\nConnection: keep-alive\r\n\r\n";
	};
	/* A viewer's whole check: the page, then a stream with one JPEG part in it. */
	const auto viewer = [&](const std::string &when) {
		SCOPED_TRACE(when);
		const int page = tcpConnect(http);
		ASSERT_GE(page, 0);
		sendAll(page, get("/", host));
		const std::string html = readUntil(page, [](const std::string &s) {
			return s.find("</html>") != std::string::npos;
		}, Ms(3000));
		close(page);
		EXPECT_EQ(httpStatus(html), 200) << html.substr(0, 300);
		EXPECT_NE(html.find("stream.mjpg"), std::string::npos);

		const int stream = tcpConnect(http);
		ASSERT_GE(stream, 0);
		sendAll(stream, get("/stream.mjpg", host));
		const std::string got = readUntil(stream, [](const std::string &s) {
			const auto part = s.find("Content-Type: image/jpeg");
			if (part == std::string::npos)
				return false;
			const auto body = s.find("\r\n\r\n", part);
			return body != std::string::npos && s.size() >= body + 4 + 2;
		}, Ms(5000));
		close(stream);
		EXPECT_EQ(httpStatus(got), 200) << got.substr(0, 300);
		const auto part = got.find("Content-Type: image/jpeg");
		ASSERT_NE(part, std::string::npos) << "no stream part within 5 s: " << got.substr(0, 300);
		const auto body = got.find("\r\n\r\n", part) + 4;
		EXPECT_EQ(static_cast<uint8_t>(got[body]), 0xff);
		EXPECT_EQ(static_cast<uint8_t>(got[body + 1]), 0xd8);
	};

	std::vector<int> idle;
	for (int i = 0; i < 16; ++i) {
		/* A tiny receive buffer, never read: the server's writes to it back up at once. */
		const int fd = tcpConnect(http, true, 1024);
		ASSERT_GE(fd, 0);
		sendAll(fd, get("/stream.mjpg", host));
		idle.push_back(fd);
	}
	std::this_thread::sleep_for(Ms(1500));
	viewer("after 16 idle streams");
	for (int i = 0; i < 40; ++i) {
		const int fd = tcpConnect(http);
		ASSERT_GE(fd, 0);
		idle.push_back(fd);
	}
	std::this_thread::sleep_for(Ms(300));
	viewer("after 16 idle streams and 40 silent connections");

	/* A foreign Host (a rebinding page's own name) gets no 200, on the page or the stream. */
	for (const std::string path : { "/", "/stream.mjpg", "/stats.json" }) {
		const int fd = tcpConnect(http);
		ASSERT_GE(fd, 0);
		sendAll(fd, get(path, "attacker.example:" + std::to_string(http)));
		const std::string got = readUntil(fd, [](const std::string &s) {
			return s.find("\r\n\r\n") != std::string::npos;
		}, Ms(3000));
		close(fd);
		EXPECT_NE(httpStatus(got), 200) << path << ": " << got.substr(0, 200);
		EXPECT_NE(httpStatus(got), 0) << path << ": no answer at all";
	}
	for (int fd : idle)
		close(fd);
	EXPECT_EQ(tx.wait(Ms(60000)), 0) << logs(dir);
	EXPECT_EQ(rx.wait(Ms(10000)), 0) << logs(dir);
}

/*
 * Beyond the list: a flood of newcomers. Many source ports, one garbage
 * byte each, again and again, mid-stream. Nothing they send decodes, yet
 * each is a new source address to the receiver's link.
 *
 * Failed before the fix: the UDP link kept 64 sources and forgot the least
 * recently heard, the live sender too; its next datagram got a new PeerId,
 * which the session took for another address: ~20 of 38 keyframes lost, the
 * session restarted by a takeover after 1.5 s of "silence", frames shown
 * twice. Now the live sender's source is confirmed (Link::confirmPeer) and
 * kept through the flood.
 */
TEST(Attacks, NewcomerFloodCostsTheLiveStreamNothing)
{
	REQUIRE_LONG_CLIP();
	const ScratchDir scratchDir("newcomer-flood");
	const fs::path &dir = scratchDir.path;
	const uint16_t port = pickPort();
	Child rx("facewire-receiver", receiverArgs(udp(port), dir), (dir / "rx.log").string());
	ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);
	Child tx("facewire-sender", senderArgs(udp(port), dir), (dir / "tx.log").string());
	ASSERT_TRUE(waitUntil([&] { return streaming(dir); }, Ms(30000))) << logs(dir);

	constexpr int kSources = 100;
	std::vector<std::unique_ptr<UdpPeer>> sources;
	for (int i = 0; i < kSources; ++i)
		sources.push_back(std::make_unique<UdpPeer>());
	const Bytes garbage = { 0x42 };
	const auto end = SteadyClock::now() + std::chrono::seconds(3);
	while (SteadyClock::now() < end) {
		for (auto &s : sources)
			s->sendTo(port, garbage);
		std::this_thread::sleep_for(Ms(10));
	}
	expectWholeStream(tx, rx, dir);
}

/*
 * Beyond the list: the frame window ("a keyframe may name a frame at most
 * 10 s ahead") at work on a session of the attacker's own, at an idle
 * receiver: keyframes every 20 ms, each 290 frames (9.7 s) past the last.
 * The stream's clock has run 3 s, so the receiver should refuse most of
 * them and render about 3 s of frames plus at most one 10 s backlog, not
 * play the attacker's frame numbers at many times real time.
 *
 * Failed before the fix: the window was anchored on the newest frame
 * accepted, so each datagram moved it 10 s on: none refused, ~1200 frames
 * rendered in 3 s (a core busy, ~460 MB of y4m). Now it is anchored once,
 * on the session's first record.
 */
TEST(Attacks, KeyframesRacingAheadAreRefusedNotRendered)
{
	const ScratchDir scratchDir("racing-frames");
	const fs::path &dir = scratchDir.path;
	const uint16_t port = pickPort();
	Child rx("facewire-receiver", receiverArgs(udp(port), dir, false), (dir / "rx.log").string());
	ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);
	UdpPeer attacker;
	const uint32_t id = 0x0badf00du;
	uint32_t seq = 0;
	const auto t0 = SteadyClock::now();
	attacker.sendTo(port, keyframe(id, seq++, { 0u }));
	for (const Bytes &b : rawStream(id, seq, 512, 512, jpegTexture())) {
		attacker.sendTo(port, b);
		seq++;
	}
	uint32_t frame = 0;
	while (SteadyClock::now() < t0 + std::chrono::seconds(3)) {
		frame += 290;
		attacker.sendTo(port, keyframe(id, seq++, { frame }));
		std::this_thread::sleep_for(Ms(20));
	}
	const auto [took, code] = timeSigint(rx);
	EXPECT_EQ(code, 0);
	EXPECT_LT(took, kSigintLimit);
	const double elapsed = std::chrono::duration<double>(SteadyClock::now() - t0).count();
	const json rxs = readJson(dir / "rx.json");
	const long rendered = field(rxs, { "frames", "rendered" });
	EXPECT_GT(field(rxs, { "refused", "frames_out_of_window" }), 0) << rxs.dump(1);
	EXPECT_LE(rendered, static_cast<long>(30 * (elapsed + 10 + 1)))
		<< "rendered " << rendered << " frames (" << y4mFrameCount(dir / "out.y4m") << " in the y4m) in "
		<< elapsed << " s; the attacker's frame numbers reached " << frame << rxs.dump(1);
	RecordProperty("rendered", std::to_string(rendered));
}

/*
 * Beyond the list: the 3x budget bounds what an unproven address gets, not
 * what answering it costs the stream. On a 16 kbit/s link, eight addresses
 * that know the session id and a recent sequence (a tap here: anyone on
 * the path, or any member of a multicast group) each send a HEARTBEAT and
 * a REQUEST SESSION every 100 ms. Their challenge replies and the SESSIONs
 * they bring forward are charged to the link's one-second window, which
 * the texture only gets what is left of. The stream must still come as it
 * does without them (Daemons.SixteenKbitLink...: texture within 8 s).
 *
 * Failed before the fix: the texture took 12-15 s instead of ~4, every one of
 * the 300 frames was shown without it, keyframes waited up to 1.2 s. Now all
 * unproven peers share 5% of the link and bring SESSION forward at most once
 * a second.
 */
TEST(Attacks, UnprovenAddressesDoNotEatAThinLinksRate)
{
	REQUIRE_LONG_CLIP();
	const ScratchDir scratchDir("rate-eaten");
	const fs::path &dir = scratchDir.path;
	const uint16_t port = pickPort();
	Child rx("facewire-receiver", receiverArgs(udp(port), dir), (dir / "rx.log").string());
	ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);
	Tap tap(port);
	Child tx("facewire-sender", senderArgs(udp(tap.port()), dir, 300, { "--max-kbps", "16" }),
		 (dir / "tx.log").string());
	ASSERT_TRUE(waitUntil([&] { return tap.sawSession(); }, Ms(30000))) << logs(dir);
	std::vector<std::unique_ptr<UdpPeer>> attackers;
	for (int i = 0; i < 8; ++i)
		attackers.push_back(std::make_unique<UdpPeer>());
	uint32_t seq = 1;
	const auto end = SteadyClock::now() + std::chrono::seconds(9);
	while (SteadyClock::now() < end && !tx.exited()) {
		const auto live = tap.live();
		for (auto &a : attackers) {
			proto::Heartbeat hb;
			hb.role = proto::PeerRole::Receiver;
			hb.echoSequence = live->newestSequence;
			hb.challenge = seq;
			a->sendTo(live->senderPort, encode(live->session, seq++, proto::Message{ hb }));
			a->sendTo(live->senderPort,
				  encode(live->session, seq++, proto::Message{ proto::Request{ proto::kRequestSession } }));
		}
		std::this_thread::sleep_for(Ms(100));
	}
	expectWholeStream(tx, rx, dir);
	const json txs = readJson(dir / "tx.json"), rxs = readJson(dir / "rx.json");
	EXPECT_LE(field(txs, { "max_window_bytes" }), 2000);
	EXPECT_EQ(field(txs, { "keyframes_dropped" }), 0) << txs.dump(1);
	ASSERT_TRUE(rxs.contains("texture_ms") && rxs["texture_ms"].is_number()) << rxs.dump(1);
	EXPECT_LT(rxs["texture_ms"].get<double>(), 8000.0)
		<< "heartbeats " << part(txs, { "sent", "heartbeat" }) << ", sessions " << part(txs, { "sent", "session" })
		<< "; " << part(txs, { "handshake" });
}

/*
 * Beyond the list: an idle receiver follows the first sender it hears,
 * proven or not. A forger that got there first and never answers the
 * receiver's challenge (it may not even receive at the address it sends
 * from) keeps sending its own session, a datagram every 200 ms; then the
 * real sender comes and proves its path. The proven one should get the
 * receiver; an unproven squatter should not hold it for as long as it
 * likes.
 *
 * Failed before the fix: the squatter kept the receiver. Now a live sender
 * that has not echoed the challenge within a second gives way to a newcomer
 * that has.
 */
TEST(Attacks, AnUnprovenFirstSenderDoesNotHoldAnIdleReceiver)
{
	REQUIRE_LONG_CLIP();
	const ScratchDir scratchDir("idle-squatter");
	const fs::path &dir = scratchDir.path;
	const uint16_t port = pickPort();
	Child rx("facewire-receiver", receiverArgs(udp(port), dir), (dir / "rx.log").string());
	ASSERT_TRUE(waitUntil([&] { return listening(dir / "rx.log"); }, Ms(10000))) << logs(dir);
	std::atomic<bool> running{ true };
	std::thread squatter([&] {
		UdpPeer attacker;
		const uint32_t id = 0x5ca77e25u;
		uint32_t seq = 0;
		while (running) {
			attacker.sendTo(port, rawSession(id, seq++, 512, 512));
			attacker.sendTo(port, keyframe(id, seq, { seq * 3 }));
			seq++;
			std::this_thread::sleep_for(Ms(200));
		}
	});
	std::this_thread::sleep_for(Ms(500));
	Child tx("facewire-sender", senderArgs(udp(port), dir, 150), (dir / "tx.log").string());
	const int txCode = tx.wait(Ms(60000));
	const int rxCode = rx.wait(Ms(5000));
	running = false;
	squatter.join();
	EXPECT_EQ(txCode, 0) << logs(dir);
	EXPECT_EQ(rxCode, 0) << "the receiver never left on the real sender's BYE" << logs(dir);
	const json txs = readJson(dir / "tx.json"), rxs = readJson(dir / "rx.json");
	bool realShown = false;
	if (rxs.is_object() && txs.is_object() && rxs.contains("session_timings"))
		for (const json &t : rxs["session_timings"])
			realShown = realShown || (t.value("session_id", "") == txs.value("session_id", "?") &&
						  t.contains("first_frame_s") && t["first_frame_s"].is_number());
	EXPECT_TRUE(realShown) << "the real session was never shown" << rxs.dump(1) << logs(dir);
}
