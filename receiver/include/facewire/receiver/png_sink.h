/* SPDX-License-Identifier: MIT */
/* PngSink: one lossless PNG per frame, DIR/%06d.png named by frame number. */
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "facewire/receiver/frame_sink.h"

namespace facewire::receiver {

/*
 * open() creates DIR (and parents) and fails when it cannot or when DIR is
 * not a writable directory. Files are named by the frame number the daemon
 * gives, so a gap in the numbers shows as a gap in the names. A second
 * open() (a later session, see frame_sink.h) only takes the new size: the
 * daemon's numbers increase across sessions, and write() refuses a number
 * at or below one it has written, so no file of this run is overwritten
 * (files left in DIR by an earlier run are, as before). PNG level 1,
 * and still ~27 ms per 512x512 photo-like frame on one core (measured): a
 * sink for inspection and tests, not for 30 fps in real time.
 */
class PngSink : public FrameSink
{
public:
	/* png:DIR; re-opens keep one file per (increasing) frame number. */
	explicit PngSink(std::string dir);
	PngSink(const PngSink &) = delete;
	PngSink &operator=(const PngSink &) = delete;

	std::string open(cv::Size size, double fps) override;
	bool write(const cv::Mat &bgr, int64_t frame) override;
	void close() override {}
	std::string describe() const override { return "png:" + dir_; }

	/* The file a frame number goes to. */
	std::string pathOf(int64_t frame) const;

private:
	std::string dir_;
	cv::Size size_;
	std::vector<uchar> encoded_;
	bool open_ = false;
	int64_t lastFrame_ = INT64_MIN;
};

} /* namespace facewire::receiver */
