/* SPDX-License-Identifier: MIT */
/* VideoSink: an encoded video file, written by an ffmpeg child process fed raw bgr24. */
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <sys/types.h>

#include "facewire/receiver/frame_sink.h"

namespace facewire::receiver {

/*
 * The codec follows the extension: .mp4 .mkv .mov -> libx264 (yuv420p,
 * preset veryfast, crf 18: the receiver's CPU budget is small), .webm ->
 * libvpx-vp9, .avi -> mjpeg. Odd sizes are padded to even by ffmpeg.
 *
 * ffmpeg is started with posix_spawnp (no shell, so any path is safe), reads
 * frames on its stdin, has its stdout on /dev/null (only data sinks write to
 * ours) and its stderr on ours at -loglevel error. close() closes the pipe and
 * waits for ffmpeg (killing it after kCloseTimeout); its failure is logged and
 * kept in error(). A dead ffmpeg makes write() return false, never SIGPIPE.
 */
class VideoSink : public FrameSink
{
public:
	explicit VideoSink(std::string path);
	~VideoSink() override;
	VideoSink(const VideoSink &) = delete;
	VideoSink &operator=(const VideoSink &) = delete;

	std::string open(cv::Size size, double fps) override;
	bool write(const cv::Mat &bgr, int64_t frame) override;
	void close() override;
	std::string describe() const override { return "video:" + path_; }

	/* Why the last open/write/close failed (ffmpeg's exit status included); empty when all went well. */
	const std::string &error() const { return error_; }

	/* ffmpeg's encoder arguments for a path, or nullopt for an extension we do not know. */
	static std::optional<std::vector<std::string>> encoderArgs(const std::string &path);

	static constexpr int kCloseTimeoutMs = 30000;

private:
	std::string path_;
	int pipe_ = -1;
	pid_t pid_ = -1;
	cv::Size size_;
	cv::Mat packed_;
	std::string error_;
};

} /* namespace facewire::receiver */
