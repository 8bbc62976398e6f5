/* SPDX-License-Identifier: MIT */
/* VideoSink: an encoded video file, written by an ffmpeg child process fed raw bgr24. */
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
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
 *
 * A second open() (a later session, see frame_sink.h) with another size or
 * rate closes this ffmpeg (which writes the file's index, so the file is
 * whole) and starts one on the next free PATH.N with the same extension
 * (out.1.mp4, out.2.mp4, ...), whose name is first created with O_EXCL so
 * ffmpeg's -y only ever overwrites the empty file we made. Same size and
 * rate: the same ffmpeg goes on. Only the first open() may overwrite PATH.
 */
class VideoSink : public FrameSink
{
public:
	/* video:PATH; PATH.N after a size or rate change. */
	explicit VideoSink(std::string path);
	~VideoSink() override;
	VideoSink(const VideoSink &) = delete;
	VideoSink &operator=(const VideoSink &) = delete;

	std::string open(cv::Size size, double fps) override;
	bool write(const cv::Mat &bgr, int64_t frame) override;
	void close() override;
	std::string describe() const override { return "video:" + path_; }

	/* The file the running ffmpeg writes: PATH, then PATH.N. */
	const std::string &currentPath() const { return currentPath_; }

	/* Why the last open/write/close failed (ffmpeg's exit status included); empty when all went well. */
	const std::string &error() const { return error_; }

	/* ffmpeg's encoder arguments for a path, or nullopt for an extension we do not know. */
	static std::optional<std::vector<std::string>> encoderArgs(const std::string &path);

	static constexpr int kCloseTimeoutMs = 30000;

private:
	std::string path_;
	int pipe_ = -1;
	pid_t pid_ = -1;
	std::string currentPath_;
	/* PATH was started by us: every later file is numbered. */
	bool madePath_ = false;
	cv::Size size_;
	std::pair<int, int> rate_{ 0, 0 };
	cv::Mat packed_;
	std::string error_;
};

} /* namespace facewire::receiver */
