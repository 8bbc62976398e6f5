/* SPDX-License-Identifier: MIT */
/* facewire-make-demo: a scripted talking clip from one still photo, for machines with no camera or clip. */
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "face_renderer.h"
#include "face_rig.h"
#include "facewire/common/log.h"
#include "ffmpeg_pipe.h"
#include "photo_face.h"
#include "talk_script.h"

namespace {

using namespace facewire;

struct Config {
	std::string image = "/usr/lib/python3/dist-packages/skimage/data/astronaut.png";
	std::string model = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
	std::string out;
	std::string trackJson;
	std::string previewDir;
	std::string ffmpeg = "ffmpeg";
	int frames = 150;
	double fps = 30.0;
	int size = 512;
	unsigned seed = 1;
	int previewEvery = 10;
};

std::string jsonString(const std::string &s)
{
	std::string out = "\"";
	for (const unsigned char c : s) {
		if (c == '"' || c == '\\')
			out += '\\', out += static_cast<char>(c);
		else if (c < 0x20)
			out += fmt::format("\\u{:04x}", c);
		else
			out += static_cast<char>(c);
	}
	return out + "\"";
}

/* One line per frame: the scripted parameters and the 70 points where they were drawn. */
std::string trackLine(int frame, double t, const tools::TalkParams &p, const common::FeatureVector &fv,
		      cv::Size size)
{
	std::string s = fmt::format(
		"{{\"frame\": {}, \"t\": {:.4f}, \"speaking\": {}, \"mouth_open\": {:.4f}, "
		"\"mouth_round\": {:.4f}, \"blink\": {:.4f}, \"brow_raise\": {:.4f}, \"yaw_deg\": {:.3f}, "
		"\"roll_deg\": {:.3f}, \"shift_x_px\": {:.2f}, \"shift_y_px\": {:.2f}, \"landmarks\": [",
		frame, t, p.speaking ? "true" : "false", p.mouthOpen, p.mouthRound, p.blink, p.browRaise,
		p.yawDeg, p.rollDeg, p.shiftX * size.width, p.shiftY * size.height);
	for (std::size_t i = 0; i < fv.size(); ++i)
		s += fmt::format("{}[{:.2f}, {:.2f}]", i ? ", " : "", fv[i].x, fv[i].y);
	return s + "]}";
}

int run(const Config &cfg)
{
	using Clock = std::chrono::steady_clock;
	const auto t0 = Clock::now();

	/* Fail before the slow model load if the encoder is not there at all. */
	if (tools::FfmpegPipe::findExecutable(cfg.ffmpeg).empty()) {
		FW_LOG(Eval, error, "ffmpeg not found ('{}'); install it (apt-get install ffmpeg) or pass --ffmpeg PATH",
		       cfg.ffmpeg);
		return 1;
	}

	auto face = tools::loadPhotoFace(cfg.image, cfg.model, cfg.size);
	if (!face) {
		FW_LOG(Eval, error, "{}", face.error());
		return 1;
	}
	const auto tDetect = Clock::now();

	const cv::Size frameSize(cfg.size, cfg.size);
	tools::FaceRig rig(face->landmarks, frameSize);
	tools::FaceRenderer renderer(face->image, rig);
	const tools::TalkScript script(cfg.seed, cfg.frames / cfg.fps);
	FW_LOG(Eval, info, "photo {}: face found, inter-ocular {:.1f} px at {}x{}", cfg.image,
	       rig.interOcular(), cfg.size, cfg.size);

	auto pipe = tools::FfmpegPipe::start({ cfg.ffmpeg, frameSize, cfg.fps, 16 }, cfg.out);
	if (!pipe) {
		FW_LOG(Eval, error, "{}", pipe.error());
		return 1;
	}

	std::ofstream track;
	if (!cfg.trackJson.empty()) {
		track.open(cfg.trackJson);
		if (!track) {
			FW_LOG(Eval, error, "cannot write {}", cfg.trackJson);
			return 1;
		}
		track << "{\"image\": " << jsonString(cfg.image) << ", \"clip\": " << jsonString(cfg.out)
		      << ", \"width\": " << cfg.size << ", \"height\": " << cfg.size << ", \"fps\": " << cfg.fps
		      << ", \"frames\": " << cfg.frames << ", \"seed\": " << cfg.seed
		      << ", \"interocular_px\": " << fmt::format("{:.2f}", rig.interOcular())
		      << ",\n\"layout\": \"landmarks are facewire FeatureVector order: dlib 0-67, iris left 68, iris right 69; pixels, origin at the top-left pixel centre\""
		      << ",\n\"track\": [\n";
	}
	if (!cfg.previewDir.empty())
		std::filesystem::create_directories(cfg.previewDir);

	double renderMs = 0.0;
	cv::Mat frame;
	common::FeatureVector posed;
	for (int i = 0; i < cfg.frames; ++i) {
		const double t = i / cfg.fps;
		const tools::TalkParams p = script.at(t);
		const auto r0 = Clock::now();
		renderer.render(p, frame, posed);
		renderMs += std::chrono::duration<double, std::milli>(Clock::now() - r0).count();

		if (const int ret = (*pipe)->write(frame); ret < 0) {
			const std::string why = (*pipe)->finish();
			FW_LOG(Eval, error, "writing frame {} to ffmpeg: {}; {}", i, std::strerror(-ret),
			       why.empty() ? "ffmpeg exited early" : why);
			return 1;
		}
		if (track.is_open())
			track << trackLine(i, t, p, posed, frameSize) << (i + 1 < cfg.frames ? ",\n" : "\n");
		if (!cfg.previewDir.empty() && cfg.previewEvery > 0 && i % cfg.previewEvery == 0)
			cv::imwrite(fmt::format("{}/frame_{:04d}.png", cfg.previewDir, i), frame);
	}
	if (const std::string why = (*pipe)->finish(); !why.empty()) {
		FW_LOG(Eval, error, "encoding {}: {}", cfg.out, why);
		return 1;
	}
	if (track.is_open()) {
		track << "]}\n";
		track.close();
		if (!track) {
			FW_LOG(Eval, error, "writing {} failed", cfg.trackJson);
			return 1;
		}
	}

	const double total = std::chrono::duration<double>(Clock::now() - t0).count();
	FW_LOG(Eval, info, "wrote {} frames to {} in {:.1f} s (photo + landmarks {:.2f} s, render {:.1f} ms/frame)",
	       cfg.frames, cfg.out, total, std::chrono::duration<double>(tDetect - t0).count(),
	       renderMs / std::max(cfg.frames, 1));
	return 0;
}

} /* namespace */

