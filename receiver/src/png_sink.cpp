/* SPDX-License-Identifier: MIT */
/* PngSink: frames as numbered PNG files. */
#include "facewire/receiver/png_sink.h"

#include <cerrno>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <unistd.h>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "facewire/common/log.h"
#include "fd_write.h"

namespace facewire::receiver {

PngSink::PngSink(std::string dir)
	: dir_(std::move(dir))
{
}

std::string PngSink::pathOf(int64_t frame) const
{
	return fmt::format("{}/{:06d}.png", dir_, frame);
}

std::string PngSink::open(cv::Size size, double fps)
{
	(void)fps;
	std::error_code ec;
	std::filesystem::create_directories(dir_, ec);
	if (ec)
		return fmt::format("png:{}: cannot create the directory: {}", dir_, ec.message());
	if (!std::filesystem::is_directory(dir_, ec))
		return fmt::format("png:{}: not a directory", dir_);
	if (::access(dir_.c_str(), W_OK) != 0)
		return fmt::format("png:{}: {}", dir_, std::strerror(errno));
	size_ = size;
	open_ = true;
	return {};
}

bool PngSink::write(const cv::Mat &bgr, int64_t frame)
{
	if (!open_ || bgr.type() != CV_8UC3 || bgr.size() != size_)
		return false;
	/* Names follow frame numbers, so a number at or below one written already would overwrite that file. */
	if (frame <= lastFrame_) {
		FW_LOG(Sink, warn, "png:{}: frame {} after {}: refused, it would overwrite", dir_, frame, lastFrame_);
		return false;
	}
	/* imencode + our own write: errors come back as errno, not as an exception from imwrite. */
	try {
		if (!cv::imencode(".png", bgr, encoded_, { cv::IMWRITE_PNG_COMPRESSION, 1 }))
			return false;
	} catch (const cv::Exception &e) {
		FW_LOG(Sink, warn, "png:{}: encoding frame {}: {}", dir_, frame, e.what());
		return false;
	}
	const std::string path = pathOf(frame);
	const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd < 0) {
		FW_LOG(Sink, warn, "png:{}: {}", path, std::strerror(errno));
		return false;
	}
	lastFrame_ = frame;
	const bool ok = detail::writeAll(fd, encoded_.data(), encoded_.size());
	const int err = errno;
	if (::close(fd) != 0 || !ok) {
		FW_LOG(Sink, warn, "png:{}: {}", path, std::strerror(ok ? errno : err));
		return false;
	}
	return true;
}

} /* namespace facewire::receiver */
