/* SPDX-License-Identifier: MIT */
/* facewire-sender and facewire-receiver as separate processes on 127.0.0.1. */
#include "daemon_harness.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <nlohmann/json.hpp>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

namespace {

using namespace facewire_test;

const Y4m &offline()
{
	static const Y4m y = [] {
		const fs::path out = scratch() / "offline.y4m";
		const std::string cmd = (kBin / "facewire-eval").string() + " -q --input " + clip().string() +
					" --frames " + std::to_string(kFrames) + " --y4m " + out.string() +
					" --json " + (scratch() / "offline.json").string() + " 2>/dev/null";
		EXPECT_EQ(std::system(cmd.c_str()), 0);
		return readY4m(out);
	}();
	return y;
}

/* The clip's own first frames, as the y4m sinks write them (I420), to score against. */
const Y4m &input()
{
	static const Y4m y = [] {
		const fs::path out = scratch() / "input.y4m";
		const std::string cmd = "ffmpeg -loglevel error -y -i " + clip().string() + " -frames:v " +
					std::to_string(kFrames) + " -pix_fmt yuv420p -f yuv4mpegpipe " + out.string();
		EXPECT_EQ(std::system(cmd.c_str()), 0);
		return readY4m(out);
	}();
	return y;
}

struct PairRun {
	int senderCode = -1, receiverCode = -1;
	Y4m out;
	json rxStats;
};

/* A receiver on `listen`, a sender to `dest` (maybe through a relay), both to completion. */
PairRun runPair(const std::string &name, const std::string &listen, const std::string &dest,
	    std::vector<std::string> rxExtra = {}, std::vector<std::string> txExtra = {})
{
	PairRun r;
	const fs::path y4m = scratch() / (name + ".y4m"), stats = scratch() / (name + "-rx.json");
	std::vector<std::string> rxArgs = { "--listen", listen, "--sink", "y4m:" + y4m.string(), "--exit-after-bye",
					    "--stats-json", stats.string(), "--stats-interval", "0" };
	rxArgs.insert(rxArgs.end(), rxExtra.begin(), rxExtra.end());
	Process rx("facewire-receiver", rxArgs, (scratch() / (name + "-rx.log")).string());
	std::this_thread::sleep_for(std::chrono::milliseconds(300));
	std::vector<std::string> txArgs = { "--input", clip().string(), "--dest", dest };
	if (std::find(txExtra.begin(), txExtra.end(), "--frames") == txExtra.end())
		txArgs.insert(txArgs.end(), { "--frames", std::to_string(kFrames) });
	txArgs.insert(txArgs.end(), txExtra.begin(), txExtra.end());
	Process tx("facewire-sender", txArgs, (scratch() / (name + "-tx.log")).string());
	/* Thin-link runs go on after their input until the texture is in: 20 s or so, twice that under TSan. */
	r.senderCode = tx.wait(std::chrono::seconds(30) * std::max(1, timingSlack() / 2));
	r.receiverCode = rx.wait(std::chrono::seconds(10));
	r.out = readY4m(y4m);
	if (fs::exists(stats)) {
		std::ifstream in(stats);
		r.rxStats = json::parse(in, nullptr, false);
	}
	return r;
}

} /* namespace */

TEST(Daemons, UdpLosslessEqualsTheOfflineReconstruction)
{
	REQUIRE_CLIP();
	const int port = freePort();
	const PairRun r = runPair("udp", "udp://127.0.0.1:" + std::to_string(port), "udp://127.0.0.1:" + std::to_string(port));
	ASSERT_EQ(r.senderCode, 0);
	ASSERT_EQ(r.receiverCode, 0);
	ASSERT_EQ(r.out.frames.size(), offline().frames.size());
	EXPECT_GT(meanPsnr(r.out, offline()), 50.0);
	EXPECT_EQ(r.rxStats["keyframes"]["lost"].get<int>(), 0);
	EXPECT_EQ(r.rxStats["frames"]["without_texture"].get<int>(), 0);
	/* Capture at the sender to display here: at most the lookahead plus 40 ms (the target). */
	const json &lat = r.rxStats["latency_ms"];
	ASSERT_EQ(lat["frames"].get<int>(), kFrames) << lat.dump();
	EXPECT_LE(lat["p50"].get<double>(), lat["lookahead_ms"].get<double>() + 40.0) << lat.dump();
	/* The tail gets some room for a loaded 2-core machine (measured: p90 within the target too). */
	EXPECT_LE(lat["p90"].get<double>(), lat["lookahead_ms"].get<double>() + 70.0) << lat.dump();
	/* Frames are not shown before they can be: never ahead of the playout delay by more than a frame. */
	EXPECT_GE(lat["p50"].get<double>(), lat["playout_delay_ms"].get<double>() - 34.0) << lat.dump();
}

