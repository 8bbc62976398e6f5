/* SPDX-License-Identifier: MIT */
/* LibcameraFrameSource: frames from a libcamera camera (Debian's libcamera 0.0.x); built only when libcamera is found. */
#include "facewire/sender/libcamera_frame_source.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <thread>

#include <sys/mman.h>

#include <fmt/format.h>
#include <libcamera/libcamera.h>
#include <opencv2/imgproc.hpp>

#include "facewire/common/log.h"
#include "facewire/common/pixel_format_conversion.h"
#include "facewire/sender/device_discovery.h"

namespace facewire::sender {

namespace {

using Clock = std::chrono::steady_clock;

/* This many unusable frames in a row means the stream itself is broken. */
constexpr int kMaxConsecutiveBadFrames = 30;

/* DRM fourccs as libcamera names them; the first three are also the V4L2 ones. */
constexpr uint32_t kRgb888 = common::makeFourcc('R', 'G', '2', '4'); /* B, G, R in memory */
constexpr uint32_t kBgr888 = common::makeFourcc('B', 'G', '2', '4'); /* R, G, B in memory */
constexpr uint32_t kXrgb8888 = common::makeFourcc('X', 'R', '2', '4'); /* B, G, R, X in memory */

/* Formats facewire reads, preferred first. */
constexpr uint32_t kPreferred[] = { common::kFourccYuyv, common::kFourccNv12, kRgb888, kBgr888, kXrgb8888,
				    common::kFourccMjpeg };

bool readable(uint32_t fourcc)
{
	return std::find(std::begin(kPreferred), std::end(kPreferred), fourcc) != std::end(kPreferred);
}

/*
 * libcamera logs INFO lines, and warns about missing IPA modules that UVC
 * cameras do not need, on stderr. Errors only, unless the user set
 * LIBCAMERA_LOG_LEVELS; libcamera reads it once, when it first logs.
 */
void quietLibcamera()
{
	static std::once_flag once;
	std::call_once(once, [] { ::setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0); });
}

std::string errnoText(int ret)
{
	return std::strerror(ret < 0 ? -ret : ret);
}

std::string cameraIds(const std::vector<std::shared_ptr<libcamera::Camera>> &cameras)
{
	std::string s;
	for (const auto &c : cameras)
		s += (s.empty() ? "" : ", ") + c->id();
	return s;
}

} /* namespace */

common::Result<std::unique_ptr<LibcameraFrameSource>, std::string>
LibcameraFrameSource::open(const std::string &id, const CameraRequest &request)
{
	return open(id, request, Options{});
}

common::Result<std::unique_ptr<LibcameraFrameSource>, std::string>
LibcameraFrameSource::open(const std::string &id, const CameraRequest &request, const Options &options)
{
	std::unique_ptr<LibcameraFrameSource> src(new LibcameraFrameSource(request, options));
	quietLibcamera();
	src->manager_ = std::make_unique<libcamera::CameraManager>();
	const int ret = src->manager_->start();
	if (ret < 0) {
		src->manager_.reset();
		return common::unexpected(
			fmt::format("libcamera: cannot start the camera manager ({})", errnoText(ret)));
	}
	const auto cameras = src->manager_->cameras();
	if (cameras.empty())
		return common::unexpected(std::string("libcamera: no libcamera cameras found"));
	if (id.empty()) {
		src->id_ = cameras.front()->id();
	} else {
		if (!src->manager_->get(id))
			return common::unexpected(fmt::format("libcamera: no camera with id \"{}\" (there are: {})", id,
							      cameraIds(cameras)));
		src->id_ = id;
	}
	if (std::string err = src->setUp(false); !err.empty())
		return common::unexpected(std::move(err));
	return src;
}

LibcameraFrameSource::LibcameraFrameSource(const CameraRequest &request, const Options &options)
	: request_(request), options_(options), clock_(request.fps.value_or(kDefaultCameraFps))
{
}

LibcameraFrameSource::~LibcameraFrameSource()
{
	tearDown();
	if (manager_)
		manager_->stop();
}

