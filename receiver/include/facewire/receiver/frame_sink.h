/* SPDX-License-Identifier: MIT */
/* FrameSink: where the receiver's reconstructed frames go (file, pipe, preview, webcam). */
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core/mat.hpp>

namespace facewire::receiver {

/*
 * One sink per --sink. The daemon calls open() at the first session, then
 * write() from its playout thread for every frame in order. A later session
 * of another size or rate makes it call open() AGAIN, without close(): a
 * forged or restarted SESSION must never cost what was already recorded, so
 * every sink takes a second open() without losing or overwriting anything:
 *   y4m:PATH, video:PATH  finish the current file and start the next free
 *                         PATH-with-.N (name.1.y4m, name.2.y4m, ...; never truncated);
 *   y4m:- (a pipe), v4l2: keep the first size (readers cannot follow a change)
 *                         and letterbox later frames into it;
 *   png:DIR               keeps one file per frame number (numbers increase across sessions);
 *   http                  see http_preview_sink.h.
 * An open() with the size and rate already open changes nothing. close() is
 * called once, at the very end. A sink never throws on the per-frame path:
 * errors come back as false (write) or a string (open).
 */
class FrameSink
{
public:
	virtual ~FrameSink() = default;
	/* Before the first frame, and again when a later session has another size or rate (see above); returns an empty string or why it cannot open. */
	virtual std::string open(cv::Size size, double fps) = 0;
	/* One reconstructed BGR 8UC3 frame of the size last opened; frame numbers strictly increase, across sessions too. False on a write error (the daemon logs it and may drop the sink). */
	virtual bool write(const cv::Mat &bgr, int64_t frame) = 0;
	/* Flushes and releases, once at the end (idempotent). */
	virtual void close() = 0;
	virtual std::string describe() const = 0;
	/* The receiver's counters as a JSON object text, for sinks that show them (http); others ignore it. */
	virtual void updateStats(const std::string &json) { (void)json; }
	/*
	 * Called once at the daemon's start, before any session: takes what must
	 * be held from the start (the http sink's listening port, which another
	 * local user could otherwise bind first). Empty or why it cannot; the
	 * daemon then exits. Most sinks have nothing to take.
	 */
	virtual std::string start() { return {}; }
};

} /* namespace facewire::receiver */
