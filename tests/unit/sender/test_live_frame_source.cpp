/* SPDX-License-Identifier: MIT */
/* LiveFrameSource: latest frame wins, drops counted, indices passed through, end, errors, waiting and a prompt stop. */
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

#include "facewire/sender/live_frame_source.h"

using namespace facewire::sender;
using namespace std::chrono_literals;

namespace {

/*
 * A camera-like source on the reading thread: frame k has index 10 * k (so a
 * renumbering would show), one every `period`; after `count` frames it
 * returns `last` (End, Error, Waiting forever) or throws.
 */
class PacedFakeSource : public FrameSource
{
public:
	struct Script {
		int count = 100;
		std::chrono::milliseconds period{ 1 };
		ReadStatus last = ReadStatus::End;
		bool throwAtEnd = false;
		std::string error = "scripted failure";
	};

	explicit PacedFakeSource(Script s, std::atomic<int> *produced) : s_(std::move(s)), produced_(produced) {}

	ReadStatus read(Frame &out) override
	{
		std::this_thread::sleep_for(s_.period);
		if (next_ >= s_.count) {
			if (s_.throwAtEnd)
				throw std::runtime_error("boom");
			if (s_.last == ReadStatus::Waiting)
				error_ = "camera unplugged, waiting for it to come back";
			else if (s_.last == ReadStatus::Error)
				error_ = s_.error;
			return s_.last;
		}
		out.bgr = cv::Mat(4, 4, CV_8UC3, cv::Scalar(next_ % 256, 0, 0));
		out.index = 10 * next_;
		out.timestampSec = next_ / 100.0;
		++next_;
		++*produced_;
		return ReadStatus::Ok;
	}
	double fps() const override { return 100; }
	cv::Size size() const override { return { 4, 4 }; }
	int64_t frameCountHint() const override { return -1; }
	std::string describe() const override { return "paced fake"; }
	std::string lastError() const override { return error_; }

private:
	Script s_;
	std::atomic<int> *produced_;
	int next_ = 0;
	std::string error_;
};

std::unique_ptr<LiveFrameSource> makeLive(PacedFakeSource::Script s, std::atomic<int> *produced,
					  std::chrono::milliseconds timeout = 1000ms)
{
	LiveFrameSource::Options o;
	o.readTimeout = timeout;
	return std::make_unique<LiveFrameSource>(std::make_unique<PacedFakeSource>(std::move(s), produced), o);
}

} /* namespace */

TEST(LiveFrameSource, SlowConsumerGetsTheNewestFramesAndDropsAreCounted)
{
	std::atomic<int> produced{ 0 };
	PacedFakeSource::Script s;
	s.count = 200;
	s.period = 1ms;
	auto live = makeLive(s, &produced);
	EXPECT_DOUBLE_EQ(live->fps(), 100);
	EXPECT_EQ(live->size(), cv::Size(4, 4));
	EXPECT_EQ(live->describe(), "live paced fake");

	std::vector<int64_t> indices;
	Frame f;
	ReadStatus st;
	while ((st = live->read(f)) == ReadStatus::Ok) {
		indices.push_back(f.index);
		EXPECT_EQ(f.bgr.at<cv::Vec3b>(0, 0)[0], (f.index / 10) % 256) << "pixels and index travel together";
		std::this_thread::sleep_for(8ms); /* analysis slower than the camera */
	}
	EXPECT_EQ(st, ReadStatus::End);
	EXPECT_EQ(live->read(f), ReadStatus::End);

	ASSERT_FALSE(indices.empty());
	for (std::size_t i = 1; i < indices.size(); ++i)
		EXPECT_GT(indices[i], indices[i - 1]);
	for (int64_t i : indices)
		EXPECT_EQ(i % 10, 0) << "indices pass through unchanged";
	/* The last frame is never lost: the mailbox is drained before End. */
	EXPECT_EQ(indices.back(), 10 * (s.count - 1));
	EXPECT_EQ(produced.load(), s.count);
	EXPECT_GT(live->droppedFrames(), 0);
	EXPECT_EQ(live->droppedFrames() + static_cast<int64_t>(indices.size()), s.count);
	EXPECT_EQ(live->deliveredFrames(), static_cast<int64_t>(indices.size()));
}

