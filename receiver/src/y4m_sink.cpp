/* SPDX-License-Identifier: MIT */
/* Y4mSink: YUV4MPEG2 writer over a raw file descriptor. */
#include "facewire/receiver/y4m_sink.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <numeric>

#include <fcntl.h>
#include <unistd.h>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/letterbox.h"
#include "facewire/common/log.h"
#include "fd_write.h"
#include "numbered_file.h"

namespace facewire::receiver {

namespace {

constexpr char kFrameTag[] = "FRAME\n";
constexpr std::size_t kFrameTagLen = sizeof(kFrameTag) - 1;

cv::Size evenSize(cv::Size s)
{
	return { (s.width + 1) & ~1, (s.height + 1) & ~1 };
}

std::string headerFor(cv::Size size, std::pair<int, int> rate)
{
	const cv::Size p = evenSize(size);
	return fmt::format("YUV4MPEG2 W{} H{} F{}:{} Ip A1:1 C420jpeg XCOLORRANGE=LIMITED\n",
			   p.width, p.height, rate.first, rate.second);
}

} /* namespace */

Y4mSink::Y4mSink(std::string path)
	: path_(std::move(path)), currentPath_(path_)
{
	if (path_ == "-") {
		stream_ = true;
		streamFd_ = STDOUT_FILENO;
		ownsFd_ = false;
	}
}

Y4mSink::~Y4mSink()
{
	close();
}

std::unique_ptr<Y4mSink> Y4mSink::forDescriptor(int fd, std::string name)
{
	auto sink = std::make_unique<Y4mSink>(std::move(name));
	sink->fd_ = fd;
	sink->ownsFd_ = false;
	sink->stream_ = true;
	sink->streamFd_ = fd;
	return sink;
}

std::pair<int, int> Y4mSink::fpsFraction(double fps)
{
	if (!(fps > 0) || !std::isfinite(fps) || fps > 1000)
		return { 25, 1 };
	if (std::abs(fps - std::round(fps)) < 1e-6)
		return { static_cast<int>(std::lround(fps)), 1 };
	/* NTSC-style rates: 23.976, 29.97, 59.94. */
	const double ntsc = fps * 1001.0 / 1000.0;
	if (std::abs(ntsc - std::round(ntsc)) < 1e-3)
		return { static_cast<int>(std::lround(ntsc)) * 1000, 1001 };
	const int num = static_cast<int>(std::lround(fps * 1000));
	const int g = std::gcd(num, 1000);
	return { num / g, 1000 / g };
}

std::string Y4mSink::header(cv::Size size, double fps)
{
	return headerFor(size, fpsFraction(fps));
}

std::string Y4mSink::startFile()
{
	if (!madePath_) {
		/* The first file of the run is PATH itself, as before re-opens existed. */
		/* Never through a symbolic link: one planted at PATH would aim our truncation at its target. */
		fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0644);
		if (fd_ < 0)
			return fmt::format("y4m:{}: {}{}", path_, std::strerror(errno),
					   errno == ELOOP ? " (a symbolic link; give the real path)" : "");
		madePath_ = true;
		currentPath_ = path_;
	} else {
		auto created = detail::createNextNumbered(path_);
		if (!created)
			return fmt::format("y4m:{}: {}", path_, created.error());
		fd_ = created->fd;
		currentPath_ = created->path;
	}
	ownsFd_ = true;
	headerWritten_ = false;
	return {};
}

std::string Y4mSink::writeHeader(cv::Size size, std::pair<int, int> rate)
{
	size_ = size;
	inSize_ = size;
	rate_ = rate;
	padded_ = evenSize(size);
	frameBuf_.assign(kFrameTagLen + static_cast<std::size_t>(padded_.area()) * 3 / 2, 0);
	std::memcpy(frameBuf_.data(), kFrameTag, kFrameTagLen);

	const std::string h = headerFor(size, rate);
	if (!detail::writeAll(fd_, h.data(), h.size()))
		return fmt::format("y4m:{}: writing the header: {}", currentPath_, std::strerror(errno));
	headerWritten_ = true;
	if (padded_ != size_)
		FW_LOG(Sink, info, "y4m:{}: odd size {}x{} padded to {}x{}", currentPath_,
		       size.width, size.height, padded_.width, padded_.height);
	return {};
}

