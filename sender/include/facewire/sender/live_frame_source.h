/* SPDX-License-Identifier: MIT */
/* LiveFrameSource: reads a live source on its own thread and hands over only the newest frame. */
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "facewire/sender/frame_source.h"

namespace facewire::sender {

/*
 * Paces a live source (a camera) for a consumer that may be slower than it:
 * a thread reads the inner source continuously, so the driver's buffers never
 * back up, into a one-slot mailbox where the latest frame wins. read() takes
 * the newest frame; every frame overwritten before the consumer took it is
 * counted in droppedFrames(). Frame indices pass through unchanged: they are
 * on the source's clock, so dropped frames leave gaps and the receiver's
 * timing stays right.
 *
 * read() waits up to Options::readTimeout for a frame and returns Waiting if
 * none came (lastError() then says what the inner source waits for, or that
 * nothing came). When the inner source ends or fails, the frame still in the
 * mailbox is handed out first, then End or Error, sticky as FrameSource says.
 *
 * The inner source is owned and only ever called from the reading thread,
 * after construction; fps(), size(), frameCountHint() and describe() are
 * taken from it once, before the thread starts. The destructor stops the
 * thread, waiting at most for one inner read() to return. Nothing thrown by
 * the inner source crosses the thread: it becomes Error.
 */
class LiveFrameSource : public FrameSource
{
public:
	struct Options {
		std::chrono::milliseconds readTimeout{ 1000 };
	};

	explicit LiveFrameSource(std::unique_ptr<FrameSource> inner);
	LiveFrameSource(std::unique_ptr<FrameSource> inner, const Options &options);
	~LiveFrameSource() override;

	LiveFrameSource(const LiveFrameSource &) = delete;
	LiveFrameSource &operator=(const LiveFrameSource &) = delete;

	ReadStatus read(Frame &out) override;
	double fps() const override { return fps_; }
	cv::Size size() const override { return size_; }
	int64_t frameCountHint() const override { return frameCountHint_; }
	std::string describe() const override { return description_; }
	std::string lastError() const override;

	/* Frames read from the inner source and overwritten before read() took them. */
	int64_t droppedFrames() const;
	/* Frames handed out by read(). */
	int64_t deliveredFrames() const;

private:
	void run();

	std::unique_ptr<FrameSource> inner_;
	const Options options_;
	const double fps_;
	const cv::Size size_;
	const int64_t frameCountHint_;
	const std::string description_;

	mutable std::mutex mutex_;
	std::condition_variable ready_; /* a frame or the end is in; the consumer waits */
	std::condition_variable wake_; /* stop_ was set; the reading thread waits */
	Frame slot_; /* guarded by mutex_, like everything below */
	bool slotFull_ = false;
	bool stop_ = false;
	bool finished_ = false; /* the inner source returned End or Error */
	ReadStatus finalStatus_ = ReadStatus::End;
	std::string error_;
	int64_t dropped_ = 0;
	int64_t delivered_ = 0;

	std::thread thread_; /* last: starts once everything above is built */
};

} /* namespace facewire::sender */
