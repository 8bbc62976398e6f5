/* SPDX-License-Identifier: MIT */
/* FrameSink: where the receiver's reconstructed frames go (file, pipe, preview, webcam). */
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core/mat.hpp>

namespace facewire::receiver {

/*
 * One sink per --sink; the daemon calls open() once, then write() from its
 * playout thread for every frame in order, then close(). A sink never throws
 * on the per-frame path: errors come back as false (write) or a string (open).
 */
class FrameSink
{
public:
	virtual ~FrameSink() = default;
	/* Called once before the first frame; returns an empty string or why it cannot open. */
	virtual std::string open(cv::Size size, double fps) = 0;
	/* One reconstructed BGR 8UC3 frame of the given size; frame numbers strictly increase. False on a write error (the daemon logs it and may drop the sink). */
	virtual bool write(const cv::Mat &bgr, int64_t frame) = 0;
	/* Flushes and releases (idempotent). */
	virtual void close() = 0;
	virtual std::string describe() const = 0;
	/* The receiver's counters as a JSON object text, for sinks that show them (http); others ignore it. */
	virtual void updateStats(const std::string &json) { (void)json; }
};

} /* namespace facewire::receiver */
