/* SPDX-License-Identifier: MIT */
/* Test fakes of the sender interfaces: a scripted frame source and face analyzer. */
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "facewire/sender/face_analyzer.h"
#include "facewire/sender/frame_source.h"

namespace facewire::sender::test {

/* Hands out the given frames, then End, or Error at `errorAt` if set (>= 0). */
class FakeFrameSource : public FrameSource
{
public:
	explicit FakeFrameSource(std::vector<cv::Mat> frames, double fps = 30.0, long errorAt = -1)
		: frames_(std::move(frames)), fps_(fps), errorAt_(errorAt)
	{
	}

	ReadStatus read(Frame &out) override
	{
		if (status_ != ReadStatus::Ok)
			return status_;
		if (errorAt_ >= 0 && next_ == static_cast<std::size_t>(errorAt_)) {
			error_ = "scripted error";
			return status_ = ReadStatus::Error;
		}
		if (next_ >= frames_.size())
			return status_ = ReadStatus::End;
		out.bgr = frames_[next_];
		out.index = static_cast<int64_t>(next_);
		out.timestampSec = static_cast<double>(next_) / fps_;
		++next_;
		return ReadStatus::Ok;
	}
	double fps() const override { return fps_; }
	cv::Size size() const override { return frames_.empty() ? cv::Size() : frames_.front().size(); }
	int64_t frameCountHint() const override { return static_cast<int64_t>(frames_.size()); }
	std::string describe() const override { return "fake source"; }
	std::string lastError() const override { return error_; }

private:
	std::vector<cv::Mat> frames_;
	double fps_;
	long errorAt_;
	std::size_t next_ = 0;
	ReadStatus status_ = ReadStatus::Ok;
	std::string error_;
};

/* Returns the scripted results in order, then faceFound = false; counts calls. */
class FakeFaceAnalyzer : public FaceAnalyzer
{
public:
	explicit FakeFaceAnalyzer(std::vector<AnalysisResult> script) : script_(std::move(script)) {}

	AnalysisResult analyze(const cv::Mat &) override
	{
		++calls_;
		return next_ < script_.size() ? script_[next_++] : AnalysisResult{};
	}
	void reset() override { ++resets_; }

	int calls() const { return calls_; }
	int resets() const { return resets_; }

private:
	std::vector<AnalysisResult> script_;
	std::size_t next_ = 0;
	int calls_ = 0;
	int resets_ = 0;
};

} /* namespace facewire::sender::test */