TEST(Daemons, TcpLosslessEqualsTheOfflineReconstruction)
{
	REQUIRE_CLIP();
	const int port = freePort();
	const PairRun r = runPair("tcp", "tcp://127.0.0.1:" + std::to_string(port), "tcp://127.0.0.1:" + std::to_string(port));
	ASSERT_EQ(r.senderCode, 0);
	ASSERT_EQ(r.receiverCode, 0);
	ASSERT_EQ(r.out.frames.size(), offline().frames.size());
	EXPECT_GT(meanPsnr(r.out, offline()), 50.0);
}

TEST(Daemons, MulticastWithoutReturnPath)
{
	REQUIRE_CLIP();
	const std::string group = "udp://239.255.42.7:" + std::to_string(freePort());
	const PairRun r = runPair("mcast", group, group, { "--no-return-path" });
	ASSERT_EQ(r.senderCode, 0);
	if (r.receiverCode != 0 || r.out.frames.empty())
		GTEST_SKIP() << "multicast not usable here (receiver exit " << r.receiverCode << ")";
	EXPECT_EQ(r.out.frames.size(), offline().frames.size());
	EXPECT_GT(meanPsnr(r.out, offline()), 50.0);
}

TEST(Daemons, TenPercentLossThroughTheRelayLosesNoFrame)
{
	REQUIRE_CLIP();
	const int rxPort = freePort(), relayPort = freePort();
	Process relay("facewire-impair",
		      { "--listen", "udp://127.0.0.1:" + std::to_string(relayPort), "--forward",
			"udp://127.0.0.1:" + std::to_string(rxPort), "--loss", "0.1", "--reorder", "0.05", "--duplicate",
			"0.02", "--delay-ms", "5", "--jitter-ms", "5", "--seed", "7" },
		      (scratch() / "relay.log").string());
	std::this_thread::sleep_for(std::chrono::milliseconds(200));
	/* Lost texture fragments are repaired by NACK: give the repairs time before BYE. */
	const PairRun r = runPair("lossy", "udp://127.0.0.1:" + std::to_string(rxPort),
			      "udp://127.0.0.1:" + std::to_string(relayPort), {}, { "--linger", "4" });
	relay.signal(SIGTERM);
	relay.wait(std::chrono::seconds(5));
	ASSERT_EQ(r.senderCode, 0);
	ASSERT_EQ(r.receiverCode, 0) << "receiver did not finish (BYE lost three times?)";
	ASSERT_EQ(r.out.frames.size(), offline().frames.size());
	EXPECT_EQ(r.rxStats["frames"]["without_texture"].get<int>(), 0);
	/* Redundancy carries lost keyframes: the output stays close to the lossless one ... */
	EXPECT_GT(meanPsnr(r.out, offline()), 35.0);
	/* ... and against the input it is within 1 dB of what the lossless run gets. */
	const Y4m &in = input();
	ASSERT_EQ(in.frames.size(), offline().frames.size());
	const double lossless = meanPsnr(offline(), in), lossy = meanPsnr(r.out, in);
	EXPECT_GE(lossy, lossless - 1.0) << "lossless " << lossless << " dB, 10% loss " << lossy << " dB";
	RecordProperty("psnr_lossless_db", std::to_string(lossless));
	RecordProperty("psnr_loss10_db", std::to_string(lossy));
}

