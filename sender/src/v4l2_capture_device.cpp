/* SPDX-License-Identifier: MIT */
/* The real V4l2CaptureDevice: QUERYCAP, enumeration, S_FMT, S_PARM, mmap streaming and poll on a capture node. */
#include "facewire/sender/v4l2_capture_device.h"

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

namespace facewire::sender {

namespace {

/* Enumeration stops here even if a driver keeps answering. */
constexpr uint32_t kMaxEnumIndex = 256;

int xioctl(int fd, unsigned long request, void *arg)
{
	int r;
	do {
		r = ::ioctl(fd, request, arg);
	} while (r < 0 && errno == EINTR);
	return r;
}

std::string cString(const uint8_t *s, std::size_t n)
{
	return std::string(reinterpret_cast<const char *>(s), strnlen(reinterpret_cast<const char *>(s), n));
}

class V4l2CaptureNode : public V4l2CaptureDevice
{
public:
	V4l2CaptureNode() = default;
	~V4l2CaptureNode() override { close(); }

	V4l2CaptureNode(const V4l2CaptureNode &) = delete;
	V4l2CaptureNode &operator=(const V4l2CaptureNode &) = delete;

	common::Result<V4l2Capability, V4l2Error> open(const std::string &path) override
	{
		close();
		path_ = path;
		const int fd = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
		if (fd < 0)
			return common::unexpected(makeV4l2Error(errno, path, "open"));
		fd_ = fd;

		struct stat st = {};
		if (::fstat(fd_, &st) == 0 && !S_ISCHR(st.st_mode)) {
			close();
			return common::unexpected(V4l2Error{ V4l2ErrorKind::NotV4l2, 0,
							     fmt::format("{}: not a V4L2 device (not a character device)",
									 path) });
		}

		v4l2_capability cap = {};
		if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0) {
			V4l2Error e = makeV4l2Error(errno, path, "VIDIOC_QUERYCAP");
			close();
			return common::unexpected(std::move(e));
		}
		V4l2Capability c;
		c.driver = cString(cap.driver, sizeof(cap.driver));
		c.card = cString(cap.card, sizeof(cap.card));
		c.busInfo = cString(cap.bus_info, sizeof(cap.bus_info));
		c.capabilities = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
		return c;
	}

	common::Result<std::vector<V4l2FormatDescription>, V4l2Error> enumFormats() override
	{
		if (fd_ < 0)
			return notOpen();
		std::vector<V4l2FormatDescription> out;
		for (uint32_t i = 0; i < kMaxEnumIndex; ++i) {
			v4l2_fmtdesc d = {};
			d.index = i;
			d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
			if (xioctl(fd_, VIDIOC_ENUM_FMT, &d) < 0) {
				const int err = errno;
				if (err == EINVAL)
					break; /* the end of the list */
				return common::unexpected(makeV4l2Error(err, path_, "VIDIOC_ENUM_FMT"));
			}
			out.push_back({ d.pixelformat, cString(d.description, sizeof(d.description)),
					(d.flags & V4L2_FMT_FLAG_COMPRESSED) != 0 });
		}
		return out;
	}

	common::Result<std::vector<V4l2FrameSizeRange>, V4l2Error> enumFrameSizes(uint32_t pixelFormat) override
	{
		if (fd_ < 0)
			return notOpen();
		std::vector<V4l2FrameSizeRange> out;
		for (uint32_t i = 0; i < kMaxEnumIndex; ++i) {
			v4l2_frmsizeenum s = {};
			s.index = i;
			s.pixel_format = pixelFormat;
			if (xioctl(fd_, VIDIOC_ENUM_FRAMESIZES, &s) < 0) {
				const int err = errno;
				/* EINVAL ends the list; ENOTTY: the driver does not enumerate. */
				if (err == EINVAL || err == ENOTTY)
					break;
				return common::unexpected(makeV4l2Error(err, path_, "VIDIOC_ENUM_FRAMESIZES"));
			}
			if (s.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
				const int w = static_cast<int>(s.discrete.width);
				const int h = static_cast<int>(s.discrete.height);
				out.push_back({ w, h, w, h, 1, 1 });
				continue;
			}
			const auto &sw = s.stepwise;
			out.push_back({ static_cast<int>(sw.min_width), static_cast<int>(sw.min_height),
					static_cast<int>(sw.max_width), static_cast<int>(sw.max_height),
					std::max(1, static_cast<int>(sw.step_width)),
					std::max(1, static_cast<int>(sw.step_height)) });
			break; /* stepwise and continuous have index 0 only */
		}
		return out;
	}

