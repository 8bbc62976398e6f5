/* SPDX-License-Identifier: MIT */
/* Y4mSink: uncompressed YUV4MPEG2 (I420) to a file or stdout, for `| ffplay -` and `| ffmpeg`. */
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "facewire/receiver/frame_sink.h"

namespace facewire::receiver {

/*
 * Header: "YUV4MPEG2 W<w> H<h> F<num>:<den> Ip A1:1 C420jpeg XCOLORRANGE=LIMITED\n",
 * then per frame "FRAME\n" and the I420 planes of OpenCV's COLOR_BGR2YUV_I420
 * (BT.601, limited range, chroma averaged over 2x2 blocks, i.e. centred:
 * C420jpeg). I420 needs even sizes: an odd width or height is padded by
 * repeating the last column/row, and the header states the padded size.
 *
 * A second open() (a later session, see frame_sink.h) with another size or
 * rate: on a file, the current file is complete as it is (y4m has no
 * trailer) and the next free PATH.N (name.1.y4m, name.2.y4m, ...; see
 * numbered_file.h) is created with O_EXCL and gets its own header, so no
 * recorded byte is ever truncated; once this sink has made PATH, even an
 * open() after close() goes to a numbered file. On stdout or a caller's
 * descriptor one stream cannot change its header: it keeps the first size
 * and rate, and frames of a later size are letterboxed into it
 * (common/letterbox.h). Only the first open() truncates PATH, as before.
 *
 * Writes go straight to the file descriptor (no stdio buffer: one frame is
 * one or two write(2) calls). A reader that goes away (closed pipe) makes
 * write() return false; SIGPIPE never kills the process (see fd_write.h).
 */
class Y4mSink : public FrameSink
{
public:
	/* path "-" is stdout (not closed by close()); y4m:PATH starts PATH, then PATH.N on size changes; y4m:- letterboxes into its first size. */
	explicit Y4mSink(std::string path);
	~Y4mSink() override;
	Y4mSink(const Y4mSink &) = delete;
	Y4mSink &operator=(const Y4mSink &) = delete;

	/* Writes to a descriptor the caller owns and keeps open (tests, pipes). */
	static std::unique_ptr<Y4mSink> forDescriptor(int fd, std::string name);

	std::string open(cv::Size size, double fps) override;
	bool write(const cv::Mat &bgr, int64_t frame) override;
	void close() override;
	std::string describe() const override;

	/* The file frames go to now: PATH, then PATH.N after a size or rate change; the path given for a stream. */
	const std::string &currentPath() const { return currentPath_; }

	/* The stream header for a frame size and rate (sizes rounded up to even). */
	static std::string header(cv::Size size, double fps);
	/* fps as a fraction: 25 -> 25:1, 29.97 -> 30000:1001, else thousandths reduced. */
	static std::pair<int, int> fpsFraction(double fps);

private:
	/* Opens PATH (first time) or the next PATH.N; empty string or why not. */
	std::string startFile();
	std::string writeHeader(cv::Size size, std::pair<int, int> rate);

	std::string path_;
	std::string currentPath_;
	int fd_ = -1;
	bool ownsFd_ = true;
	/* stdout or a caller's descriptor: one header for the whole run. */
	bool stream_ = false;
	int streamFd_ = -1;
	/* A header is out on the current file or stream. */
	bool headerWritten_ = false;
	/* PATH exists because of us: every later file is numbered. */
	bool madePath_ = false;
	/* The stream's size and rate (in its header) and the size write() takes. */
	cv::Size size_;
	std::pair<int, int> rate_{ 0, 0 };
	cv::Size inSize_;
	cv::Size padded_;
	cv::Mat boxed_;
	cv::Mat padBuf_;
	/* "FRAME\n" followed by the I420 planes, reused for every frame. */
	std::vector<unsigned char> frameBuf_;
	int64_t lastFrame_ = INT64_MIN;
};

} /* namespace facewire::receiver */