/* The operating point fills in the keyframe flags not given, on the command line or in --config (the log says what it took). */
TEST(Daemons, TheOperatingPointLeavesFlagsGivenByHandAlone)
{
	REQUIRE_CLIP();
	const fs::path config = scratch() / "op.toml";
	std::ofstream(config) << "lookahead = 6\n";
	int run = 0;
	auto keyframesLine = [&](std::vector<std::string> extra) {
		const fs::path log = scratch() / ("op" + std::to_string(run++) + ".log");
		std::vector<std::string> args = { "--input", clip().string(), "--dest",
						  "udp://127.0.0.1:" + std::to_string(freePort()), "--frames", "3", "--linger", "0" };
		args.insert(args.end(), extra.begin(), extra.end());
		Process tx("facewire-sender", args, log.string());
		EXPECT_EQ(tx.wait(std::chrono::seconds(60) * timingSlack()), 0);
		std::ifstream in(log);
		for (std::string line; std::getline(in, line);)
			if (line.find("keyframes:") != std::string::npos)
				return line;
		return std::string("no keyframes: line in ") + log.string();
	};
	auto has = [](const std::string &line, const std::string &part) {
		return line.find(part) != std::string::npos ? ::testing::AssertionSuccess()
							    : ::testing::AssertionFailure() << line;
	};
	EXPECT_TRUE(has(keyframesLine({}), "paper point, paper selector, N = 5, 1 px steps, 0 px slack"));
	EXPECT_TRUE(has(keyframesLine({ "--operating-point", "thin" }),
			"thin point, error-bounded selector, N = 7, bound 14 px, 1.5 px steps, 1 px slack"));
	EXPECT_TRUE(has(keyframesLine({ "--operating-point", "thin", "-N", "5", "--quant-step", "1" }),
			"thin point, error-bounded selector, N = 5, bound 14 px, 1 px steps, 1 px slack"));
	EXPECT_TRUE(has(keyframesLine({ "--operating-point", "thin", "--config", config.string() }), "N = 6,"));
	EXPECT_TRUE(has(keyframesLine({ "--operating-point", "thin", "--selector", "even" }), "thin point, even selector, N = 7, 1.5"));
}

TEST(Daemons, GarbageAtTheReceiverPortIsCountedNotFatal)
{
	REQUIRE_CLIP();
	const int port = freePort();
	std::thread spam([port] {
		const int fd = socket(AF_INET, SOCK_DGRAM, 0);
		sockaddr_in a{};
		a.sin_family = AF_INET;
		a.sin_port = htons(static_cast<uint16_t>(port));
		a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
		std::mt19937 rng(5);
		std::this_thread::sleep_for(std::chrono::milliseconds(500));
		for (int i = 0; i < 300; ++i) {
			std::vector<uint8_t> junk(1 + rng() % 1400);
			for (auto &b : junk)
				b = static_cast<uint8_t>(rng());
			if (i % 3 == 0 && junk.size() > 2) {
				junk[0] = 0xfc; /* a plausible magic, to get past the first check */
				junk[1] = 0x13;
			}
			sendto(fd, junk.data(), junk.size(), 0, reinterpret_cast<sockaddr *>(&a), sizeof(a));
			std::this_thread::sleep_for(std::chrono::milliseconds(5));
		}
		close(fd);
	});
	const PairRun r = runPair("garbage", "udp://127.0.0.1:" + std::to_string(port), "udp://127.0.0.1:" + std::to_string(port));
	spam.join();
	ASSERT_EQ(r.receiverCode, 0);
	ASSERT_EQ(r.out.frames.size(), offline().frames.size());
	EXPECT_GT(meanPsnr(r.out, offline()), 50.0);
	EXPECT_GT(r.rxStats["malformed"].get<int>(), 100);
}

TEST(Daemons, EncryptedModeWorksAndAWrongKeyGetsNothing)
{
	REQUIRE_CLIP();
	const fs::path key = scratch() / "key", wrong = scratch() / "wrong";
	std::ofstream(key) << std::string(64, 'a') << "\n";
	std::ofstream(wrong) << std::string(64, 'b') << "\n";
	chmod(key.c_str(), 0600);
	chmod(wrong.c_str(), 0600);
	const int port = freePort();
	const std::string addr = "udp://127.0.0.1:" + std::to_string(port);
	const PairRun r = runPair("secure", addr, addr, { "--key-file", key.string() }, { "--key-file", key.string() });
	ASSERT_EQ(r.senderCode, 0);
	ASSERT_EQ(r.receiverCode, 0);
	ASSERT_EQ(r.out.frames.size(), offline().frames.size());
	EXPECT_GT(meanPsnr(r.out, offline()), 50.0);

	const int port2 = freePort();
	const std::string addr2 = "udp://127.0.0.1:" + std::to_string(port2);
	const PairRun w = runPair("wrongkey", addr2, addr2, { "--key-file", wrong.string() }, { "--key-file", key.string() });
	EXPECT_EQ(w.senderCode, 0);
	EXPECT_EQ(w.receiverCode, -1); /* no session ever started: no BYE either */
	EXPECT_TRUE(w.out.frames.empty());
}

