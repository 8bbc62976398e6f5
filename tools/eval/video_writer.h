/* SPDX-License-Identifier: MIT */
/* Writes BGR frames to an encoded video through an ffmpeg child process. */
#pragma once

#include <cstdio>
#include <string>

#include <opencv2/core/mat.hpp>

namespace facewire::tools {

/*
 * ffmpeg reads raw bgr24 on its stdin and writes libx264 (yuv420p) to the
 * path; no shell is involved, so any path is safe. Copying is disabled: one
 * writer owns the child.
 */
class VideoWriter
{
public:
	VideoWriter() = default;
	~VideoWriter();
	VideoWriter(const VideoWriter &) = delete;
	VideoWriter &operator=(const VideoWriter &) = delete;

	/* Returns an empty string on success, else why ffmpeg could not start. */
	std::string open(const std::string &path, cv::Size size, double fps, int crf = 18);
	bool write(const cv::Mat &bgr);
	/* Waits for ffmpeg; false when it failed. */
	bool close();
	bool isOpen() const { return pipe_ != nullptr; }

private:
	FILE *pipe_ = nullptr;
	int pid_ = -1;
	cv::Size size_;
};

} /* namespace facewire::tools */