std::string LibcameraFrameSource::setUp(bool reopening)
{
	camera_ = manager_->get(id_);
	if (!camera_)
		return fmt::format("libcamera: camera {} is gone", id_);
	if (int ret = camera_->acquire(); ret < 0) {
		camera_.reset();
		if (ret == -EBUSY)
			return fmt::format("libcamera: camera {} busy: another program is using it", id_);
		return fmt::format("libcamera: cannot acquire camera {} ({})", id_, errnoText(ret));
	}
	acquired_ = true;

	config_ = camera_->generateConfiguration({ libcamera::StreamRole::Viewfinder });
	if (!config_ || config_->empty()) {
		tearDown();
		return fmt::format("libcamera: camera {} has no viewfinder stream", id_);
	}
	libcamera::StreamConfiguration &cfg = config_->at(0);

	const std::vector<libcamera::PixelFormat> offered = cfg.formats().pixelformats();
	auto offers = [&](uint32_t f) {
		return std::any_of(offered.begin(), offered.end(),
				   [&](const libcamera::PixelFormat &p) { return p.fourcc() == f; });
	};
	uint32_t chosen = 0;
	if (reopening) {
		chosen = pixelFormat_;
	} else if (request_.pixelFormat) {
		chosen = *request_.pixelFormat;
		if (!readable(chosen) || !offers(chosen)) {
			std::string list;
			for (const auto &p : offered)
				list += (list.empty() ? "" : ", ") + p.toString();
			tearDown();
			return fmt::format("libcamera: unsupported format: camera {} offers no {} that facewire "
					   "reads (it offers {})",
					   id_, common::fourccName(chosen), list.empty() ? "none" : list);
		}
	} else {
		for (uint32_t f : kPreferred) {
			if (offers(f)) {
				chosen = f;
				break;
			}
		}
		if (!chosen && readable(cfg.pixelFormat.fourcc()))
			chosen = cfg.pixelFormat.fourcc();
		if (!chosen) {
			tearDown();
			return fmt::format("libcamera: unsupported format: camera {} offers no format facewire reads",
					   id_);
		}
	}
	cfg.pixelFormat = libcamera::PixelFormat(chosen);
	const cv::Size want = reopening ? size_
					: request_.size.value_or(cv::Size(kDefaultCameraWidth, kDefaultCameraHeight));
	cfg.size = libcamera::Size(static_cast<unsigned int>(want.width), static_cast<unsigned int>(want.height));

	const libcamera::CameraConfiguration::Status status = config_->validate();
	if (status == libcamera::CameraConfiguration::Invalid) {
		tearDown();
		return fmt::format("libcamera: camera {} refuses {} {}x{}", id_, common::fourccName(chosen), want.width,
				   want.height);
	}
	if (cfg.pixelFormat.fourcc() != chosen || !readable(chosen)) {
		const std::string got = cfg.pixelFormat.toString();
		tearDown();
		return fmt::format("libcamera: unsupported format: camera {} gave {} when asked for {}", id_, got,
				   common::fourccName(chosen));
	}
	const cv::Size got(static_cast<int>(cfg.size.width), static_cast<int>(cfg.size.height));
	if (reopening && got != size_) {
		tearDown();
		return fmt::format("libcamera: camera {} came back as {}x{}, was {}x{}", id_, got.width, got.height,
				   size_.width, size_.height);
	}
	if (int ret = camera_->configure(config_.get()); ret < 0) {
		tearDown();
		return fmt::format("libcamera: cannot configure camera {} ({})", id_, errnoText(ret));
	}
	pixelFormat_ = chosen;
	stride_ = cfg.stride;
	size_ = got;
	stream_ = cfg.stream();

	allocator_ = std::make_unique<libcamera::FrameBufferAllocator>(camera_);
	if (int ret = allocator_->allocate(stream_); ret < 0) {
		tearDown();
		return fmt::format("libcamera: cannot allocate buffers for camera {} ({})", id_, errnoText(ret));
	}

	for (const std::unique_ptr<libcamera::FrameBuffer> &buffer : allocator_->buffers(stream_)) {
		/* Planes may share a dmabuf: map each fd once, over every plane it holds. */
		std::map<int, std::size_t> extent;
		for (const libcamera::FrameBuffer::Plane &p : buffer->planes())
			extent[p.fd.get()] = std::max<std::size_t>(extent[p.fd.get()],
								   std::size_t(p.offset) + p.length);
		std::map<int, const uint8_t *> base;
		for (const auto &[fd, length] : extent) {
			void *a = ::mmap(nullptr, length, PROT_READ, MAP_SHARED, fd, 0);
			if (a == MAP_FAILED) {
				const int err = errno;
				tearDown();
				return fmt::format("libcamera: cannot map a buffer of camera {} ({})", id_,
						   std::strerror(err));
			}
			mappings_.push_back({ a, length });
			base[fd] = static_cast<const uint8_t *>(a);
		}
		std::vector<Plane> planes;
		for (const libcamera::FrameBuffer::Plane &p : buffer->planes())
			planes.push_back({ base[p.fd.get()] + p.offset, p.length });
		planes_[buffer.get()] = std::move(planes);

		std::unique_ptr<libcamera::Request> r = camera_->createRequest();
		if (!r || r->addBuffer(stream_, buffer.get()) < 0) {
			tearDown();
			return fmt::format("libcamera: cannot create a request for camera {}", id_);
		}
		requests_.push_back(std::move(r));
	}

	camera_->requestCompleted.connect(this, &LibcameraFrameSource::requestComplete);
	camera_->disconnected.connect(this, [this] {
		std::lock_guard<std::mutex> lock(mutex_);
		disconnected_ = true;
		completedCv_.notify_one();
	});

	std::unique_ptr<libcamera::ControlList> controls;
	if (request_.fps && camera_->controls().count(&libcamera::controls::FrameDurationLimits)) {
		const int64_t us = std::llround(1e6 / *request_.fps);
		controls = std::make_unique<libcamera::ControlList>(camera_->controls());
		const int64_t limits[2] = { us, us };
		controls->set(libcamera::controls::FrameDurationLimits, libcamera::Span<const int64_t, 2>(limits));
	}
	if (int ret = camera_->start(controls.get()); ret < 0) {
		tearDown();
		return fmt::format("libcamera: cannot start camera {} ({})", id_, errnoText(ret));
	}
	started_ = true;
	for (const std::unique_ptr<libcamera::Request> &r : requests_) {
		if (int ret = camera_->queueRequest(r.get()); ret < 0) {
			tearDown();
			return fmt::format("libcamera: cannot queue a request on camera {} ({})", id_, errnoText(ret));
		}
	}

	if (!reopening)
		FW_LOG(Capture, info, "libcamera {}: streaming {} {}x{} (asked {}x{}), {} buffers, numbered at {:.4g} fps",
		       id_, common::fourccName(pixelFormat_), size_.width, size_.height, want.width, want.height,
		       requests_.size(), clock_.nominalFps());
	return {};
}

