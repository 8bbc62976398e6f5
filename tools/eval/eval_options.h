/* SPDX-License-Identifier: MIT */
/* facewire-eval's settings, one aggregate with the defaults the paper used. */
#pragma once

#include <string>

#include "facewire/sender/stream_settings.h"
#include "facewire/sender/texture_encoder.h"

namespace facewire::tools {

struct EvalOptions {
	std::string input;
	/* 0: every frame of the clip. */
	int maxFrames = 0;
	sender::StreamSettings stream;
	/* The texture's format where it has a budget (the rate sweep): auto = AVIF, as the daemon within a budget. */
	sender::TextureFormat textureFormat = sender::TextureFormat::Auto;
	std::string mesh = "builtin";
	std::string candidePath;
	std::string jsonPath;
	std::string reportDir;
	std::string videoPath;
	std::string y4mPath;
	std::string dumpKeyframesPath;
	std::string landmarksPath;
	bool sweep = false;
	bool compareCodecs = false;
	/* --rate-sweep: total rates in kbit/s (empty: no sweep). */
	std::string rateSweep;
	/* BRISQUE on every this-many-th output frame in the rate sweep. */
	int brisqueStride = 10;
	bool progress = true;
};

} /* namespace facewire::tools */
