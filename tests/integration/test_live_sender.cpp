/* SPDX-License-Identifier: MIT */
/* The sender daemon on a live camera (emulated from a clip): own clock, drops, an unplug, one session. */
#include "daemon_harness.h"

#include <opencv2/core/utility.hpp>

#include "emulated_camera.h"
#include "facewire/sender/sender_daemon.h"

using namespace facewire_test;
namespace sender = facewire::sender;

TEST(LiveSender, CameraClockGapsAndAnUnplugKeepOneSession)
{
	REQUIRE_CLIP();
	const int port = freePort();
	const std::string addr = "udp://127.0.0.1:" + std::to_string(port);
	const fs::path y4m = scratch() / "live.y4m", rxStats = scratch() / "live-rx.json", txStats = scratch() / "live-tx.json";
	Process rx("facewire-receiver",
		   { "--listen", addr, "--sink", "y4m:" + y4m.string(), "--exit-after-bye", "--stats-json", rxStats.string(),
		     "--stats-interval", "0" },
		   (scratch() / "live-rx.log").string());
	std::this_thread::sleep_for(std::chrono::milliseconds(300));

	/* 30 fps; frames 45..75 never come (a second unplugged); 90 frames analysed in all. */
	sender::SenderDaemonConfig cfg;
	cfg.input = "v4l2:/dev/emulated";
	cfg.dest = addr;
	cfg.maxFrames = 90;
	cfg.statsJson = txStats.string();
	cfg.statsIntervalSeconds = 0;
	std::string askedFor;
	cfg.openCamera = [&](const std::string &spec, const sender::CameraRequest &)
		-> facewire::common::Result<std::unique_ptr<sender::FrameSource>, std::string> {
		askedFor = spec;
		return std::unique_ptr<sender::FrameSource>(std::make_unique<EmulatedCamera>(clip().string(), 60, 30.0, 45, 75));
	};
	cv::setNumThreads(1);
	ASSERT_EQ(sender::runSenderDaemon(cfg), 0);
	EXPECT_EQ(askedFor, "v4l2:/dev/emulated");
	ASSERT_EQ(rx.wait(std::chrono::seconds(10)), 0);

	const json tx = readJson(txStats), r = readJson(rxStats);
	ASSERT_TRUE(tx.contains("last_frame")) << tx.dump();
	EXPECT_EQ(tx["frames"].get<int>(), 90);
	/* The camera went away and came back: the sender waited with its session up. */
	EXPECT_GT(tx["source_waits"].get<int>(), 0);
	EXPECT_EQ(r["sessions"].get<int>(), 1) << r.dump();
	/* Frame numbers stayed on the camera's clock: the 90 analysed frames span the gap too ... */
	const int first = tx["first_frame"].get<int>(), last = tx["last_frame"].get<int>();
	const int span = last - first + 1;
	const int analysed = tx["frames"].get<int>(), dropped = tx["frames_dropped"].get<int>();
	/* ... every number of it was analysed, dropped (analysis too slow) or never captured (unplugged). */
	EXPECT_GE(span, analysed + dropped + 30) << tx.dump();
	/* A few more may never have been captured: the camera's ring moves on while a read comes late. */
	EXPECT_LE(span, analysed + dropped + 30 + 10 * timingSlack()) << tx.dump();
	/* And the receiver played every number of that span, the gap included, once each. */
	const Y4m out = readY4m(y4m);
	EXPECT_EQ(r["frames"]["rendered"].get<int>(), static_cast<int>(out.frames.size()));
	EXPECT_GE(static_cast<int>(out.frames.size()), span - 3) << r.dump();
	EXPECT_LE(static_cast<int>(out.frames.size()), span);
	EXPECT_EQ(r["frames"]["without_texture"].get<int>(), 0);
	EXPECT_EQ(r["keyframes"]["lost"].get<int>(), 0);
}
