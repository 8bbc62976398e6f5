/* SPDX-License-Identifier: MIT */
/* Shared helpers of the sender tests: paths of shared data, temporary directories. */
#pragma once

#include <filesystem>
#include <random>
#include <string>

#include <unistd.h>

namespace facewire::sender::test {

inline std::filesystem::path sharedClip(const std::string &name)
{
	return std::filesystem::path(FACEWIRE_SHARED_DIR) / "clips" / name;
}

inline const char *kAstronautPath = "/usr/lib/python3/dist-packages/skimage/data/astronaut.png";
/* The face in the astronaut photo, measured by hand (x, y, w, h). */
inline constexpr int kAstronautFace[4] = { 179, 83, 88, 88 };

/* A fresh directory under the system temp dir, removed with the object. */
class TempDir
{
public:
	TempDir()
	{
		std::random_device rd;
		path_ = std::filesystem::temp_directory_path() /
			("facewire_sender_test_" + std::to_string(::getpid()) + "_" + std::to_string(rd()));
		std::filesystem::create_directories(path_);
	}
	~TempDir()
	{
		std::error_code ec;
		std::filesystem::remove_all(path_, ec);
	}
	TempDir(const TempDir &) = delete;
	TempDir &operator=(const TempDir &) = delete;

	const std::filesystem::path &path() const { return path_; }
	std::string file(const std::string &name) const { return (path_ / name).string(); }

private:
	std::filesystem::path path_;
};

} /* namespace facewire::sender::test */
