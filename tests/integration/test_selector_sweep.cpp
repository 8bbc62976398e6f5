/* SPDX-License-Identifier: MIT */
/* facewire-selector-sweep end to end on a shared clip (skips without ../shared). */
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const fs::path kBin = FACEWIRE_BIN_DIR;
const fs::path kShared = FACEWIRE_SHARED_DIR;

int run(const std::string &args)
{
	const std::string cmd = (kBin / "facewire-selector-sweep").string() + " " + args + " >/dev/null 2>&1";
	const int status = std::system(cmd.c_str());
	return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

} /* namespace */

TEST(SelectorSweep, QuickSweepOnASharedClip)
{
	const fs::path clip = kShared / "clips/talk_d3.mp4";
	if (!fs::exists(clip))
		GTEST_SKIP() << "no " << clip << " (../shared absent)";
	const fs::path out = fs::temp_directory_path() / ("facewire-selector-sweep-" + std::to_string(getpid()) + ".json");
	ASSERT_EQ(run("--input " + clip.string() + " --frames 90 --quick --json " + out.string()), 0);
	std::ifstream f(out);
	const json j = json::parse(f);
	fs::remove(out);

	EXPECT_EQ(j["frames"], 90);
	bool sawPaper = false, sawEven = false, sawBounded = false;
	for (const auto &r : j["runs"]) {
		const std::string s = r["selector"];
		sawPaper |= s == "paper";
		sawEven |= s == "even";
		EXPECT_GT(r["V"].get<double>(), 0.0);
		EXPECT_LE(r["V"].get<double>(), 1.0);
		EXPECT_GT(r["keyframe_kbps"].get<double>(), 0.0);
		if (s == "error-bounded") {
			sawBounded = true;
			/* The bound holds on a real clip: 1 px rounding is far below 1.5 px. */
			EXPECT_LE(r["max_px"].get<double>(), r["max_error"].get<double>() + 1e-3) << r.dump();
			EXPECT_EQ(r["frames_over_bound"], 0);
			EXPECT_LE(r["wait_max_frames"].get<int>(), r["lookahead"].get<int>());
		}
	}
	EXPECT_TRUE(sawPaper && sawEven && sawBounded);
	/* Equal V: the same keyframe count or fewer, and never a larger maximum error than the paper's. */
	ASSERT_FALSE(j["equal_v"].empty());
	for (const auto &r : j["equal_v"]) {
		EXPECT_LE(r["error_bounded"]["keyframes"].get<int>(), r["paper"]["keyframes"].get<int>());
		EXPECT_LE(r["error_bounded"]["max_px"].get<double>(), r["paper"]["max_px"].get<double>() + 1e-3);
	}
}

TEST(SelectorSweep, BadInputsExitWithTheirCodes)
{
	EXPECT_EQ(run("--input /nonexistent/clip.mp4"), 3);
	EXPECT_EQ(run("--frame-step 0 --input x.mp4"), 2);
	EXPECT_EQ(run(""), 2);
}
