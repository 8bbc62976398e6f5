/* SPDX-License-Identifier: MIT */
/* FrameSource: where the sender's frames come from (files, cameras, test fakes). */
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core/mat.hpp>

namespace facewire::sender {

struct Frame {
	cv::Mat bgr; /* 8UC3 */
	int64_t index = 0; /* 0-based, in read order */
	double timestampSec = 0; /* from the start of the source */
};

enum class ReadStatus {
	Ok,
	End,
	Error,
	/*
	 * No frame now, the source is recovering (a camera unplugged and not yet
	 * back, or no frame within the source's wait): call read() again. Not
	 * sticky, and `out` is left untouched; lastError() says what it waits for.
	 * Only live sources return it; each such read() blocks for a bounded time.
	 */
	Waiting,
};

/*
 * A source of frames, read one at a time from one thread. read() never
 * throws; on Error, lastError() says why (e.g. a file truncated mid-stream).
 * After End or Error, further reads keep returning the same status.
 */
class FrameSource
{
public:
	virtual ~FrameSource() = default;

	virtual ReadStatus read(Frame &out) = 0;
	virtual double fps() const = 0;
	virtual cv::Size size() const = 0;
	/* Frames the source expects to deliver, -1 if unknown (an estimate for clips). */
	virtual int64_t frameCountHint() const = 0;
	virtual std::string describe() const = 0;
	virtual std::string lastError() const = 0;
};

} /* namespace facewire::sender */
