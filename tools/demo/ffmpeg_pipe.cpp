/* SPDX-License-Identifier: MIT */
/* fork/exec of ffmpeg with a stdin pipe, and the wait that tells how it ended. */
#include "ffmpeg_pipe.h"

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fmt/format.h>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace facewire::tools {

using common::unexpected;

std::string FfmpegPipe::findExecutable(const std::string &name)
{
	if (name.find('/') != std::string::npos)
		return ::access(name.c_str(), X_OK) == 0 ? name : std::string();
	const char *path = std::getenv("PATH");
	std::stringstream dirs(path ? path : "/usr/bin:/bin");
	for (std::string dir; std::getline(dirs, dir, ':');) {
		const std::string candidate = (dir.empty() ? std::string(".") : dir) + "/" + name;
		if (::access(candidate.c_str(), X_OK) == 0)
			return candidate;
	}
	return {};
}

common::Result<std::unique_ptr<FfmpegPipe>, std::string>
FfmpegPipe::start(const FfmpegOptions &o, const std::string &outPath)
{
	const std::string exe = findExecutable(o.executable);
	if (exe.empty())
		return unexpected(fmt::format("ffmpeg not found ('{}'); install it (apt-get install ffmpeg) "
					      "or pass --ffmpeg PATH", o.executable));
	if (o.size.width <= 0 || o.size.height <= 0 || o.size.width % 2 || o.size.height % 2)
		return unexpected(fmt::format("frame size {}x{} must be positive and even for yuv420p",
					      o.size.width, o.size.height));

	const std::vector<std::string> args = {
		exe, "-hide_banner", "-loglevel", "error", "-nostdin", "-y",
		"-f", "rawvideo", "-pix_fmt", "bgr24",
		"-s", fmt::format("{}x{}", o.size.width, o.size.height),
		"-framerate", fmt::format("{}", o.fps), "-i", "pipe:0",
		"-c:v", "libx264", "-preset", "medium", "-crf", std::to_string(o.crf),
		"-pix_fmt", "yuv420p", "-r", fmt::format("{}", o.fps),
		"-movflags", "+faststart", outPath,
	};
	std::vector<char *> argv;
	for (const std::string &a : args)
		argv.push_back(const_cast<char *>(a.c_str()));
	argv.push_back(nullptr);

	int fds[2];
	if (::pipe(fds) < 0)
		return unexpected(fmt::format("pipe: {}", std::strerror(errno)));

	/* A dead encoder must show up as EPIPE from write(), not kill us. */
	std::signal(SIGPIPE, SIG_IGN);

	const pid_t pid = ::fork();
	if (pid < 0) {
		const int err = errno;
		::close(fds[0]);
		::close(fds[1]);
		return unexpected(fmt::format("fork: {}", std::strerror(err)));
	}
	if (pid == 0) {
		::dup2(fds[0], STDIN_FILENO);
		::close(fds[0]);
		::close(fds[1]);
		::execv(exe.c_str(), argv.data());
		_exit(127);
	}
	::close(fds[0]);
	return std::unique_ptr<FfmpegPipe>(new FfmpegPipe(pid, fds[1], o.size));
}

FfmpegPipe::~FfmpegPipe()
{
	if (pid_ > 0)
		finish();
}

int FfmpegPipe::write(const cv::Mat &bgr)
{
	if (fd_ < 0)
		return -EBADF;
	if (bgr.size() != size_ || bgr.type() != CV_8UC3)
		return -EINVAL;
	const cv::Mat packed = bgr.isContinuous() ? bgr : bgr.clone();
	const auto *p = packed.ptr<unsigned char>();
	std::size_t left = packed.total() * packed.elemSize();
	while (left > 0) {
		const ssize_t n = ::write(fd_, p, left);
		if (n < 0) {
			if (errno == EINTR)
				continue;
			return -errno;
		}
		p += n;
		left -= static_cast<std::size_t>(n);
	}
	return 0;
}

std::string FfmpegPipe::finish()
{
	if (fd_ >= 0) {
		::close(fd_);
		fd_ = -1;
	}
	if (pid_ <= 0)
		return {};
	int status = 0;
	pid_t r;
	do {
		r = ::waitpid(pid_, &status, 0);
	} while (r < 0 && errno == EINTR);
	const pid_t pid = pid_;
	pid_ = -1;
	if (r < 0)
		return fmt::format("waitpid({}): {}", pid, std::strerror(errno));
	if (WIFEXITED(status) && WEXITSTATUS(status) == 0)
		return {};
	if (WIFEXITED(status) && WEXITSTATUS(status) == 127)
		return "ffmpeg could not be started";
	if (WIFEXITED(status))
		return fmt::format("ffmpeg failed with exit status {} (its message is above)", WEXITSTATUS(status));
	return fmt::format("ffmpeg killed by signal {}", WTERMSIG(status));
}

} /* namespace facewire::tools */
