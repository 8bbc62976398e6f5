/* SPDX-License-Identifier: MIT */
/* LiveFrameSource: reads a live source on its own thread and hands over only the newest frame. */
#include "facewire/sender/live_frame_source.h"

#include <exception>


#include <fmt/format.h>

#include "facewire/common/log.h"

namespace facewire::sender {

namespace {

/* Between reads of an inner source that returns Waiting without waiting itself. */
constexpr std::chrono::milliseconds kWaitingBackoff{ 10 };

} /* namespace */

LiveFrameSource::LiveFrameSource(std::unique_ptr<FrameSource> inner) : LiveFrameSource(std::move(inner), Options{})
{
}

LiveFrameSource::LiveFrameSource(std::unique_ptr<FrameSource> inner, const Options &options)
	: inner_(std::move(inner)), options_(options), fps_(inner_->fps()), size_(inner_->size()),
	  frameCountHint_(inner_->frameCountHint()), description_("live " + inner_->describe()),
	  thread_([this] { run(); })
{
}

LiveFrameSource::~LiveFrameSource()
{
	{
		std::lock_guard<std::mutex> lock(mutex_);
		stop_ = true;
	}
	wake_.notify_one();
	thread_.join();
}

void LiveFrameSource::run()
{
	for (;;) {
		{
			std::lock_guard<std::mutex> lock(mutex_);
			if (stop_)
				return;
		}

		Frame frame;
		ReadStatus st;
		std::string why;
		try {
			st = inner_->read(frame);
			if (st != ReadStatus::Ok)
				why = inner_->lastError();
		} catch (const std::exception &e) {
			st = ReadStatus::Error;
			why = fmt::format("read threw: {}", e.what());
		} catch (...) {
			st = ReadStatus::Error;
			why = "read threw";
		}

		std::unique_lock<std::mutex> lock(mutex_);
		switch (st) {
		case ReadStatus::Ok:
			if (slotFull_)
				++dropped_;
			slot_ = std::move(frame);
			slotFull_ = true;
			error_.clear();
			break;
		case ReadStatus::Waiting:
			error_ = std::move(why);
			wake_.wait_for(lock, kWaitingBackoff, [this] { return stop_; });
			break;
		case ReadStatus::End:
		case ReadStatus::Error:
			finished_ = true;
			finalStatus_ = st;
			error_ = std::move(why);
			FW_LOG(Capture, debug, "{}: reading thread stops: {}", description_,
			       error_.empty() ? std::string("end of input") : error_);
			break;
		}
		ready_.notify_one();
		if (finished_)
			return;
	}
}

ReadStatus LiveFrameSource::read(Frame &out)
{
	std::unique_lock<std::mutex> lock(mutex_);
	ready_.wait_for(lock, options_.readTimeout, [this] { return slotFull_ || finished_; });
	if (slotFull_) {
		out = std::move(slot_);
		slot_ = Frame{};
		slotFull_ = false;
		++delivered_;
		return ReadStatus::Ok;
	}
	if (finished_)
		return finalStatus_;
	if (error_.empty())
		error_ = fmt::format("{}: no frame in {} ms", description_, options_.readTimeout.count());
	return ReadStatus::Waiting;
}

std::string LiveFrameSource::lastError() const
{
	std::lock_guard<std::mutex> lock(mutex_);
	return error_;
}

int64_t LiveFrameSource::droppedFrames() const
{
	std::lock_guard<std::mutex> lock(mutex_);
	return dropped_;
}

int64_t LiveFrameSource::deliveredFrames() const
{
	std::lock_guard<std::mutex> lock(mutex_);
	return delivered_;
}

} /* namespace facewire::sender */
