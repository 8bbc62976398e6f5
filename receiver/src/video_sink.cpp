/* SPDX-License-Identifier: MIT */
/* VideoSink: ffmpeg child process behind a pipe. */
#include "facewire/receiver/video_sink.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <thread>

#include <fcntl.h>
#include <sys/stat.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "facewire/common/log.h"
#include "facewire/receiver/y4m_sink.h"
#include "fd_write.h"
#include "numbered_file.h"

extern char **environ;

namespace facewire::receiver {

namespace {

std::string extensionOf(const std::string &path)
{
	const auto slash = path.find_last_of('/');
	const auto dot = path.find_last_of('.');
	if (dot == std::string::npos || (slash != std::string::npos && dot < slash))
		return {};
	std::string ext = path.substr(dot + 1);
	std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
	return ext;
}

std::string describeStatus(int status)
{
	if (WIFEXITED(status))
		return fmt::format("ffmpeg exited with status {}", WEXITSTATUS(status));
	if (WIFSIGNALED(status))
		return fmt::format("ffmpeg killed by signal {}", WTERMSIG(status));
	return "ffmpeg ended abnormally";
}

} /* namespace */

VideoSink::VideoSink(std::string path)
	: path_(std::move(path))
{
}

VideoSink::~VideoSink()
{
	close();
}

std::optional<std::vector<std::string>> VideoSink::encoderArgs(const std::string &path)
{
	const std::string ext = extensionOf(path);
	if (ext == "mp4" || ext == "mkv" || ext == "mov")
		return std::vector<std::string>{ "-c:v", "libx264", "-preset", "veryfast", "-crf", "18",
						 "-pix_fmt", "yuv420p" };
	if (ext == "webm")
		return std::vector<std::string>{ "-c:v", "libvpx-vp9", "-deadline", "realtime", "-b:v", "0",
						 "-crf", "30", "-pix_fmt", "yuv420p" };
	if (ext == "avi")
		return std::vector<std::string>{ "-c:v", "mjpeg", "-q:v", "3", "-pix_fmt", "yuvj420p" };
	return std::nullopt;
}

std::string VideoSink::open(cv::Size size, double fps)
{
	const auto codec = encoderArgs(path_);
	if (!codec)
		return error_ = fmt::format("video:{}: unknown extension (use .mp4, .mkv, .mov, .webm or .avi)", path_);
	if (size.width <= 0 || size.height <= 0)
		return error_ = fmt::format("video:{}: bad frame size {}x{}", path_, size.width, size.height);
	const auto rate = Y4mSink::fpsFraction(fps);
	if (pid_ >= 0) {
		if (size == size_ && rate == rate_)
			return {};
		/* ffmpeg writes the container's index at EOF: finish this file whole, then a new one for the new size. */
		FW_LOG(Sink, info, "video:{}: {}x{} at {}:{} now, finishing {}", path_, size.width, size.height,
		       rate.first, rate.second, currentPath_);
		close();
	}
	error_.clear();

	std::string output = path_;
	bool reserved = false;
	if (!madePath_) {
		/* ffmpeg -y follows a symbolic link planted at PATH and truncates its target: refuse one. */
		struct stat st;
		if (::lstat(path_.c_str(), &st) == 0 && S_ISLNK(st.st_mode))
			return error_ = fmt::format("video:{}: a symbolic link; give the real path", path_);
	}
	if (madePath_) {
		/* Reserve the name with O_EXCL: an existing file is never handed to ffmpeg -y. */
		auto created = detail::createNextNumbered(path_);
		if (!created)
			return error_ = fmt::format("video:{}: {}", path_, created.error());
		::close(created->fd);
		output = created->path;
		reserved = true;
		FW_LOG(Sink, info, "video:{}: continuing in {}", path_, output);
	}

	int fds[2];
	if (pipe2(fds, O_CLOEXEC) != 0) {
		error_ = fmt::format("video:{}: pipe: {}", path_, std::strerror(errno));
		if (reserved)
			::unlink(output.c_str()); /* still the empty file we made */
		return error_;
	}

	const auto [num, den] = rate;
	std::vector<std::string> args = {
		"ffmpeg", "-hide_banner", "-nostats", "-loglevel", "error", "-y",
		"-f", "rawvideo", "-pix_fmt", "bgr24", "-s", fmt::format("{}x{}", size.width, size.height),
		"-framerate", fmt::format("{}/{}", num, den), "-i", "pipe:0",
		"-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2",
	};
	args.insert(args.end(), codec->begin(), codec->end());
	args.push_back(output);
	std::vector<char *> argv;
	for (auto &a : args)
		argv.push_back(a.data());
	argv.push_back(nullptr);

	posix_spawn_file_actions_t actions;
	posix_spawn_file_actions_init(&actions);
	posix_spawn_file_actions_adddup2(&actions, fds[0], STDIN_FILENO);
	posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
	pid_t pid;
	const int ret = posix_spawnp(&pid, "ffmpeg", &actions, nullptr, argv.data(), environ);
	posix_spawn_file_actions_destroy(&actions);
	::close(fds[0]);
	if (ret != 0) {
		::close(fds[1]);
		if (reserved)
			::unlink(output.c_str());
		return error_ = fmt::format("video:{}: cannot run ffmpeg: {}", path_, std::strerror(ret));
	}
	pid_ = pid;
	pipe_ = fds[1];
	size_ = size;
	rate_ = rate;
	madePath_ = true;
	currentPath_ = output;
	return {};
}

bool VideoSink::write(const cv::Mat &bgr, int64_t frame)
{
	if (pipe_ < 0 || bgr.type() != CV_8UC3 || bgr.size() != size_)
		return false;
	const cv::Mat *src = &bgr;
	if (!bgr.isContinuous()) {
		bgr.copyTo(packed_);
		src = &packed_;
	}
	if (!detail::writeAll(pipe_, src->data, src->total() * src->elemSize())) {
		error_ = fmt::format("video:{}: frame {}: ffmpeg stopped reading: {}", currentPath_, frame,
				     std::strerror(errno));
		FW_LOG(Sink, warn, "{}", error_);
		return false;
	}
	return true;
}

void VideoSink::close()
{
	if (pipe_ >= 0) {
		::close(pipe_);
		pipe_ = -1;
	}
	if (pid_ < 0)
		return;

	/* ffmpeg finishes the file after EOF; bounded, so a wedged child cannot hang shutdown. */
	int status = 0;
	const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(kCloseTimeoutMs);
	pid_t r;
	while ((r = waitpid(pid_, &status, WNOHANG)) == 0 && std::chrono::steady_clock::now() < deadline)
		std::this_thread::sleep_for(std::chrono::milliseconds(5));
	if (r == 0) {
		::kill(pid_, SIGKILL);
		waitpid(pid_, &status, 0);
		error_ = fmt::format("video:{}: ffmpeg did not finish within {} ms, killed", currentPath_, kCloseTimeoutMs);
	} else if (r < 0) {
		error_ = fmt::format("video:{}: waitpid: {}", currentPath_, std::strerror(errno));
	} else if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
		error_ = fmt::format("video:{}: {}", currentPath_, describeStatus(status));
	}
	pid_ = -1;
	if (!error_.empty())
		FW_LOG(Sink, error, "{}", error_);
}

} /* namespace facewire::receiver */
