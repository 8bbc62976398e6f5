/* SPDX-License-Identifier: MIT */
/* facewire-eval end to end: a real clip through the wire, and every kind of bad input. */
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sys/wait.h>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const fs::path kBin = FACEWIRE_BIN_DIR;
const fs::path kShared = FACEWIRE_SHARED_DIR;

struct EvalRun {
	int code;
	std::string err;
};

fs::path tempDir()
{
	static const fs::path dir = [] {
		char tmpl[] = "/tmp/facewire-it-XXXXXX";
		return fs::path(mkdtemp(tmpl));
	}();
	return dir;
}

/* Runs facewire-eval with args (already quoted); captures stderr and the exit code. */
EvalRun eval(const std::string &args)
{
	const fs::path errFile = tempDir() / "stderr.txt";
	const std::string cmd = (kBin / "facewire-eval").string() + " -q " + args + " 2>" + errFile.string() + " >/dev/null";
	const int status = std::system(cmd.c_str());
	std::ifstream f(errFile);
	std::string err((std::istreambuf_iterator<char>(f)), {});
	return { WIFEXITED(status) ? WEXITSTATUS(status) : -1, err };
}

json readJson(const fs::path &p)
{
	std::ifstream f(p);
	return json::parse(f);
}

/* The short shared clip, or the generated astronaut clip when ../shared is absent. */
fs::path testClip()
{
	const fs::path shared = kShared / "clips/talk_d3.mp4";
	if (fs::exists(shared))
		return shared;
	const fs::path demo = tempDir() / "astronaut.mp4";
	if (!fs::exists(demo)) {
		const std::string cmd = (kBin / "facewire-make-demo").string() + " --frames 60 --out " + demo.string() +
					" >/dev/null 2>&1";
		if (std::system(cmd.c_str()) != 0)
			return {};
	}
	return demo;
}

} /* namespace */

TEST(Eval, ClipEndToEndThroughTheWire)
{
	const fs::path clip = testClip();
	if (clip.empty())
		GTEST_SKIP() << "no clip: neither ../shared nor facewire-make-demo";
	const fs::path out = tempDir() / "clip.json";
	const EvalRun r = eval("--input " + clip.string() + " --frames 90 --json " + out.string());
	ASSERT_EQ(r.code, 0) << r.err;
	const json j = readJson(out);

	EXPECT_EQ(j["frames"].get<int>(), 90);
	EXPECT_GT(j["fps"].get<double>(), 20);
	EXPECT_EQ(j["faces"]["missing"].get<int>(), 0);
	const json &key = j["modes"]["key"], &interp = j["modes"]["interp"];
	/* Key sends every frame; interp at most every other one (gaps are 2..N). */
	EXPECT_EQ(key["keyframes"].get<int>(), 90);
	EXPECT_DOUBLE_EQ(key["volume_ratio"].get<double>(), 1.0);
	EXPECT_GT(interp["volume_ratio"].get<double>(), 1.0 / 5.0);
	EXPECT_LE(interp["volume_ratio"].get<double>(), 0.55);
	EXPECT_LT(interp["wire_bytes"]["keyframes"].get<int>(), key["wire_bytes"]["keyframes"].get<int>());
	EXPECT_EQ(interp["wire_bytes"]["texture"].get<int>(), key["wire_bytes"]["texture"].get<int>());
	/* Interpolation loses little against sending every frame (the paper's claim). */
	EXPECT_NEAR(interp["mse1"].get<double>(), key["mse1"].get<double>(), 0.1 * key["mse1"].get<double>());
	/* The warp beats showing frame 0 on a face that moves. */
	EXPECT_GT(interp["psnr_face_db"].get<double>(), j["baseline"]["psnr_face_db"].get<double>());
	for (const char *m : { "mse1", "mse4", "mse9", "psnr_db", "psnr_y_db", "psnr_face_db", "ssim" })
		EXPECT_TRUE(interp[m].is_number()) << m;
	EXPECT_GT(interp["ssim"].get<double>(), 0.5);
	EXPECT_LT(interp["mse4"].get<double>(), interp["mse1"].get<double>());
	EXPECT_GT(j["timing"]["reconstruct_ms_per_frame"].get<double>(), 0);
	EXPECT_EQ(j["per_frame"]["keyframe"].size(), 90u);
}