void LibcameraFrameSource::tearDown()
{
	if (camera_) {
		if (started_)
			camera_->stop(); /* completes what is queued as cancelled */
		camera_->requestCompleted.disconnect(this);
		camera_->disconnected.disconnect(this);
	}
	started_ = false;
	{
		std::lock_guard<std::mutex> lock(mutex_);
		completed_.clear();
		disconnected_ = false;
	}
	requests_.clear();
	for (const Mapping &m : mappings_)
		::munmap(m.address, m.length);
	mappings_.clear();
	planes_.clear();
	if (allocator_ && stream_)
		allocator_->free(stream_);
	allocator_.reset();
	stream_ = nullptr;
	config_.reset();
	if (camera_ && acquired_)
		camera_->release();
	acquired_ = false;
	camera_.reset();
}

void LibcameraFrameSource::requestComplete(libcamera::Request *request)
{
	if (request->status() == libcamera::Request::RequestCancelled)
		return;
	std::lock_guard<std::mutex> lock(mutex_);
	completed_.push_back(request);
	completedCv_.notify_one();
}

ReadStatus LibcameraFrameSource::fail(std::string why)
{
	error_ = std::move(why);
	FW_LOG(Capture, error, "{}", error_);
	failed_ = true;
	tearDown();
	return ReadStatus::Error;
}