TEST(Daemons, BadArgumentsAreClearErrors)
{
	auto code = [](const std::string &tool, std::vector<std::string> args) {
		Process p(tool, std::move(args), (scratch() / "bad.log").string());
		return p.wait(std::chrono::seconds(20));
	};
	EXPECT_EQ(code("facewire-sender", { "--input", "x" }), 2);
	EXPECT_EQ(code("facewire-receiver", { "--listen", "udp://127.0.0.1:1", "--bogus" }), 2);
	EXPECT_EQ(code("facewire-sender", { "--input", "/nonexistent.mp4", "--dest", "udp://127.0.0.1:9" }), 3);
	/* Cameras: a missing device, a node that is no camera, and a malformed mode are clear errors. */
	EXPECT_EQ(code("facewire-sender", { "--input", "v4l2:/dev/video-none", "--dest", "udp://127.0.0.1:9" }), 3);
	EXPECT_EQ(code("facewire-sender", { "--input", "v4l2:/dev/null", "--dest", "udp://127.0.0.1:9" }), 3);
	EXPECT_EQ(code("facewire-sender", { "--input", "v4l2:/dev/video0", "--dest", "udp://127.0.0.1:9", "--camera-size", "big" }), 2);
	EXPECT_EQ(code("facewire-sender", { "--input", "v4l2:/dev/video0", "--dest", "udp://127.0.0.1:9", "--camera-format", "rgb" }), 2);
	EXPECT_EQ(code("facewire-sender", { "--input", "x.mp4", "--dest", "udp://127.0.0.1:9", "--texture-repeat", "-1" }), 2);
	EXPECT_EQ(code("facewire-sender", { "--input", "x.mp4", "--dest", "udp://127.0.0.1:9", "--texture-repeat", "0.001" }), 2);
	EXPECT_EQ(code("facewire-sender", { "--input", "x.mp4", "--dest", "udp://127.0.0.1:9", "--max-delay-ms", "1001" }), 2);
	EXPECT_EQ(code("facewire-sender", { "--input", "x.mp4", "--dest", "udp://127.0.0.1:9", "--operating-point", "fast" }), 2);
	EXPECT_EQ(code("facewire-sender", { "--input", "x.mp4", "--dest", "udp://127.0.0.1:9", "--wire-version", "3" }), 2);
	/* The secure mode speaks v1 until sealing v2 is specified: asking for v2 with a key is a usage error. */
	EXPECT_EQ(code("facewire-sender", { "--input", "x.mp4", "--dest", "udp://127.0.0.1:9", "--key-env", "FACEWIRE_TEST_KEY",
					    "--wire-version", "2" }),
		  2);
	/* CLI::Range lets NaN through (every comparison with it is false): finiteRange does not. */
	EXPECT_EQ(code("facewire-sender", { "--input", "x.mp4", "--dest", "udp://127.0.0.1:9", "--quant-step", "nan" }), 2);
	EXPECT_EQ(code("facewire-sender", { "--input", "x.mp4", "--dest", "udp://127.0.0.1:9", "--texture-repeat", "nan" }), 2);
	EXPECT_EQ(code("facewire-receiver", { "--listen", "udp://127.0.0.1:9", "--jitter-ms", "nan" }), 2);
	{
		const fs::path log = scratch() / "list.log", out = scratch() / "list.out";
		Process list("facewire-sender", { "--list-devices" }, log.string(), out.string());
		EXPECT_EQ(list.wait(std::chrono::seconds(20)), 0);
		std::ifstream in(out);
		const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
		bool anyVideo = false;
		for (const auto &e : fs::directory_iterator("/dev"))
			anyVideo = anyVideo || e.path().filename().string().rfind("video", 0) == 0;
		if (!anyVideo)
			EXPECT_NE(text.find("no cameras found"), std::string::npos) << text;
		else
			EXPECT_FALSE(text.empty());
	}
	EXPECT_EQ(code("facewire-receiver", { "--listen", "udp://nohost", }), 4);
	EXPECT_EQ(code("facewire-receiver", { "--listen", "udp://127.0.0.1:9", "--sink", "bogus:x" }), 3);
	const fs::path open = scratch() / "openkey";
	std::ofstream(open) << std::string(64, 'a') << "\n";
	chmod(open.c_str(), 0644);
	EXPECT_EQ(code("facewire-receiver", { "--listen", "udp://127.0.0.1:9", "--key-file", open.string() }), 5);
	/* Config files: a misspelt key and a missing file are usage errors; a good one is taken. */
	const fs::path badCfg = scratch() / "bad.toml", goodCfg = scratch() / "good.toml";
	std::ofstream(badCfg) << "listen = \"udp://127.0.0.1:9\"\nsinkk = [\"y4m:-\"]\n";
	EXPECT_EQ(code("facewire-receiver", { "--config", badCfg.string() }), 2);
	EXPECT_EQ(code("facewire-receiver", { "--config", (scratch() / "missing.toml").string() }), 2);
	std::ofstream(goodCfg) << "listen = \"udp://nohost:9\"\n";
	EXPECT_EQ(code("facewire-receiver", { "--config", goodCfg.string() }), 4); /* parsed, then the address fails */
	/* Port in use: a second receiver on the same port. */
	const int port = freePort();
	Process first("facewire-receiver", { "--listen", "udp://127.0.0.1:" + std::to_string(port) },
		      (scratch() / "first.log").string());
	std::this_thread::sleep_for(std::chrono::milliseconds(300));
	EXPECT_EQ(code("facewire-receiver", { "--listen", "udp://127.0.0.1:" + std::to_string(port) }), 4);
	first.signal(SIGTERM);
	EXPECT_EQ(first.wait(std::chrono::seconds(5)), 0);
}