TEST(Eval, MissingInputIsAClearError)
{
	const EvalRun r = eval("--input /nonexistent/clip.mp4");
	EXPECT_EQ(r.code, 3);
	EXPECT_NE(r.err.find("no such file"), std::string::npos) << r.err;
}

TEST(Eval, BadFlagsAreUsageErrors)
{
	EXPECT_EQ(eval("--input x --lookahead 0").code, 2);
	EXPECT_EQ(eval("--input x --threshold -1").code, 2);
	EXPECT_EQ(eval("--input x --no-such-flag").code, 2);
	EXPECT_EQ(eval("").code, 2);
	EXPECT_EQ(eval("--input x --mesh candide3").code, 2);
}

TEST(Eval, GarbageFileIsRejected)
{
	const fs::path p = tempDir() / "garbage.mp4";
	std::ofstream(p) << std::string(5000, 'x');
	const EvalRun r = eval("--input " + p.string());
	EXPECT_EQ(r.code, 3) << r.err;
	EXPECT_FALSE(r.err.empty());
}

TEST(Eval, ImageWithoutAFaceSaysSo)
{
	const fs::path p = tempDir() / "noface.png";
	cv::Mat noise(240, 320, CV_8UC3);
	cv::randu(noise, 0, 255);
	cv::imwrite(p.string(), noise);
	const EvalRun r = eval("--input " + p.string());
	EXPECT_EQ(r.code, 4) << r.err;
	EXPECT_NE(r.err.find("no face"), std::string::npos) << r.err;
}

TEST(Eval, TruncatedClipStillEvaluatesWhatItHas)
{
	const fs::path src = kShared / "clips/talk_d3.mp4";
	if (!fs::exists(src))
		GTEST_SKIP() << "no shared clips";
	const fs::path p = tempDir() / "truncated.mp4";
	{
		std::ifstream in(src, std::ios::binary);
		std::string bytes((std::istreambuf_iterator<char>(in)), {});
		std::ofstream(p, std::ios::binary) << bytes.substr(0, bytes.size() / 3);
	}
	const fs::path out = tempDir() / "truncated.json";
	const EvalRun r = eval("--input " + p.string() + " --json " + out.string());
	/* An mp4 cut short may lose its index: then it cannot be opened (3). Else it runs on what is there. */
	if (r.code == 3) {
		EXPECT_FALSE(r.err.empty());
		return;
	}
	ASSERT_EQ(r.code, 0) << r.err;
	const json j = readJson(out);
	EXPECT_GT(j["frames"].get<int>(), 0);
}

TEST(Eval, FaceLeavingTheFrameIsCountedNotDropped)
{
	/* An image sequence: the astronaut's face slides out of the frame and back. */
	const fs::path photo = "/usr/lib/python3/dist-packages/skimage/data/astronaut.png";
	if (!fs::exists(photo))
		GTEST_SKIP() << "python3-skimage not installed";
	const cv::Mat img = cv::imread(photo.string());
	const cv::Mat face = img(cv::Rect(120, 30, 220, 220)).clone();
	const fs::path dir = tempDir() / "leaving";
	fs::create_directories(dir);
	const int n = 30;
	for (int i = 0; i < n; ++i) {
		cv::Mat frame(220, 220, CV_8UC3, cv::Scalar(90, 90, 90));
		const int shift = i < 10 ? 0 : i < 20 ? 250 : 0; /* gone for frames 10..19 */
		if (shift < 220)
			face(cv::Rect(0, 0, 220 - shift, 220)).copyTo(frame(cv::Rect(shift, 0, 220 - shift, 220)));
		char name[32];
		std::snprintf(name, sizeof(name), "%03d.png", i);
		cv::imwrite((dir / name).string(), frame);
	}
	const fs::path out = tempDir() / "leaving.json";
	const EvalRun r = eval("--input " + dir.string() + " --json " + out.string());
	ASSERT_EQ(r.code, 0) << r.err;
	const json j = readJson(out);
	EXPECT_EQ(j["frames"].get<int>(), n);
	EXPECT_EQ(j["faces"]["missing"].get<int>(), 10);
	EXPECT_EQ(j["faces"]["found"].get<int>(), 20);
	EXPECT_EQ(j["per_frame"]["psnr_face_interp"].size(), static_cast<std::size_t>(n));
}

