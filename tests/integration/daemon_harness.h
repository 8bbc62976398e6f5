/* SPDX-License-Identifier: MIT */
/* What the loopback tests share: child processes, ports, clips, y4m and JSON files. */
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <nlohmann/json.hpp>
#include <spawn.h>
#include <sys/socket.h>
#include <fcntl.h>
#include <cstdlib>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

extern char **environ;

namespace facewire_test {

namespace fs = std::filesystem;
using nlohmann::json;

inline const fs::path kBin = FACEWIRE_BIN_DIR;
inline const fs::path kShared = FACEWIRE_SHARED_DIR;
inline constexpr int kFrames = 60;

/*
 * How many times slower than a plain build the daemons may run: `make tsan`
 * sets FACEWIRE_TIMING_SLACK (TSan makes them 5-15x slower), and the few
 * allowances that depend on how quickly a daemon keeps up grow by it.
 * Nothing that is a rule (a bound, a count that must be exact) does.
 */
inline int timingSlack()
{
	const char *v = std::getenv("FACEWIRE_TIMING_SLACK");
	const int n = v ? std::atoi(v) : 1;
	return n >= 1 && n <= 100 ? n : 1;
}

/*
 * One scratch directory per test process (logs, clips made from the demo
 * image, stats files: ~130 MB for the whole suite). It goes at exit when
 * every test passed; a failure leaves it, and its logs, to be read.
 */
class ProcessScratch
{
public:
	ProcessScratch()
	{
		char tmpl[] = "/tmp/facewire-daemons-XXXXXX";
		if (mkdtemp(tmpl))
			path_ = tmpl;
	}
	~ProcessScratch()
	{
		if (path_.empty() || !::testing::UnitTest::GetInstance()->Passed())
			return;
		std::error_code ec;
		fs::remove_all(path_, ec);
	}
	const fs::path &path() const { return path_; }

private:
	fs::path path_;
};

inline fs::path scratch()
{
	static const ProcessScratch dir;
	if (dir.path().empty())
		throw std::runtime_error("cannot create a scratch directory under /tmp");
	return dir.path();
}

/* A child process with its stderr (and stdout) in files; killed if still running at destruction. */
class Process
{
public:
	Process(const std::string &tool, std::vector<std::string> args, const std::string &log,
		const std::string &out = "/dev/null")
	{
		args.insert(args.begin(), (kBin / tool).string());
		std::vector<char *> argv;
		for (auto &a : args)
			argv.push_back(a.data());
		argv.push_back(nullptr);
		posix_spawn_file_actions_t fa;
		posix_spawn_file_actions_init(&fa);
		posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
		posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
		if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ) != 0)
			pid_ = -1;
		posix_spawn_file_actions_destroy(&fa);
	}
	~Process()
	{
		if (pid_ > 0 && !exited_) {
			kill(pid_, SIGKILL);
			waitpid(pid_, nullptr, 0);
		}
	}
	/* The exit code, or -1 when it did not exit within the time (it is then killed). */
	int wait(std::chrono::seconds limit)
	{
		const auto end = std::chrono::steady_clock::now() + limit;
		while (std::chrono::steady_clock::now() < end) {
			int status = 0;
			if (waitpid(pid_, &status, WNOHANG) == pid_) {
				exited_ = true;
				return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
			}
			std::this_thread::sleep_for(std::chrono::milliseconds(20));
		}
		return -1;
	}
	void signal(int sig) { kill(pid_, sig); }

private:
	pid_t pid_ = -1;
	bool exited_ = false;
};

inline int freePort()
{
	static int next = 46000 + getpid() % 1000;
	return next++;
}

/* I420 frames of a YUV4MPEG2 file. */
struct Y4m {
	int width = 0, height = 0;
	std::vector<std::vector<uint8_t>> frames;
};

inline Y4m readY4m(const fs::path &p)
{
	Y4m y;
	std::ifstream in(p, std::ios::binary);
	std::string header;
	std::getline(in, header);
	std::sscanf(header.c_str(), "YUV4MPEG2 W%d H%d", &y.width, &y.height);
	const std::size_t size = static_cast<std::size_t>(y.width) * y.height * 3 / 2;
	std::string tag;
	while (std::getline(in, tag) && tag.rfind("FRAME", 0) == 0) {
		std::vector<uint8_t> f(size);
		if (!in.read(reinterpret_cast<char *>(f.data()), static_cast<std::streamsize>(size)))
			break;
		y.frames.push_back(std::move(f));
	}
	return y;
}

inline double psnr(const std::vector<uint8_t> &a, const std::vector<uint8_t> &b)
{
	double se = 0;
	for (std::size_t i = 0; i < a.size(); ++i)
		se += (a[i] - b[i]) * (a[i] - b[i]);
	const double mse = se / static_cast<double>(a.size());
	return mse == 0 ? 100.0 : 10 * std::log10(255.0 * 255.0 / mse);
}

inline double meanPsnr(const Y4m &a, const Y4m &b)
{
	double sum = 0;
	const std::size_t n = std::min(a.frames.size(), b.frames.size());
	for (std::size_t i = 0; i < n; ++i)
		sum += psnr(a.frames[i], b.frames[i]);
	return n ? sum / static_cast<double>(n) : 0;
}

/* The clip every run uses: a shared one, else the generated astronaut clip. */
inline fs::path clip()
{
	static const fs::path c = [] {
		const fs::path shared = kShared / "clips/talk_d3.mp4";
		if (fs::exists(shared))
			return shared;
		const fs::path demo = scratch() / "astronaut.mp4";
		const std::string cmd = (kBin / "facewire-make-demo").string() + " --frames " + std::to_string(kFrames) +
					" --out " + demo.string() + " >/dev/null 2>&1";
		return std::system(cmd.c_str()) == 0 ? demo : fs::path();
	}();
	return c;
}

/* A clip of 10 s or more: the shared one, or a generated one of 300 frames (the fallback above is 2 s). */
inline fs::path longClip()
{
	static const fs::path c = [] {
		const fs::path shared = kShared / "clips/talk_d3.mp4";
		if (fs::exists(shared))
			return shared;
		const fs::path demo = scratch() / "astronaut-long.mp4";
		const std::string cmd = (kBin / "facewire-make-demo").string() + " --frames 300 --out " + demo.string() +
					" >/dev/null 2>&1";
		return std::system(cmd.c_str()) == 0 ? demo : fs::path();
	}();
	return c;
}

inline json readJson(const fs::path &p)
{
	std::ifstream in(p);
	return in ? json::parse(in, nullptr, false) : json();
}

#define REQUIRE_CLIP() \
	if (clip().empty()) \
		GTEST_SKIP() << "no clip: neither ../shared nor facewire-make-demo"

} /* namespace facewire_test */