TEST(Daemons, ThirtyPercentLossKeepsTheReceiverRendering)
{
	REQUIRE_CLIP();
	const int rxPort = freePort(), relayPort = freePort();
	Process relay("facewire-impair",
		      { "--listen", "udp://127.0.0.1:" + std::to_string(relayPort), "--forward",
			"udp://127.0.0.1:" + std::to_string(rxPort), "--loss", "0.3", "--seed", "11" },
		      (scratch() / "relay30.log").string());
	std::this_thread::sleep_for(std::chrono::milliseconds(200));
	const PairRun r = runPair("loss30", "udp://127.0.0.1:" + std::to_string(rxPort),
				  "udp://127.0.0.1:" + std::to_string(relayPort), {}, { "--linger", "4" });
	relay.signal(SIGTERM);
	relay.wait(std::chrono::seconds(5));
	ASSERT_EQ(r.senderCode, 0);
	/* It either saw a BYE and exited 0, or was still running (all three BYEs lost): never a crash. */
	EXPECT_TRUE(r.receiverCode == 0 || r.receiverCode == -1) << r.receiverCode;
	EXPECT_GT(r.out.frames.size(), offline().frames.size() / 2);
	EXPECT_LE(r.out.frames.size(), offline().frames.size());
}

TEST(Daemons, ReceiverAndSenderRestartsRecover)
{
	/* The first sender must outlive both receivers' changes: 8 s of input, not the 2 s fallback clip. */
	if (longClip().empty())
		GTEST_SKIP() << "no clip: neither ../shared nor facewire-make-demo";
	const int port = freePort();
	const std::string addr = "udp://127.0.0.1:" + std::to_string(port);
	const fs::path first = scratch() / "restart-a.y4m", second = scratch() / "restart-b.y4m";
	/* A sender with a long input; the first receiver goes away after 1.5 s, a new one takes over. */
	Process tx("facewire-sender", { "--input", longClip().string(), "--frames", "240", "--dest", addr },
		   (scratch() / "restart-tx.log").string());
	{
		Process rxA("facewire-receiver", { "--listen", addr, "--sink", "y4m:" + first.string(), "--stats-interval", "0" },
			    (scratch() / "restart-a.log").string());
		/*
		 * 1.5 s of stream from the sender's first frame: its start-up
		 * (loading the landmark model, 1-3 s on a busy machine) is not the
		 * receiver's to count.
		 */
		const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
		while (readY4m(first).frames.empty() && std::chrono::steady_clock::now() < deadline)
			std::this_thread::sleep_for(std::chrono::milliseconds(50));
		std::this_thread::sleep_for(std::chrono::milliseconds(1500));
		rxA.signal(SIGTERM);
		EXPECT_EQ(rxA.wait(std::chrono::seconds(5)), 0);
	}
	const fs::path rxBStats = scratch() / "restart-b.json";
	Process rxB("facewire-receiver", { "--listen", addr, "--sink", "y4m:" + second.string(), "--exit-after-bye",
					  "--stats-interval", "0", "--stats-json", rxBStats.string() },
		    (scratch() / "restart-b.log").string());
	/* The sender restarts too, mid-stream (a crash: no BYE), with a new session id. */
	std::this_thread::sleep_for(std::chrono::milliseconds(2500));
	tx.signal(SIGKILL);
	tx.wait(std::chrono::seconds(5));
	const auto beforeSecondSender = readY4m(second).frames.size();
	Process tx2("facewire-sender", { "--input", clip().string(), "--frames", "60", "--dest", addr },
		    (scratch() / "restart-tx2.log").string());
	EXPECT_EQ(tx2.wait(std::chrono::seconds(30)), 0);
	EXPECT_EQ(rxB.wait(std::chrono::seconds(10)), 0);
	const Y4m a = readY4m(first), b = readY4m(second);
	EXPECT_GT(a.frames.size(), 20u);
	/* Of the ~2.5 s (75 frames) the new receiver had with the first sender, it lost under a second. */
	EXPECT_GT(beforeSecondSender, 45u);
	/* And after the sender's restart it followed the new session to its BYE. */
	EXPECT_GE(b.frames.size(), beforeSecondSender + 45);

	/*
	 * Recovery within a second, both ways. The receiver restart: from its
	 * own start (the stream was flowing) to its first reconstructed frame.
	 * The sender restart: from the new session's first datagram to the
	 * first frame reconstructed from it (the sender's own start-up, mostly
	 * loading the landmark model, comes before that and is its own).
	 */
	const json stats = readJson(rxBStats);
	ASSERT_TRUE(stats.contains("session_timings")) << stats.dump();
	const json &t = stats["session_timings"];
	ASSERT_EQ(t.size(), 2u) << t.dump();
	ASSERT_FALSE(t[0]["first_frame_s"].is_null()) << t.dump();
	EXPECT_LT(t[0]["first_frame_s"].get<double>(), 1.0) << t.dump();
	ASSERT_FALSE(t[1]["first_frame_s"].is_null()) << t.dump();
	EXPECT_LT(t[1]["first_frame_s"].get<double>() - t[1]["heard_s"].get<double>(), 1.0) << t.dump();
}