/* --rate-sweep on a short clip: every system at every rate, every measure present, the budget kept. */
TEST(Eval, RateSweepScoresEverySystemAtEveryRate)
{
	const fs::path clip = kShared / "clips/talk_d3.mp4";
	if (!fs::exists(clip))
		GTEST_SKIP() << "no shared clips";
	const fs::path out = tempDir() / "sweep.json";
	const EvalRun r = eval("--input " + clip.string() + " --frames 45 --rate-sweep 8,32 --json " + out.string());
	ASSERT_EQ(r.code, 0) << r.err;
	const json j = readJson(out);
	ASSERT_TRUE(j.contains("rate_sweep"));
	const json &sweep = j["rate_sweep"];
	ASSERT_EQ(sweep.size(), 8u);
	std::map<std::string, std::map<double, json>> by;
	for (const json &p : sweep)
		by[p["system"].get<std::string>()][p["target_kbps"].get<double>()] = p;
	for (const char *system : { "facewire", "libx264", "libsvtav1", "libaom" }) {
		ASSERT_EQ(by[system].size(), 2u) << system;
		for (const auto &[rate, p] : by[system]) {
			SCOPED_TRACE(std::string(system) + " at " + std::to_string(rate));
			ASSERT_TRUE(p["ok"].get<bool>()) << p.dump();
			EXPECT_GT(p["actual_kbps"].get<double>(), 0.0);
			for (const char *field : { "psnr_y_db", "ssim_y", "psnr_face_db", "gmsd", "brisque", "fps",
						   "landmark_error_iod", "iris_error_iod" })
				EXPECT_TRUE(p[field].is_number()) << field << " in " << p.dump();
			EXPECT_GT(p["gmsd"].get<double>(), 0.0);
			EXPECT_LT(p["gmsd"].get<double>(), 0.5);
			EXPECT_GT(p["landmark_error_iod"].get<double>(), 0.0);
			EXPECT_TRUE(p["variant"]["width"].is_number());
		}
	}
	/* facewire spends the whole budget, no more (within the tolerance), and renders every frame. */
	const json &fw32 = by["facewire"][32.0];
	EXPECT_TRUE(fw32["within_budget"].get<bool>());
	EXPECT_LE(fw32["actual_kbps"].get<double>(), 32.0 * 1.1);
	EXPECT_GT(fw32["actual_kbps"].get<double>(), by["facewire"][8.0]["actual_kbps"].get<double>());
	EXPECT_DOUBLE_EQ(fw32["fps"].get<double>(), j["fps"].get<double>());
	EXPECT_GT(fw32["variant"]["texture_bytes"].get<double>(), by["facewire"][8.0]["variant"]["texture_bytes"].get<double>());
	/* More bits never make the best codec picture worse by PSNR. */
	EXPECT_GE(by["libaom"][32.0]["psnr_y_db"].get<double>(), by["libaom"][8.0]["psnr_y_db"].get<double>());
	EXPECT_TRUE(j["rate_sweep_reference"]["brisque"].is_number());
}

TEST(Eval, RateSweepRejectsBadRates)
{
	const fs::path clip = kShared / "clips/talk_d3.mp4";
	if (!fs::exists(clip))
		GTEST_SKIP() << "no shared clips";
	EXPECT_EQ(eval("--input " + clip.string() + " --rate-sweep 4,x").code, 2);
	EXPECT_EQ(eval("--input " + clip.string() + " --rate-sweep 0").code, 2);
}