	common::Result<std::vector<V4l2FrameIntervalRange>, V4l2Error>
	enumFrameIntervals(uint32_t pixelFormat, int width, int height) override
	{
		if (fd_ < 0)
			return notOpen();
		std::vector<V4l2FrameIntervalRange> out;
		for (uint32_t i = 0; i < kMaxEnumIndex; ++i) {
			v4l2_frmivalenum v = {};
			v.index = i;
			v.pixel_format = pixelFormat;
			v.width = static_cast<uint32_t>(width);
			v.height = static_cast<uint32_t>(height);
			if (xioctl(fd_, VIDIOC_ENUM_FRAMEINTERVALS, &v) < 0) {
				const int err = errno;
				if (err == EINVAL || err == ENOTTY)
					break;
				return common::unexpected(makeV4l2Error(err, path_, "VIDIOC_ENUM_FRAMEINTERVALS"));
			}
			if (v.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
				const V4l2Fraction f{ v.discrete.numerator, v.discrete.denominator };
				out.push_back({ f, f });
				continue;
			}
			out.push_back({ { v.stepwise.min.numerator, v.stepwise.min.denominator },
					{ v.stepwise.max.numerator, v.stepwise.max.denominator } });
			break;
		}
		return out;
	}

	common::Result<V4l2PixFormat, V4l2Error> setFormat(const V4l2PixFormat &wanted) override
	{
		if (fd_ < 0)
			return notOpen();
		v4l2_format f = {};
		f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		f.fmt.pix.width = static_cast<uint32_t>(wanted.width);
		f.fmt.pix.height = static_cast<uint32_t>(wanted.height);
		f.fmt.pix.pixelformat = wanted.pixelFormat;
		f.fmt.pix.field = V4L2_FIELD_NONE;
		f.fmt.pix.bytesperline = wanted.bytesPerLine;
		f.fmt.pix.sizeimage = wanted.sizeImage;
		if (xioctl(fd_, VIDIOC_S_FMT, &f) < 0)
			return common::unexpected(makeV4l2Error(errno, path_, "VIDIOC_S_FMT"));
		v4l2_format g = {};
		g.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		if (xioctl(fd_, VIDIOC_G_FMT, &g) < 0)
			return common::unexpected(makeV4l2Error(errno, path_, "VIDIOC_G_FMT"));
		V4l2PixFormat got;
		got.pixelFormat = g.fmt.pix.pixelformat;
		got.width = static_cast<int>(g.fmt.pix.width);
		got.height = static_cast<int>(g.fmt.pix.height);
		got.bytesPerLine = g.fmt.pix.bytesperline;
		got.sizeImage = g.fmt.pix.sizeimage;
		return got;
	}

	common::Result<std::optional<V4l2Fraction>, V4l2Error> setFrameInterval(V4l2Fraction interval) override
	{
		if (fd_ < 0)
			return notOpen();
		v4l2_streamparm p = {};
		p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		if (xioctl(fd_, VIDIOC_G_PARM, &p) < 0) {
			const int err = errno;
			if (err == ENOTTY || err == EINVAL)
				return std::optional<V4l2Fraction>();
			return common::unexpected(makeV4l2Error(err, path_, "VIDIOC_G_PARM"));
		}
		if (!(p.parm.capture.capability & V4L2_CAP_TIMEPERFRAME))
			return std::optional<V4l2Fraction>();
		p.parm.capture.timeperframe.numerator = interval.numerator;
		p.parm.capture.timeperframe.denominator = interval.denominator;
		if (xioctl(fd_, VIDIOC_S_PARM, &p) < 0)
			return common::unexpected(makeV4l2Error(errno, path_, "VIDIOC_S_PARM"));
		const auto &t = p.parm.capture.timeperframe;
		if (!t.numerator || !t.denominator)
			return std::optional<V4l2Fraction>();
		return std::optional<V4l2Fraction>(V4l2Fraction{ t.numerator, t.denominator });
	}

	common::Result<uint32_t, V4l2Error> requestBuffers(uint32_t count) override
	{
		if (fd_ < 0)
			return notOpen();
		unmapAll();
		v4l2_requestbuffers r = {};
		r.count = count;
		r.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		r.memory = V4L2_MEMORY_MMAP;
		if (xioctl(fd_, VIDIOC_REQBUFS, &r) < 0)
			return common::unexpected(makeV4l2Error(errno, path_, "VIDIOC_REQBUFS"));
		maps_.assign(r.count, Mapping{});
		return r.count;
	}

