/* SPDX-License-Identifier: MIT */
/* EmulatedCamera: a clip delivered the way a camera does, on its own clock, with an unplug. */
#pragma once

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/videoio.hpp>

#include "facewire/sender/frame_source.h"

/*
 * Frame k is "captured" at start + k / fps whether or not anyone reads it:
 * a read that comes late gets the frame due now, and the ones in between are
 * gone, as with a driver's buffer ring. Frames [awayFrom, awayTo) never come:
 * the camera is unplugged then, and read() says Waiting, as V4l2FrameSource
 * does, until the clock passes awayTo.
 */
class EmulatedCamera : public facewire::sender::FrameSource
{
public:
	EmulatedCamera(const std::string &clip, int frames, double fps, int64_t awayFrom, int64_t awayTo)
		: fps_(fps), awayFrom_(awayFrom), awayTo_(awayTo)
	{
		cv::VideoCapture cap(clip);
		cv::Mat f;
		while (static_cast<int>(frames_.size()) < frames && cap.read(f))
			frames_.push_back(f.clone());
	}

	facewire::sender::ReadStatus read(facewire::sender::Frame &out) override
	{
		using namespace std::chrono;
		if (frames_.empty())
			return facewire::sender::ReadStatus::Error;
		if (!started_) {
			start_ = steady_clock::now();
			started_ = true;
		}
		/* The next frame after the last one handed out, or the one due now if that is later. */
		const int64_t dueNow = static_cast<int64_t>(duration<double>(steady_clock::now() - start_).count() * fps_);
		int64_t k = std::max(next_, dueNow);
		if (k >= awayFrom_ && k < awayTo_) {
			std::this_thread::sleep_for(milliseconds(50));
			error_ = "emulated camera unplugged, waiting for it to come back";
			next_ = k;
			return facewire::sender::ReadStatus::Waiting;
		}
		std::this_thread::sleep_until(start_ + duration_cast<steady_clock::duration>(duration<double>(k / fps_)));
		out.bgr = frames_[static_cast<std::size_t>(k) % frames_.size()].clone();
		out.index = k;
		out.timestampSec = static_cast<double>(k) / fps_;
		next_ = k + 1;
		return facewire::sender::ReadStatus::Ok;
	}
	double fps() const override { return fps_; }
	cv::Size size() const override { return frames_.empty() ? cv::Size() : frames_[0].size(); }
	int64_t frameCountHint() const override { return -1; }
	std::string describe() const override { return "emulated camera"; }
	std::string lastError() const override { return error_; }

private:
	std::vector<cv::Mat> frames_;
	double fps_;
	int64_t awayFrom_, awayTo_;
	bool started_ = false;
	std::chrono::steady_clock::time_point start_;
	int64_t next_ = 0;
	std::string error_;
};
