/* SPDX-License-Identifier: MIT */
/* facewire-make-demo: the embedded default clip, and its bad inputs. */
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>
#include <sys/wait.h>

namespace fs = std::filesystem;

namespace {

const fs::path kBin = FACEWIRE_BIN_DIR;
const fs::path kPhoto = "/usr/lib/python3/dist-packages/skimage/data/astronaut.png";

int run(const std::string &args)
{
	const std::string cmd = (kBin / "facewire-make-demo").string() + " " + args + " >/dev/null 2>&1";
	const int status = std::system(cmd.c_str());
	return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

fs::path scratch()
{
	static const fs::path dir = [] {
		char tmpl[] = "/tmp/facewire-demo-XXXXXX";
		return fs::path(mkdtemp(tmpl));
	}();
	return dir;
}

} /* namespace */

TEST(MakeDemo, WritesAClipWithTheAskedFramesAndTrack)
{
	if (!fs::exists(kPhoto))
		GTEST_SKIP() << "python3-skimage not installed";
	const fs::path clip = scratch() / "demo.mp4", track = scratch() / "track.json";
	ASSERT_EQ(run("--frames 24 --size 256 --out " + clip.string() + " --track-json " + track.string()), 0);
	cv::VideoCapture cap(clip.string(), cv::CAP_FFMPEG);
	ASSERT_TRUE(cap.isOpened());
	int frames = 0;
	cv::Mat f, first;
	while (cap.read(f)) {
		if (!frames)
			first = f.clone();
		++frames;
	}
	EXPECT_EQ(frames, 24);
	EXPECT_EQ(first.cols, 256);
	EXPECT_EQ(first.rows, 256);
	std::ifstream in(track);
	const auto j = nlohmann::json::parse(in);
	EXPECT_FALSE(j.empty());
}

TEST(MakeDemo, BadInputsFailClearly)
{
	EXPECT_NE(run("--image /nonexistent.png --out " + (scratch() / "x.mp4").string()), 0);
	EXPECT_NE(run("--frames 0 --out " + (scratch() / "y.mp4").string()), 0);
	EXPECT_NE(run(""), 0); /* --out is required */
	if (fs::exists(kPhoto)) {
		EXPECT_NE(run("--frames 5 --out /nonexistent-dir/z.mp4"), 0);
	}
}