bool LibcameraFrameSource::tryReopen()
{
	if (Clock::now() < nextReopen_)
		std::this_thread::sleep_until(nextReopen_);
	nextReopen_ = Clock::now() + options_.reopenInterval;
	if (!manager_->get(id_)) {
		error_ = fmt::format("libcamera {}: unplugged, waiting for it to come back", id_);
		return false;
	}
	if (std::string err = setUp(true); !err.empty()) {
		error_ = fmt::format("libcamera {}: unplugged, waiting for it to come back ({})", id_, err);
		return false;
	}
	unplugged_ = false;
	error_.clear();
	FW_LOG(Capture, info, "libcamera {}: camera is back", id_);
	return true;
}

common::Result<cv::Mat, std::string> LibcameraFrameSource::convert(const libcamera::FrameBuffer &buffer) const
{
	const libcamera::FrameMetadata &md = buffer.metadata();
	if (md.status != libcamera::FrameMetadata::FrameSuccess)
		return common::unexpected(std::string("the camera flagged the frame as failed"));
	const auto it = planes_.find(&buffer);
	if (it == planes_.end() || it->second.empty())
		return common::unexpected(std::string("unknown buffer"));
	const std::vector<Plane> &planes = it->second;
	auto used = [&](std::size_t i) {
		const auto mp = md.planes();
		const std::size_t n = i < mp.size() ? mp[i].bytesused : planes[i].length;
		return std::min<std::size_t>(n ? n : planes[i].length, planes[i].length);
	};

	const common::RawImage raw{ planes[0].data, used(0), size_.width, size_.height, stride_ };
	common::Result<cv::Mat, common::ConversionError> r = common::unexpected(common::ConversionError::UnsupportedFormat);
	if (pixelFormat_ == common::kFourccNv12 && planes.size() >= 2)
		r = common::nv12ToBgr(raw, planes[1].data, used(1));
	else if (pixelFormat_ == common::kFourccYuyv || pixelFormat_ == common::kFourccNv12 ||
		 pixelFormat_ == common::kFourccMjpeg)
		r = common::convertToBgr(pixelFormat_, raw);
	else {
		const int channels = pixelFormat_ == kXrgb8888 ? 4 : 3;
		const std::size_t row = static_cast<std::size_t>(size_.width) * channels;
		const std::size_t stride = stride_ ? stride_ : row;
		if (stride < row || raw.size < stride * static_cast<std::size_t>(size_.height - 1) + row)
			return common::unexpected(std::string(common::conversionErrorName(common::ConversionError::ShortBuffer)));
		const cv::Mat in(size_.height, size_.width, channels == 4 ? CV_8UC4 : CV_8UC3,
				 const_cast<uint8_t *>(raw.data), stride);
		cv::Mat bgr;
		if (pixelFormat_ == kRgb888)
			bgr = in.clone();
		else if (pixelFormat_ == kBgr888)
			cv::cvtColor(in, bgr, cv::COLOR_RGB2BGR);
		else
			cv::cvtColor(in, bgr, cv::COLOR_BGRA2BGR);
		return bgr;
	}
	if (!r)
		return common::unexpected(std::string(common::conversionErrorName(r.error())));
	return std::move(*r);
}

