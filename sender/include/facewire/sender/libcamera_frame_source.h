/* SPDX-License-Identifier: MIT */
/* LibcameraFrameSource: frames from a libcamera camera (Debian's libcamera 0.0.x); built only when libcamera is found. */
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "facewire/common/result.h"
#include "facewire/sender/camera_request.h"
#include "facewire/sender/frame_clock.h"
#include "facewire/sender/frame_source.h"

namespace libcamera {
class Camera;
class CameraConfiguration;
class CameraManager;
class FrameBuffer;
class FrameBufferAllocator;
class Request;
class Stream;
} /* namespace libcamera */

namespace facewire::sender {

/*
 * One libcamera camera as a FrameSource, through its viewfinder stream. open()
 * starts a CameraManager (libcamera allows one per process), picks the camera
 * `id` names or the first one when `id` is empty, acquires it, asks for the
 * request's size and a format facewire reads (YUYV, NV12, MJPEG, RGB888,
 * BGR888 or XRGB8888; the request's pixelFormat if set), lets libcamera adjust
 * and logs what it settled on, allocates and maps the buffers and starts with
 * every request queued.
 *
 * read() takes the oldest completed request (libcamera's thread completes
 * them), converts it to BGR and queues it again; timestamps and frame numbers
 * come from the buffer metadata through a FrameClock at the requested rate.
 * When the camera disconnects read() returns Waiting, and tries every
 * Options::reopenInterval to find the same camera id again and restart it.
 */
class LibcameraFrameSource : public FrameSource
{
public:
	struct Options {
		std::chrono::milliseconds reopenInterval{ 500 };
		std::chrono::milliseconds frameTimeout{ 1000 };
	};

	static common::Result<std::unique_ptr<LibcameraFrameSource>, std::string>
	open(const std::string &id, const CameraRequest &request, const Options &options);
	static common::Result<std::unique_ptr<LibcameraFrameSource>, std::string>
	open(const std::string &id, const CameraRequest &request);

	~LibcameraFrameSource() override;

	LibcameraFrameSource(const LibcameraFrameSource &) = delete;
	LibcameraFrameSource &operator=(const LibcameraFrameSource &) = delete;

	ReadStatus read(Frame &out) override;
	double fps() const override { return clock_.nominalFps(); }
	cv::Size size() const override { return size_; }
	int64_t frameCountHint() const override { return -1; }
	std::string describe() const override;
	std::string lastError() const override { return error_; }

private:
	struct Plane {
		const uint8_t *data = nullptr;
		std::size_t length = 0;
	};
	struct Mapping {
		void *address = nullptr;
		std::size_t length = 0;
	};

	LibcameraFrameSource(const CameraRequest &request, const Options &options);

	/* Acquire, configure, allocate, map, queue, start; an error message or empty. */
	std::string setUp(bool reopening);
	void tearDown();
	void requestComplete(libcamera::Request *request);
	bool tryReopen();
	ReadStatus fail(std::string why);
	common::Result<cv::Mat, std::string> convert(const libcamera::FrameBuffer &buffer) const;

	CameraRequest request_;
	Options options_;
	std::string id_;
	std::unique_ptr<libcamera::CameraManager> manager_;
	std::shared_ptr<libcamera::Camera> camera_;
	std::unique_ptr<libcamera::CameraConfiguration> config_;
	std::unique_ptr<libcamera::FrameBufferAllocator> allocator_;
	libcamera::Stream *stream_ = nullptr;
	std::vector<std::unique_ptr<libcamera::Request>> requests_;
	std::map<const libcamera::FrameBuffer *, std::vector<Plane>> planes_;
	std::vector<Mapping> mappings_;
	bool acquired_ = false;
	bool started_ = false;

	uint32_t pixelFormat_ = 0;
	unsigned int stride_ = 0;
	cv::Size size_;
	FrameClock clock_;

	std::mutex mutex_; /* guards completed_ and disconnected_, written by libcamera's thread */
	std::condition_variable completedCv_;
	std::deque<libcamera::Request *> completed_;
	bool disconnected_ = false;

	bool unplugged_ = false;
	bool failed_ = false;
	std::chrono::steady_clock::time_point nextReopen_{};
	int64_t badFrames_ = 0;
	std::string error_;
};

} /* namespace facewire::sender */