	common::Result<V4l2MappedBuffer, V4l2Error> mapBuffer(uint32_t index) override
	{
		if (fd_ < 0)
			return notOpen();
		if (index >= maps_.size())
			return common::unexpected(V4l2Error{ V4l2ErrorKind::Other, EINVAL,
							     fmt::format("{}: buffer {} was not requested", path_, index) });
		v4l2_buffer b = {};
		b.index = index;
		b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		b.memory = V4L2_MEMORY_MMAP;
		if (xioctl(fd_, VIDIOC_QUERYBUF, &b) < 0)
			return common::unexpected(makeV4l2Error(errno, path_, "VIDIOC_QUERYBUF"));
		Mapping &m = maps_[index];
		if (!m.data) {
			void *p = ::mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
			if (p == MAP_FAILED)
				return common::unexpected(makeV4l2Error(errno, path_, "mmap"));
			m.data = p;
			m.length = b.length;
		}
		return V4l2MappedBuffer{ static_cast<const uint8_t *>(m.data), m.length };
	}

	V4l2Error queueBuffer(uint32_t index) override
	{
		if (fd_ < 0)
			return notOpenError();
		v4l2_buffer b = {};
		b.index = index;
		b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		b.memory = V4L2_MEMORY_MMAP;
		if (xioctl(fd_, VIDIOC_QBUF, &b) < 0)
			return makeV4l2Error(errno, path_, "VIDIOC_QBUF");
		return {};
	}

	common::Result<V4l2DequeuedBuffer, V4l2Error> dequeueBuffer() override
	{
		if (fd_ < 0)
			return notOpen();
		v4l2_buffer b = {};
		b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		b.memory = V4L2_MEMORY_MMAP;
		if (xioctl(fd_, VIDIOC_DQBUF, &b) < 0)
			return common::unexpected(makeV4l2Error(errno, path_, "VIDIOC_DQBUF"));
		V4l2DequeuedBuffer d;
		d.index = b.index;
		d.bytesUsed = b.bytesused;
		d.sequence = b.sequence;
		d.error = (b.flags & V4L2_BUF_FLAG_ERROR) != 0;
		const bool unknown = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_UNKNOWN;
		const int64_t us = static_cast<int64_t>(b.timestamp.tv_sec) * 1000000 + b.timestamp.tv_usec;
		if (!unknown && us != 0)
			d.timestampUs = us;
		return d;
	}

	V4l2Error streamOn() override { return streamCall(VIDIOC_STREAMON, "VIDIOC_STREAMON"); }
	V4l2Error streamOff() override { return streamCall(VIDIOC_STREAMOFF, "VIDIOC_STREAMOFF"); }

	common::Result<bool, V4l2Error> waitReadable(int timeoutMs) override
	{
		if (fd_ < 0)
			return notOpen();
		pollfd p = {};
		p.fd = fd_;
		p.events = POLLIN;
		int r;
		do {
			r = ::poll(&p, 1, timeoutMs);
		} while (r < 0 && errno == EINTR);
		if (r < 0)
			return common::unexpected(makeV4l2Error(errno, path_, "poll"));
		if (r == 0)
			return false;
		if (p.revents & (POLLHUP | POLLNVAL))
			return common::unexpected(V4l2Error{ V4l2ErrorKind::Unplugged, ENODEV,
							     fmt::format("{}: unplugged (poll: hang-up)", path_) });
		if (p.revents & POLLERR) {
			/*
			 * videobuf2 also reports POLLERR when nothing is queued or the
			 * stream is off; a device that is gone fails every ioctl with ENODEV.
			 */
			v4l2_capability cap = {};
			if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0 && errno == ENODEV)
				return common::unexpected(makeV4l2Error(ENODEV, path_, "poll"));
			return common::unexpected(V4l2Error{ V4l2ErrorKind::Other, 0,
							     fmt::format("{}: poll reported an error: no buffer "
									 "queued or not streaming",
									 path_) });
		}
		return (p.revents & POLLIN) != 0;
	}

	void close() override
	{
		unmapAll();
		maps_.clear();
		if (fd_ >= 0)
			::close(fd_);
		fd_ = -1;
	}

private:
	struct Mapping {
		void *data = nullptr;
		std::size_t length = 0;
	};

	V4l2Error notOpenError() const
	{
		return { V4l2ErrorKind::Other, EBADF, fmt::format("{}: device not open", path_) };
	}
	common::Unexpected<V4l2Error> notOpen() const { return common::unexpected(notOpenError()); }

	V4l2Error streamCall(unsigned long request, const char *name)
	{
		if (fd_ < 0)
			return notOpenError();
		int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		if (xioctl(fd_, request, &type) < 0)
			return makeV4l2Error(errno, path_, name);
		return {};
	}

	void unmapAll()
	{
		for (Mapping &m : maps_) {
			if (m.data)
				::munmap(m.data, m.length);
			m = Mapping{};
		}
	}

