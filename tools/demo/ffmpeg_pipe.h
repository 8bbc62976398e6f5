/* SPDX-License-Identifier: MIT */
/* An ffmpeg child process that encodes raw BGR frames written to its stdin. */
#pragma once

#include <memory>
#include <string>
#include <sys/types.h>

#include <opencv2/core.hpp>

#include "facewire/common/result.h"

namespace facewire::tools {

/* Encoder settings; the defaults are the demo's: near-transparent x264. */
struct FfmpegOptions {
	std::string executable = "ffmpeg";	/* a path, or a name looked up in PATH */
	cv::Size size;
	double fps = 30.0;
	int crf = 16;
};

/*
 * Owns the child: frames go down a pipe as bgr24, and finish() waits for the
 * encoder and reports how it ended. The arguments are passed to execv() one
 * by one, so no shell ever parses the output path.
 */
class FfmpegPipe
{
public:
	static common::Result<std::unique_ptr<FfmpegPipe>, std::string>
	start(const FfmpegOptions &options, const std::string &outPath);

	~FfmpegPipe();
	FfmpegPipe(const FfmpegPipe &) = delete;
	FfmpegPipe &operator=(const FfmpegPipe &) = delete;

	/* Returns 0, or -errno if the pipe broke (the encoder died: see finish()). */
	int write(const cv::Mat &bgr);

	/* Closes the pipe and waits; an empty string means the clip was written. */
	std::string finish();

	/* Where `name` resolves to, or empty if it is not an executable. */
	static std::string findExecutable(const std::string &name);

private:
	FfmpegPipe(pid_t pid, int fd, cv::Size size) : pid_(pid), fd_(fd), size_(size) {}

	pid_t pid_;
	int fd_;
	cv::Size size_;
};

} /* namespace facewire::tools */