ReadStatus LibcameraFrameSource::read(Frame &out)
{
	if (failed_)
		return ReadStatus::Error;
	if (unplugged_ && !tryReopen())
		return ReadStatus::Waiting;

	int consecutiveBad = 0;
	const Clock::time_point deadline = Clock::now() + options_.frameTimeout;
	for (;;) {
		libcamera::Request *request = nullptr;
		{
			std::unique_lock<std::mutex> lock(mutex_);
			completedCv_.wait_until(lock, deadline, [this] { return disconnected_ || !completed_.empty(); });
			if (disconnected_) {
				lock.unlock();
				FW_LOG(Capture, warn, "libcamera {}: camera unplugged; waiting for it to come back", id_);
				tearDown();
				unplugged_ = true;
				clock_.restart();
				nextReopen_ = Clock::now() + options_.reopenInterval;
				error_ = fmt::format("libcamera {}: unplugged, waiting for it to come back", id_);
				return ReadStatus::Waiting;
			}
			if (completed_.empty()) {
				error_ = fmt::format("libcamera {}: no frame from the camera in {} ms", id_,
						     options_.frameTimeout.count());
				return ReadStatus::Waiting;
			}
			request = completed_.front();
			completed_.pop_front();
		}

		libcamera::FrameBuffer *buffer = request->findBuffer(stream_);
		common::Result<cv::Mat, std::string> bgr = common::unexpected(std::string("no buffer in the request"));
		if (buffer)
			bgr = convert(*buffer);
		const std::optional<int64_t> ts =
			buffer && buffer->metadata().timestamp
				? std::optional<int64_t>(static_cast<int64_t>(buffer->metadata().timestamp / 1000))
				: std::nullopt;
		const uint32_t sequence = buffer ? buffer->metadata().sequence : 0;

		request->reuse(libcamera::Request::ReuseBuffers);
		if (int ret = camera_->queueRequest(request); ret < 0)
			return fail(fmt::format("libcamera {}: cannot queue a request again ({})", id_, errnoText(ret)));

		if (!bgr) {
			++badFrames_;
			if (badFrames_ % 100 == 1)
				FW_LOG(Capture, warn, "libcamera {}: frame dropped: {} ({} so far)", id_, bgr.error(),
				       badFrames_);
			if (++consecutiveBad >= kMaxConsecutiveBadFrames)
				return fail(fmt::format("libcamera {}: {} frames in a row unusable ({})", id_,
							consecutiveBad, bgr.error()));
			continue;
		}
		const FrameClock::Stamp st = clock_.stamp(ts, sequence, Clock::now());
		out.bgr = std::move(*bgr);
		out.index = st.index;
		out.timestampSec = st.timestampSec;
		return ReadStatus::Ok;
	}
}

std::string LibcameraFrameSource::describe() const
{
	return fmt::format("libcamera {}: {} {}x{} at {:.4g} fps", id_, common::fourccName(pixelFormat_), size_.width,
			   size_.height, clock_.nominalFps());
}

std::vector<CameraInfo> listLibcameraCameras()
{
	quietLibcamera();
	libcamera::CameraManager manager;
	if (int ret = manager.start(); ret < 0) {
		FW_LOG(Capture, warn, "libcamera: cannot start the camera manager ({})", errnoText(ret));
		return {};
	}
	std::vector<CameraInfo> out;
	for (const std::shared_ptr<libcamera::Camera> &camera : manager.cameras()) {
		CameraInfo info;
		info.backend = "libcamera";
		info.spec = "libcamera:" + camera->id();
		const libcamera::ControlList &props = camera->properties();
		if (auto model = props.get(libcamera::properties::Model))
			info.name = *model;
		std::unique_ptr<libcamera::CameraConfiguration> config =
			camera->generateConfiguration({ libcamera::StreamRole::Viewfinder });
		if (!config || config->empty()) {
			info.note = "no viewfinder stream";
			out.push_back(std::move(info));
			continue;
		}
		const libcamera::StreamFormats &formats = config->at(0).formats();
		for (const libcamera::PixelFormat &pf : formats.pixelformats()) {
			const std::vector<libcamera::Size> sizes = formats.sizes(pf);
			if (sizes.empty()) {
				const libcamera::SizeRange r = formats.range(pf);
				CameraMode m;
				m.pixelFormat = pf.fourcc();
				m.readable = readable(pf.fourcc());
				m.size = { static_cast<int>(r.max.width), static_cast<int>(r.max.height) };
				m.minSize = cv::Size(static_cast<int>(r.min.width), static_cast<int>(r.min.height));
				info.modes.push_back(m);
				continue;
			}
			for (const libcamera::Size &s : sizes) {
				CameraMode m;
				m.pixelFormat = pf.fourcc();
				m.readable = readable(pf.fourcc());
				m.size = { static_cast<int>(s.width), static_cast<int>(s.height) };
				info.modes.push_back(m);
			}
		}
		out.push_back(std::move(info));
	}
	manager.stop();
	return out;
}

} /* namespace facewire::sender */