	std::string path_;
	int fd_ = -1;
	std::vector<Mapping> maps_;
};

} /* namespace */

V4l2Error makeV4l2Error(int err, const std::string &path, const std::string &call)
{
	const char *why = std::strerror(err);
	const bool atOpen = call == "open";
	switch (err) {
	case ENOENT:
	case ENXIO:
		if (atOpen)
			return { V4l2ErrorKind::NoDevice, err, fmt::format("{}: no such device ({})", path, why) };
		break;
	case ENODEV:
		if (atOpen)
			return { V4l2ErrorKind::NoDevice, err, fmt::format("{}: no such device ({})", path, why) };
		return { V4l2ErrorKind::Unplugged, err,
			 fmt::format("{}: camera unplugged ({}: {})", path, call, why) };
	case EACCES:
	case EPERM:
		return { V4l2ErrorKind::PermissionDenied, err,
			 fmt::format("{}: permission denied ({}); add the user to group \"video\" "
				     "(usermod -aG video $USER) and log in again",
				     path, why) };
	case EBUSY:
		return { V4l2ErrorKind::Busy, err,
			 fmt::format("{}: device busy: another program is using the camera ({}: {})", path, call,
				     why) };
	case ENOTTY:
		if (call == "VIDIOC_QUERYCAP")
			return { V4l2ErrorKind::NotV4l2, err,
				 fmt::format("{}: not a V4L2 device (VIDIOC_QUERYCAP: {})", path, why) };
		break;
	case EINVAL:
		if (call == "VIDIOC_QUERYCAP")
			return { V4l2ErrorKind::NotV4l2, err,
				 fmt::format("{}: not a V4L2 device (VIDIOC_QUERYCAP: {})", path, why) };
		return { V4l2ErrorKind::Unsupported, err,
			 fmt::format("{}: not supported by the driver ({}: {})", path, call, why) };
	case EAGAIN:
		return { V4l2ErrorKind::WouldBlock, err, fmt::format("{}: {}: {}", path, call, why) };
	case EISDIR:
		return { V4l2ErrorKind::NotV4l2, err, fmt::format("{}: not a V4L2 device ({})", path, why) };
	default:
		break;
	}
	return { V4l2ErrorKind::Other, err, fmt::format("{}: {}: {}", path, call, why) };
}

V4l2Error checkCaptureCapability(const V4l2Capability &caps, const std::string &path)
{
	const uint32_t c = caps.capabilities;
	const std::string name = caps.card.empty() ? std::string("device") : caps.card;
	if (!(c & V4L2_CAP_VIDEO_CAPTURE)) {
		std::string what;
		if (c & V4L2_CAP_META_CAPTURE)
			what = "a metadata node";
		else if (c & V4L2_CAP_VIDEO_CAPTURE_MPLANE)
			what = "multi-planar capture only, which facewire does not read";
		else if (c & (V4L2_CAP_VIDEO_OUTPUT | V4L2_CAP_VIDEO_OUTPUT_MPLANE))
			what = "a video output device";
		else if (c & V4L2_CAP_VIDEO_M2M)
			what = "a memory-to-memory device";
		else
			what = fmt::format("capabilities {:#010x}", c);
		return { V4l2ErrorKind::NotCapture, 0,
			 fmt::format("{}: {} is not a video capture device ({})", path, name, what) };
	}
	if (!(c & V4L2_CAP_STREAMING))
		return { V4l2ErrorKind::NotCapture, 0,
			 fmt::format("{}: {} captures but does not support streaming I/O", path, name) };
	return {};
}

std::unique_ptr<V4l2CaptureDevice> createV4l2CaptureDevice()
{
	return std::make_unique<V4l2CaptureNode>();
}

common::Result<std::vector<V4l2FormatModes>, V4l2Error> enumerateModes(V4l2CaptureDevice &device)
{
	auto formats = device.enumFormats();
	if (!formats)
		return common::unexpected(formats.error());
	std::vector<V4l2FormatModes> out;
	for (const V4l2FormatDescription &f : *formats) {
		V4l2FormatModes fm;
		fm.format = f;
		auto sizes = device.enumFrameSizes(f.pixelFormat);
		if (!sizes)
			return common::unexpected(sizes.error());
		for (const V4l2FrameSizeRange &s : *sizes) {
			auto intervals = device.enumFrameIntervals(f.pixelFormat, s.maxWidth, s.maxHeight);
			if (!intervals)
				return common::unexpected(intervals.error());
			fm.sizes.push_back({ s, std::move(*intervals) });
		}
		out.push_back(std::move(fm));
	}
	return out;
}

} /* namespace facewire::sender */
