/* SPDX-License-Identifier: MIT */
/* ffmpeg child process fed through a pipe. */
#include "video_writer.h"

#include <cerrno>
#include <csignal>
#include <cstring>
#include <vector>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

extern char **environ;

namespace facewire::tools {

VideoWriter::~VideoWriter()
{
	close();
}

std::string VideoWriter::open(const std::string &path, cv::Size size, double fps, int crf)
{
	int fds[2];
	if (pipe2(fds, O_CLOEXEC) != 0)
		return fmt::format("pipe: {}", std::strerror(errno));

	/* yuv420p needs even sizes; odd ones are padded by one pixel. */
	const std::vector<std::string> args = {
		"ffmpeg", "-hide_banner", "-loglevel", "error", "-y",
		"-f", "rawvideo", "-pix_fmt", "bgr24", "-s", fmt::format("{}x{}", size.width, size.height),
		"-r", fmt::format("{}", fps), "-i", "-",
		"-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2",
		"-c:v", "libx264", "-preset", "medium", "-crf", std::to_string(crf), "-pix_fmt", "yuv420p",
		path,
	};
	std::vector<char *> argv;
	for (const auto &a : args)
		argv.push_back(const_cast<char *>(a.c_str()));
	argv.push_back(nullptr);

	posix_spawn_file_actions_t actions;
	posix_spawn_file_actions_init(&actions);
	posix_spawn_file_actions_adddup2(&actions, fds[0], STDIN_FILENO);
	pid_t pid;
	const int ret = posix_spawnp(&pid, "ffmpeg", &actions, nullptr, argv.data(), environ);
	posix_spawn_file_actions_destroy(&actions);
	::close(fds[0]);
	if (ret != 0) {
		::close(fds[1]);
		return fmt::format("cannot run ffmpeg: {}", std::strerror(ret));
	}
	pid_ = pid;
	pipe_ = fdopen(fds[1], "wb");
	size_ = size;
	/* A dead ffmpeg must fail write(), not kill us with SIGPIPE. */
	std::signal(SIGPIPE, SIG_IGN);
	return {};
}

bool VideoWriter::write(const cv::Mat &bgr)
{
	if (!pipe_ || bgr.size() != size_ || bgr.type() != CV_8UC3)
		return false;
	for (int y = 0; y < bgr.rows; ++y)
		if (fwrite(bgr.ptr(y), 3, static_cast<std::size_t>(bgr.cols), pipe_) != static_cast<std::size_t>(bgr.cols))
			return false;
	return true;
}

bool VideoWriter::close()
{
	if (!pipe_)
		return true;
	fclose(pipe_);
	pipe_ = nullptr;
	int status = 0;
	if (waitpid(pid_, &status, 0) < 0)
		return false;
	pid_ = -1;
	return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

} /* namespace facewire::tools */
