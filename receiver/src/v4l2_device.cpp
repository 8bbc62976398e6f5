/* SPDX-License-Identifier: MIT */
/* The real V4l2Device: open, QUERYCAP, S_FMT/G_FMT, write on a V4L2 output node. */
#include "facewire/receiver/v4l2_device.h"

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <fmt/format.h>

#include "facewire/common/pixel_format_conversion.h"

#include "fd_write.h"

namespace facewire::receiver {

namespace {

int xioctl(int fd, unsigned long request, void *arg)
{
	int r;
	do {
		r = ::ioctl(fd, request, arg);
	} while (r < 0 && errno == EINTR);
	return r;
}

class V4l2DeviceNode : public V4l2Device
{
public:
	~V4l2DeviceNode() override { close(); }

	std::string open(const std::string &path) override
	{
		path_ = path;
		fd_ = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
		if (fd_ < 0) {
			const int err = errno;
			if (err == ENOENT || err == ENXIO || err == ENODEV)
				return fmt::format("{}: no such device ({})", path, std::strerror(err));
			if (err == EBUSY)
				return fmt::format("{}: device busy ({})", path, std::strerror(err));
			return fmt::format("{}: cannot open: {}", path, std::strerror(err));
		}
		v4l2_capability cap = {};
		if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0) {
			const int err = errno;
			close();
			return fmt::format("{}: not a V4L2 device (VIDIOC_QUERYCAP: {})", path, std::strerror(err));
		}
		const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
		name_ = fmt::format("{} ({})", reinterpret_cast<const char *>(cap.card),
				    reinterpret_cast<const char *>(cap.driver));
		if (!(caps & V4L2_CAP_VIDEO_OUTPUT)) {
			close();
			return fmt::format("{}: {} is not a video output device (capture devices cannot be written)",
					   path, name_);
		}
		if (!(caps & V4L2_CAP_READWRITE)) {
			close();
			return fmt::format("{}: {} does not support write()", path, name_);
		}
		return {};
	}

	common::Result<V4l2Format, std::string> setFormat(const V4l2Format &wanted) override
	{
		if (fd_ < 0)
			return common::unexpected(std::string("device not open"));
		v4l2_format f = {};
		f.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
		f.fmt.pix.width = static_cast<uint32_t>(wanted.width);
		f.fmt.pix.height = static_cast<uint32_t>(wanted.height);
		f.fmt.pix.pixelformat = wanted.pixelFormat;
		f.fmt.pix.field = V4L2_FIELD_NONE;
		f.fmt.pix.bytesperline = wanted.bytesPerLine;
		f.fmt.pix.sizeimage = wanted.sizeImage;
		f.fmt.pix.colorspace = V4L2_COLORSPACE_SMPTE170M;
		if (xioctl(fd_, VIDIOC_S_FMT, &f) < 0) {
			const int err = errno;
			if (err == EBUSY)
				return common::unexpected(fmt::format("{}: busy: another process is streaming ({})",
								      path_, std::strerror(err)));
			return common::unexpected(fmt::format("{}: format {} {}x{} refused (VIDIOC_S_FMT: {})", path_,
							      common::fourccName(wanted.pixelFormat), wanted.width,
							      wanted.height, std::strerror(err)));
		}
		v4l2_format g = {};
		g.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
		if (xioctl(fd_, VIDIOC_G_FMT, &g) < 0) {
			const int err = errno;
			return common::unexpected(fmt::format("{}: VIDIOC_G_FMT: {}", path_, std::strerror(err)));
		}
		V4l2Format got;
		got.pixelFormat = g.fmt.pix.pixelformat;
		got.width = static_cast<int>(g.fmt.pix.width);
		got.height = static_cast<int>(g.fmt.pix.height);
		got.bytesPerLine = g.fmt.pix.bytesperline;
		got.sizeImage = g.fmt.pix.sizeimage;
		return got;
	}

	std::string write(const uint8_t *data, std::size_t size) override
	{
		if (fd_ < 0)
			return "device not open";
		if (!detail::writeAll(fd_, data, size))
			return fmt::format("{}: write: {}", path_, std::strerror(errno));
		return {};
	}

	void close() override
	{
		if (fd_ >= 0)
			::close(fd_);
		fd_ = -1;
	}

	std::string describe() const override { return name_.empty() ? path_ : path_ + ": " + name_; }

private:
	std::string path_;
	std::string name_;
	int fd_ = -1;
};

} /* namespace */

std::unique_ptr<V4l2Device> createV4l2Device()
{
	return std::make_unique<V4l2DeviceNode>();
}


} /* namespace facewire::receiver */