TEST(LiveFrameSource, FastConsumerMissesNothing)
{
	std::atomic<int> produced{ 0 };
	PacedFakeSource::Script s;
	s.count = 30;
	s.period = 5ms;
	auto live = makeLive(s, &produced);
	Frame f;
	int n = 0;
	while (live->read(f) == ReadStatus::Ok) {
		EXPECT_EQ(f.index, 10 * n);
		++n;
	}
	EXPECT_EQ(n, 30);
	EXPECT_EQ(live->droppedFrames(), 0);
}

TEST(LiveFrameSource, NewestFrameWinsAfterAStall)
{
	std::atomic<int> produced{ 0 };
	PacedFakeSource::Script s;
	s.count = 5;
	s.period = 0ms;
	s.last = ReadStatus::Waiting;
	auto live = makeLive(s, &produced, 50ms);
	while (produced.load() < 5)
		std::this_thread::sleep_for(1ms);
	std::this_thread::sleep_for(5ms);
	Frame f;
	ASSERT_EQ(live->read(f), ReadStatus::Ok);
	EXPECT_EQ(f.index, 40);
	EXPECT_EQ(live->droppedFrames(), 4);

	/* Then the inner source waits: read() returns Waiting within its bound, with the reason. */
	const auto t0 = std::chrono::steady_clock::now();
	EXPECT_EQ(live->read(f), ReadStatus::Waiting);
	EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
	EXPECT_EQ(live->lastError(), "camera unplugged, waiting for it to come back");
	EXPECT_EQ(f.index, 40) << "out is untouched on Waiting";
}

TEST(LiveFrameSource, NothingComingIsWaitingNotEnd)
{
	std::atomic<int> produced{ 0 };
	PacedFakeSource::Script s;
	s.count = 1;
	s.period = 200ms;
	auto live = makeLive(s, &produced, 20ms);
	Frame f;
	EXPECT_EQ(live->read(f), ReadStatus::Waiting);
	EXPECT_NE(live->lastError().find("no frame in 20 ms"), std::string::npos) << live->lastError();
	/* The one frame still comes, then End. */
	ReadStatus st;
	while ((st = live->read(f)) == ReadStatus::Waiting) {
	}
	EXPECT_EQ(st, ReadStatus::Ok);
	while ((st = live->read(f)) == ReadStatus::Waiting) {
	}
	EXPECT_EQ(st, ReadStatus::End);
}

TEST(LiveFrameSource, ErrorIsPassedOnAfterTheLastFrame)
{
	std::atomic<int> produced{ 0 };
	PacedFakeSource::Script s;
	s.count = 3;
	s.last = ReadStatus::Error;
	auto live = makeLive(s, &produced);
	while (produced.load() < 3)
		std::this_thread::sleep_for(1ms);
	std::this_thread::sleep_for(10ms);
	Frame f;
	EXPECT_EQ(live->read(f), ReadStatus::Ok);
	EXPECT_EQ(f.index, 20);
	EXPECT_EQ(live->read(f), ReadStatus::Error);
	EXPECT_EQ(live->lastError(), "scripted failure");
	EXPECT_EQ(live->read(f), ReadStatus::Error);
}

TEST(LiveFrameSource, ExceptionInTheInnerSourceStaysOnItsThread)
{
	std::atomic<int> produced{ 0 };
	PacedFakeSource::Script s;
	s.count = 0;
	s.throwAtEnd = true;
	auto live = makeLive(s, &produced);
	Frame f;
	EXPECT_EQ(live->read(f), ReadStatus::Error);
	EXPECT_EQ(live->lastError(), "read threw: boom");
}

TEST(LiveFrameSource, StopsPromptlyWhileTheSourceRuns)
{
	std::atomic<int> produced{ 0 };
	PacedFakeSource::Script s;
	s.count = 1000000;
	s.period = 20ms;
	auto live = makeLive(s, &produced);
	Frame f;
	ASSERT_EQ(live->read(f), ReadStatus::Ok);
	const auto t0 = std::chrono::steady_clock::now();
	live.reset();
	EXPECT_LT(std::chrono::steady_clock::now() - t0, 500ms);
}

TEST(LiveFrameSource, StopsPromptlyWhileTheSourceWaits)
{
	std::atomic<int> produced{ 0 };
	PacedFakeSource::Script s;
	s.count = 0;
	s.period = 0ms;
	s.last = ReadStatus::Waiting;
	auto live = makeLive(s, &produced);
	std::this_thread::sleep_for(20ms);
	const auto t0 = std::chrono::steady_clock::now();
	live.reset();
	EXPECT_LT(std::chrono::steady_clock::now() - t0, 200ms);
}