/*
 * Held up to 300 ms for company. Wire v2's SESSION tells the receiver, which
 * adds it to its playout delay; with v1 the operator raises --jitter-ms.
 */
TEST(Daemons, KeyframesSharingDatagramsAllArrive)
{
	REQUIRE_CLIP();
	for (const int version : { 2, 1 }) {
		SCOPED_TRACE("wire version " + std::to_string(version));
		const int port = freePort();
		const std::string addr = "udp://127.0.0.1:" + std::to_string(port);
		const std::string name = "held-v" + std::to_string(version);
		const fs::path txStats = scratch() / (name + "-tx.json");
		const std::vector<std::string> rxArgs = version == 1 ? std::vector<std::string>{ "--jitter-ms", "325" }
								      : std::vector<std::string>{};
		const PairRun r = runPair(name, addr, addr, rxArgs,
					  { "--frames", "120", "--max-delay-ms", "300", "--wire-version", std::to_string(version),
					    "--stats-json", txStats.string() });
		ASSERT_EQ(r.senderCode, 0);
		ASSERT_EQ(r.receiverCode, 0);
		const json tx = readJson(txStats);
		EXPECT_EQ(tx["wire_version"].get<int>(), version);
		const int keyframes = tx["keyframes"].get<int>();
		EXPECT_EQ(static_cast<int>(r.out.frames.size()), tx["frames"].get<int>());
		EXPECT_EQ(r.rxStats["keyframes"]["received"].get<int>(), keyframes);
		EXPECT_EQ(r.rxStats["keyframes"]["lost"].get<int>(), 0);
		EXPECT_EQ(r.rxStats["unknown_tag"].get<int>(), 0);
		EXPECT_EQ(r.rxStats["latency_ms"]["max_delay_ms"].get<int>(), version == 2 ? 300 : 0);
		/* Either way the playout waits for the held keyframes: none is played late (skipped). */
		EXPECT_GE(r.rxStats["latency_ms"]["playout_delay_ms"].get<double>(), 300.0 + 166.0);
		EXPECT_EQ(r.rxStats["frames"]["skipped"].get<int>(), 0);
		/* Keyframes 2-5 frames (67-167 ms) apart, held up to 300 ms: two or three to a datagram. */
		EXPECT_LT(tx["sent"]["keyframe"]["datagrams"].get<int>(), keyframes * 6 / 10) << tx.dump();
		/*
		 * How long the longest keyframe was held is a wall-clock figure (the
		 * poll timer's lateness under load is in it: 322 ms once on a busy
		 * 2-core machine): reported, not judged. The hold itself is bounded
		 * by SessionLink.KeyframesShareDatagramsWithinMaxDelay on a
		 * simulated clock.
		 */
		RecordProperty("max_keyframe_delay_ms", std::to_string(tx["max_keyframe_delay_ms"].get<double>()));
	}
}

