/* SPDX-License-Identifier: MIT */
/* Frame sources over files: clips (OpenCV/FFmpeg), image sequences, single images. */
#include "facewire/sender/file_frame_source.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "facewire/common/log.h"

namespace facewire::sender {

namespace fs = std::filesystem;

namespace {

/* Highest first index searched for a printf pattern; sequences rarely start later. */
constexpr int kMaxPatternStartIndex = 1000;
/* A clip that ends more than this many frames before its declared count was
 * cut short; containers estimate the count from the duration, off by a frame or two. */
constexpr int64_t kTruncationSlackFrames = 2;

constexpr std::array kImageExtensions = { ".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff",
					  ".webp", ".ppm", ".pgm", ".pnm" };

std::string lowerExtension(const fs::path &p)
{
	std::string ext = p.extension().string();
	std::transform(ext.begin(), ext.end(), ext.begin(),
		       [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
	return ext;
}

bool hasImageExtension(const fs::path &p)
{
	const std::string ext = lowerExtension(p);
	return std::find(kImageExtensions.begin(), kImageExtensions.end(), ext) != kImageExtensions.end();
}

/* True when `s` holds exactly one printf integer conversion (%d, %05d, ...) and no other '%'. */
bool isIntegerPattern(const std::string &s)
{
	int conversions = 0;
	for (std::size_t i = 0; i < s.size(); ++i) {
		if (s[i] != '%')
			continue;
		if (i + 1 < s.size() && s[i + 1] == '%') {
			++i;
			continue;
		}
		std::size_t j = i + 1;
		while (j < s.size() && std::isdigit(static_cast<unsigned char>(s[j])))
			++j;
		if (j >= s.size() || (s[j] != 'd' && s[j] != 'u' && s[j] != 'i'))
			return false;
		++conversions;
		i = j;
	}
	return conversions == 1;
}

std::string formatPattern(const std::string &pattern, int index)
{
	std::vector<char> buf(pattern.size() + 32);
	const int n = std::snprintf(buf.data(), buf.size(), pattern.c_str(), index);
	if (n < 0)
		return {};
	return std::string(buf.data(), std::min<std::size_t>(static_cast<std::size_t>(n), buf.size() - 1));
}

bool isFile(const fs::path &p)
{
	std::error_code ec;
	return fs::is_regular_file(p, ec);
}

/* Decodes an image as 8UC3 BGR whatever its depth or channel count. */
cv::Mat readImage(const std::string &path)
{
	return cv::imread(path, cv::IMREAD_COLOR);
}

class ImageSequenceSource : public FrameSource
{
public:
	ImageSequenceSource(std::string description, std::vector<std::string> files, cv::Mat first, double fps)
		: description_(std::move(description)), files_(std::move(files)),
		  first_(std::move(first)), fps_(fps), size_(first_.size())
	{
	}

	ReadStatus read(Frame &out) override
	{
		if (status_ != ReadStatus::Ok)
			return status_;
		if (next_ >= files_.size()) {
			status_ = ReadStatus::End;
			return status_;
		}

		cv::Mat img;
		if (next_ == 0 && !first_.empty())
			img = std::move(first_);
		else
			img = readImage(files_[next_]);

		if (img.empty())
			return fail(fmt::format("cannot decode image {}", files_[next_]));
		if (img.size() != size_)
			return fail(fmt::format("image {} is {}x{}, the sequence is {}x{}", files_[next_],
						img.cols, img.rows, size_.width, size_.height));

		out.bgr = std::move(img);
		out.index = static_cast<int64_t>(next_);
		out.timestampSec = static_cast<double>(next_) / fps_;
		++next_;
		return ReadStatus::Ok;
	}

	double fps() const override { return fps_; }
	cv::Size size() const override { return size_; }
	int64_t frameCountHint() const override { return static_cast<int64_t>(files_.size()); }
	std::string describe() const override { return description_; }
	std::string lastError() const override { return error_; }

private:
	ReadStatus fail(std::string why)
	{
		error_ = std::move(why);
		FW_LOG(Capture, error, "{}: {}", description_, error_);
		status_ = ReadStatus::Error;
		return status_;
	}

	std::string description_;
	std::vector<std::string> files_;
	cv::Mat first_; /* decoded at open to learn the size; handed out as frame 0 */
	double fps_;
	cv::Size size_;
	std::size_t next_ = 0;
	ReadStatus status_ = ReadStatus::Ok;
	std::string error_;
};

class VideoFileSource : public FrameSource
{
public:
	VideoFileSource(std::string path, cv::VideoCapture cap, double fps, cv::Size size, int64_t count)
		: path_(std::move(path)), cap_(std::move(cap)), fps_(fps), size_(size), count_(count)
	{
	}

	ReadStatus read(Frame &out) override
	{
		if (status_ != ReadStatus::Ok)
			return status_;

		cv::Mat img;
		if (!cap_.read(img) || img.empty()) {
			/* OpenCV reports a decode failure and the end of the stream the
			 * same way; the declared length tells them apart. */
			if (count_ > 0 && next_ + kTruncationSlackFrames < count_) {
				error_ = fmt::format("stream ended at frame {} of {}: truncated or corrupt",
						     next_, count_);
				FW_LOG(Capture, error, "{}: {}", path_, error_);
				status_ = ReadStatus::Error;
			} else {
				status_ = ReadStatus::End;
			}
			cap_.release();
			return status_;
		}

		if (img.type() == CV_8UC1)
			cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
		else if (img.type() == CV_8UC4)
			cv::cvtColor(img, img, cv::COLOR_BGRA2BGR);
		if (img.type() != CV_8UC3) {
			error_ = fmt::format("frame {} has unsupported pixel type {}", next_, img.type());
			FW_LOG(Capture, error, "{}: {}", path_, error_);
			status_ = ReadStatus::Error;
			return status_;
		}

		out.bgr = std::move(img);
		out.index = next_;
		out.timestampSec = static_cast<double>(next_) / fps_;
		++next_;
		return ReadStatus::Ok;
	}

	double fps() const override { return fps_; }
	cv::Size size() const override { return size_; }
	int64_t frameCountHint() const override { return count_; }
	std::string describe() const override
	{
		return fmt::format("clip {} ({}x{} at {:.3g} fps, ~{} frames)", path_, size_.width,
				   size_.height, fps_, count_);
	}
	std::string lastError() const override { return error_; }

private:
	std::string path_;
	cv::VideoCapture cap_;
	double fps_;
	cv::Size size_;
	int64_t count_;
	int64_t next_ = 0;
	ReadStatus status_ = ReadStatus::Ok;
	std::string error_;
};

using OpenResult = common::Result<std::unique_ptr<FrameSource>, std::string>;

OpenResult makeSequence(std::string description, std::vector<std::string> files, double fpsOverride)
{
	cv::Mat first = readImage(files.front());
	if (first.empty())
		return common::unexpected(fmt::format("{}: cannot decode image {}", description, files.front()));
	const double fps = fpsOverride > 0 ? fpsOverride : kDefaultImageSequenceFps;
	return std::unique_ptr<FrameSource>(
		new ImageSequenceSource(std::move(description), std::move(files), std::move(first), fps));
}

OpenResult openPattern(const std::string &pattern, double fpsOverride)
{
	int start = -1;
	for (int i = 0; i <= kMaxPatternStartIndex; ++i) {
		if (isFile(formatPattern(pattern, i))) {
			start = i;
			break;
		}
	}
	if (start < 0)
		return common::unexpected(fmt::format("{}: no file matches the pattern (indices 0..{})",
						      pattern, kMaxPatternStartIndex));

	std::vector<std::string> files;
	for (int i = start;; ++i) {
		std::string name = formatPattern(pattern, i);
		if (!isFile(name))
			break;
		files.push_back(std::move(name));
	}
	std::string description =
		fmt::format("image sequence {} ({} files from index {})", pattern, files.size(), start);
	return makeSequence(std::move(description), std::move(files), fpsOverride);
}

OpenResult openDirectory(const fs::path &dir, double fpsOverride)
{
	std::vector<std::string> files;
	std::error_code ec;
	for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
		if (isFile(it->path()) && hasImageExtension(it->path()))
			files.push_back(it->path().string());
	}
	if (ec)
		return common::unexpected(fmt::format("{}: cannot list directory: {}", dir.string(), ec.message()));
	if (files.empty())
		return common::unexpected(fmt::format("{}: directory holds no image files", dir.string()));
	std::sort(files.begin(), files.end());
	std::string description = fmt::format("image directory {} ({} files)", dir.string(), files.size());
	return makeSequence(std::move(description), std::move(files), fpsOverride);
}

OpenResult openClip(const std::string &path, double fpsOverride)
{
	cv::VideoCapture cap;
	if (!cap.open(path, cv::CAP_FFMPEG) || !cap.isOpened())
		return common::unexpected(fmt::format("{}: not a video OpenCV/FFmpeg can decode", path));

	const cv::Size size(static_cast<int>(cap.get(cv::CAP_PROP_FRAME_WIDTH)),
			    static_cast<int>(cap.get(cv::CAP_PROP_FRAME_HEIGHT)));
	if (size.width <= 0 || size.height <= 0)
		return common::unexpected(fmt::format("{}: video stream has no frame size", path));

	double fps = cap.get(cv::CAP_PROP_FPS);
	if (fpsOverride > 0) {
		fps = fpsOverride;
	} else if (!(fps > 0 && std::isfinite(fps))) {
		FW_LOG(Capture, warn, "{}: no frame rate in the stream, assuming {}", path,
		       kDefaultImageSequenceFps);
		fps = kDefaultImageSequenceFps;
	}

	const double count = cap.get(cv::CAP_PROP_FRAME_COUNT);
	const int64_t countHint = count > 0 && std::isfinite(count) ? static_cast<int64_t>(count) : -1;

	return std::unique_ptr<FrameSource>(new VideoFileSource(path, std::move(cap), fps, size, countHint));
}

} /* namespace */

OpenResult openFileSource(const std::string &path, double fpsOverride)
{
	if (path.empty())
		return common::unexpected(std::string("empty path"));

	if (path.find('%') != std::string::npos) {
		if (!isIntegerPattern(path))
			return common::unexpected(fmt::format("{}: a pattern needs exactly one integer "
							      "conversion such as %05d",
							      path));
		return openPattern(path, fpsOverride);
	}

	std::error_code ec;
	const fs::file_status st = fs::status(path, ec);
	if (ec || !fs::exists(st))
		return common::unexpected(fmt::format("{}: no such file or directory", path));
	if (fs::is_directory(st))
		return openDirectory(path, fpsOverride);
	if (!fs::is_regular_file(st))
		return common::unexpected(fmt::format("{}: not a regular file", path));

	if (hasImageExtension(path))
		return makeSequence(fmt::format("image {}", path), { path }, fpsOverride);
	return openClip(path, fpsOverride);
}

} /* namespace facewire::sender */