std::string Y4mSink::open(cv::Size size, double fps)
{
	if (size.width <= 0 || size.height <= 0)
		return fmt::format("y4m:{}: bad frame size {}x{}", path_, size.width, size.height);
	const auto rate = fpsFraction(fps);

	if (stream_) {
		if (fd_ < 0)
			fd_ = streamFd_;
		if (!headerWritten_)
			return writeHeader(size, rate);
		/* A reader of one stream cannot follow a new header: keep ours, fit the frames into it. */
		if (size != inSize_ && size != size_)
			FW_LOG(Sink, info, "y4m:{}: frames of {}x{} letterboxed into the stream's {}x{}", path_,
			       size.width, size.height, size_.width, size_.height);
		if (rate != rate_)
			FW_LOG(Sink, info, "y4m:{}: the stream keeps its rate {}:{} (session asks {}:{})", path_,
			       rate_.first, rate_.second, rate.first, rate.second);
		inSize_ = size;
		return {};
	}

	if (fd_ >= 0 && headerWritten_) {
		if (size == size_ && rate == rate_)
			return {};
		/* y4m has no trailer: the file is complete as it stands; the new size gets a file of its own. */
		FW_LOG(Sink, info, "y4m:{}: {}x{} at {}:{} now, {} is complete", path_, size.width, size.height,
		       rate.first, rate.second, currentPath_);
		::close(fd_);
		fd_ = -1;
	}
	if (fd_ < 0) {
		if (std::string err = startFile(); !err.empty())
			return err;
		if (currentPath_ != path_)
			FW_LOG(Sink, info, "y4m:{}: continuing in {}", path_, currentPath_);
	}
	if (std::string err = writeHeader(size, rate); !err.empty()) {
		/* A file without its header is no y4m; a later open() starts a fresh numbered one. */
		::close(fd_);
		fd_ = -1;
		return err;
	}
	return {};
}

bool Y4mSink::write(const cv::Mat &bgr, int64_t frame)
{
	if (fd_ < 0 || !headerWritten_ || bgr.type() != CV_8UC3 || bgr.size() != inSize_ || frame <= lastFrame_)
		return false;
	lastFrame_ = frame;

	const cv::Mat *src = &bgr;
	if (inSize_ != size_) {
		common::letterbox(bgr, size_, boxed_);
		if (boxed_.empty())
			return false;
		src = &boxed_;
	}
	if (padded_ != size_) {
		cv::copyMakeBorder(*src, padBuf_, 0, padded_.height - size_.height,
				   0, padded_.width - size_.width, cv::BORDER_REPLICATE);
		src = &padBuf_;
	}
	/* cvtColor writes into our buffer: the Mat header wraps it, no reallocation. */
	cv::Mat i420(padded_.height * 3 / 2, padded_.width, CV_8UC1, frameBuf_.data() + kFrameTagLen);
	cv::cvtColor(*src, i420, cv::COLOR_BGR2YUV_I420);
	if (!detail::writeAll(fd_, frameBuf_.data(), frameBuf_.size())) {
		FW_LOG(Sink, warn, "y4m:{}: frame {}: {}", currentPath_, frame, std::strerror(errno));
		return false;
	}
	return true;
}

void Y4mSink::close()
{
	if (fd_ >= 0 && ownsFd_)
		::close(fd_);
	fd_ = -1;
}

std::string Y4mSink::describe() const
{
	return path_ == "-" ? "y4m:- (stdout)" : "y4m:" + path_;
}

} /* namespace facewire::receiver */