int main(int argc, char **argv)
{
	Config cfg;
	CLI::App app{ "Make a short scripted talking-face clip from one still photo" };
	app.add_option("--image", cfg.image, "photo with one frontal face")->capture_default_str();
	app.add_option("--out", cfg.out, "output clip (.mp4, H.264)")->required();
	app.add_option("--frames", cfg.frames, "number of frames")->capture_default_str()->check(CLI::Range(1, 100000));
	app.add_option("--fps", cfg.fps, "frame rate")->capture_default_str()->check(CLI::Range(1.0, 240.0));
	app.add_option("--size", cfg.size, "frame width and height in pixels (even)")
		->capture_default_str()->check(CLI::Range(64, 4096));
	app.add_option("--seed", cfg.seed, "seed of the scripted performance")->capture_default_str();
	app.add_option("--track-json", cfg.trackJson, "write the scripted parameters and landmarks per frame");
	app.add_option("--model", cfg.model, "dlib 68-point shape predictor")->capture_default_str();
	app.add_option("--ffmpeg", cfg.ffmpeg, "ffmpeg executable")->capture_default_str();
	app.add_option("--preview-dir", cfg.previewDir, "also write every --preview-every'th frame as PNG here");
	app.add_option("--preview-every", cfg.previewEvery, "preview interval in frames")->capture_default_str();
	app.add_option("--log-level", [](const std::vector<std::string> &v) {
		return common::setLogLevel(v.front().c_str());
	}, "trace, debug, info, warn, error, off");
	CLI11_PARSE(app, argc, argv);

	if (cfg.size % 2) {
		FW_LOG(Eval, error, "--size must be even (yuv420p), got {}", cfg.size);
		return 1;
	}
	return run(cfg);
}