TEST(Daemons, ShapeModelKeyframesAllArrive)
{
	REQUIRE_CLIP();
	const int port = freePort();
	const std::string addr = "udp://127.0.0.1:" + std::to_string(port);
	const fs::path txStats = scratch() / "shape-tx.json";
	/* 15 s: the first model after 32 keyframes, then MODEL records once the receiver reports holding it. */
	const PairRun r = runPair("shape", addr, addr, {}, { "--frames", "450", "--shape-model", "--stats-json", txStats.string() });
	ASSERT_EQ(r.senderCode, 0);
	ASSERT_EQ(r.receiverCode, 0);
	const json tx = readJson(txStats);
	ASSERT_TRUE(tx.contains("shape_model")) << tx.dump();
	EXPECT_GE(tx["shape_model"]["models_set"].get<int>(), 1);
	EXPECT_GT(tx["shape_model"]["model_records"].get<int>(), 0);
	EXPECT_GE(r.rxStats["models_received"].get<int>(), 1);
	EXPECT_EQ(r.rxStats["model_errors"].get<int>(), 0);
	EXPECT_EQ(r.rxStats["unknown_model"].get<int>(), 0);
	EXPECT_EQ(r.rxStats["keyframes"]["received"].get<int>(), tx["keyframes"].get<int>());
	EXPECT_EQ(r.rxStats["keyframes"]["lost"].get<int>(), 0);
	EXPECT_EQ(static_cast<int>(r.out.frames.size()), tx["frames"].get<int>());
}

TEST(Daemons, FourKbitLinkShowsACoarseTextureFirst)
{
	REQUIRE_CLIP();
	const int port = freePort();
	const std::string addr = "udp://127.0.0.1:" + std::to_string(port);
	const fs::path txStats = scratch() / "k4-tx.json";
	/*
	 * A progressive, cropped texture (docs/protocol.md 11.16): a coarse layer
	 * first, then the finest. 2 KB in all (not the default 4) and 3 s of
	 * input, so that it is in well within the run's 30 s, under TSan too
	 * (27 s with 5 s of input): beside the keyframes 4 kbit/s carry the rest
	 * at a fragment every second or two, after the input at the whole link.
	 */
	const PairRun r = runPair("k4", addr, addr, {},
				  { "--frames", "90", "--max-kbps", "4", "--texture-bytes", "2000", "--stats-json",
				    txStats.string() });
	ASSERT_EQ(r.senderCode, 0);
	ASSERT_EQ(r.receiverCode, 0);
	const json tx = readJson(txStats);
	/* Below 12 kbit/s the keyframes take the thin point unless told otherwise. */
	EXPECT_EQ(tx["operating_point"], "thin");
	EXPECT_LE(tx["max_window_bytes"].get<int>(), 500);
	EXPECT_EQ(tx["texture"]["layers"].get<int>(), 2) << tx["texture"].dump();
	EXPECT_LE(tx["texture"]["first_layer_bytes"].get<int>(), 500);
	EXPECT_LE(tx["texture"]["bytes"].get<int>(), 2000);
	ASSERT_TRUE(tx["texture"]["crop"].is_array()) << tx["texture"].dump();
	EXPECT_EQ(r.rxStats["refused"]["textures_over_limits"].get<int>(), 0);
	/*
	 * Both layers shown, the first soon: the link's windows put it at about
	 * 1 s (SessionLinkV2.TheCoarseLayerArrivesFirstOnAThinLink bounds it at
	 * 1.5 s on a simulated clock); on a loaded machine it is reported here
	 * and judged only loosely.
	 */
	EXPECT_EQ(r.rxStats["texture_layers"].get<int>(), 2);
	ASSERT_FALSE(r.rxStats["texture_first_layer_ms"].is_null());
	RecordProperty("first_layer_ms", std::to_string(r.rxStats["texture_first_layer_ms"].get<double>()));
	EXPECT_LT(r.rxStats["texture_first_layer_ms"].get<double>(), 3000.0);
	EXPECT_EQ(r.rxStats["frames"]["without_texture"].get<int>(), 0);
	EXPECT_EQ(r.rxStats["frames"]["reconstructed"].get<int>(), r.rxStats["frames"]["rendered"].get<int>());
	/*
	 * The one knob (docs/operations.md): keyframes share datagrams for up
	 * to 500 ms, the split adds up to what went, and every keyframe chosen
	 * either arrived or was dropped to fit (none lost, none a reference).
	 */
	const json &split = tx["link_split"];
	EXPECT_EQ(split["max_delay_ms"].get<int>(), 500) << split.dump();
	EXPECT_LE(split["busiest_second_kbps"].get<double>(), 4.0);
	EXPECT_EQ(split["bytes"]["total"].get<uint64_t>(), tx["sent"]["total"]["wire_bytes"].get<uint64_t>());
	EXPECT_GT(split["bytes"]["texture"].get<uint64_t>(), 0u);
	EXPECT_EQ(r.rxStats["keyframes"]["lost"].get<int>(), 0);
	EXPECT_EQ(r.rxStats["keyframes"]["missing_reference"].get<int>(), 0);
	EXPECT_EQ(r.rxStats["keyframes"]["received"].get<int>() + tx["keyframes_dropped"].get<int>(),
		  tx["keyframes"].get<int>());
}

TEST(Daemons, SixteenKbitLinkTextureInSecondsKeyframesKeepFlowing)
{
	REQUIRE_CLIP();
	const int port = freePort();
	const std::string addr = "udp://127.0.0.1:" + std::to_string(port);
	const fs::path txStats = scratch() / "k16-tx.json";
	/* 10 s of input: the texture (sized to the link) comes over a few seconds, beside the keyframes. */
	const PairRun r = runPair("k16", addr, addr, {}, { "--frames", "300", "--max-kbps", "16", "--stats-json", txStats.string() });
	ASSERT_EQ(r.senderCode, 0);
	ASSERT_EQ(r.receiverCode, 0);
	const json tx = readJson(txStats);
	ASSERT_TRUE(tx.contains("max_window_bytes")) << tx.dump();
	/* From 12 kbit/s up the paper's keyframes: the thin point's 70 ms would buy only a second of texture. */
	EXPECT_EQ(tx["operating_point"], "paper");
	/* Never over 16 kbit/s (2000 bytes in any second, UDP/IP headers counted). */
	EXPECT_LE(tx["max_window_bytes"].get<int>(), 2000);
	EXPECT_EQ(tx["keyframes_dropped"].get<int>(), 0);
	/* One layer, as before layers: 4000 B in all would be under three times a coarse layer's 2000 B. */
	EXPECT_LE(tx["texture"]["bytes"].get<int>(), 3000);
	EXPECT_EQ(tx["texture"]["layers"].get<int>(), 1);
	/* Every frame out, every keyframe in, the texture within a few seconds. */
	EXPECT_EQ(static_cast<int>(r.out.frames.size()), tx["frames"].get<int>());
	EXPECT_EQ(r.rxStats["keyframes"]["lost"].get<int>(), 0);
	EXPECT_EQ(r.rxStats["keyframes"]["received"].get<int>(), tx["keyframes"].get<int>());
	EXPECT_EQ(r.rxStats["frames"]["without_texture"].get<int>(), 0);
	ASSERT_FALSE(r.rxStats["texture_ms"].is_null());
	EXPECT_LT(r.rxStats["texture_ms"].get<double>(), 8000.0);
}
