/* SPDX-License-Identifier: MIT */
/* Key loading: raw and hex files, malformed contents, what may be a key file, the environment. */
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <string>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "facewire/protocol/key_file.h"

using namespace facewire::protocol;

namespace {

const std::string kHex = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";

class KeyFile : public ::testing::Test
{
protected:
	void SetUp() override
	{
		dir_ = std::filesystem::temp_directory_path() /
		       ("facewire-keyfile-" + std::to_string(::getpid()) + "-" +
			::testing::UnitTest::GetInstance()->current_test_info()->name());
		std::filesystem::create_directories(dir_);
	}
	void TearDown() override { std::filesystem::remove_all(dir_); }

	std::string write(const std::string &contents, mode_t mode = 0600)
	{
		const std::string path = (dir_ / "key").string();
		std::ofstream(path, std::ios::binary | std::ios::trunc) << contents;
		EXPECT_EQ(::chmod(path.c_str(), mode), 0);
		return path;
	}

	static void expectTestKey(const Result<Key, std::string> &k)
	{
		ASSERT_TRUE(k.ok()) << k.error();
		for (std::size_t i = 0; i < kKeySize; i++)
			EXPECT_EQ(k->bytes()[i], i);
	}

	std::filesystem::path dir_;
};

TEST_F(KeyFile, Raw32Bytes)
{
	std::string raw;
	for (int i = 0; i < 32; i++)
		raw.push_back(static_cast<char>(i));
	expectTestKey(loadKeyFile(write(raw)));
}

TEST_F(KeyFile, HexWithOrWithoutNewline)
{
	expectTestKey(loadKeyFile(write(kHex)));
	expectTestKey(loadKeyFile(write(kHex + "\n")));
	expectTestKey(loadKeyFile(write(kHex + "\r\n", 0400)));
	std::string upper = kHex;
	for (char &c : upper)
		c = static_cast<char>(std::toupper(c));
	expectTestKey(loadKeyFile(write(upper + "\n")));
}

TEST_F(KeyFile, BadLength)
{
	for (const std::string &s : { kHex.substr(0, 62), kHex + "00", std::string(31, 'x'), std::string(),
				      kHex + "\n\n" }) {
		auto k = loadKeyFile(write(s));
		ASSERT_FALSE(k.ok()) << s;
		EXPECT_NE(k.error().find("64 hex digits"), std::string::npos) << k.error();
	}
	auto big = loadKeyFile(write(std::string(4096, 'a')));
	ASSERT_FALSE(big.ok());
	EXPECT_NE(big.error().find("too long"), std::string::npos) << big.error();
}

TEST_F(KeyFile, BadHex)
{
	std::string bad = kHex;
	bad[10] = 'g';
	auto k = loadKeyFile(write(bad));
	ASSERT_FALSE(k.ok());
	EXPECT_NE(k.error().find("offset 10"), std::string::npos) << k.error();
	/* The message never echoes the key material. */
	EXPECT_EQ(k.error().find(kHex.substr(0, 10)), std::string::npos) << k.error();
}

TEST_F(KeyFile, PermissionsTooOpen)
{
	for (mode_t mode : { 0644, 0640, 0604, 0660, 0606 }) {
		const std::string path = write(kHex, mode);
		auto k = loadKeyFile(path);
		ASSERT_FALSE(k.ok()) << std::oct << mode;
		EXPECT_NE(k.error().find("too open"), std::string::npos) << k.error();
		EXPECT_NE(k.error().find("chmod 600"), std::string::npos) << k.error();
		EXPECT_NE(k.error().find(path), std::string::npos) << k.error();
	}
}

TEST_F(KeyFile, MissingOrNotARegularFile)
{
	auto missing = loadKeyFile((dir_ / "absent").string());
	ASSERT_FALSE(missing.ok());
	EXPECT_NE(missing.error().find("cannot open"), std::string::npos) << missing.error();
	const std::filesystem::path sub = dir_ / "sub";
	std::filesystem::create_directory(sub);
	::chmod(sub.c_str(), 0700);
	auto dir = loadKeyFile(sub.string());
	ASSERT_FALSE(dir.ok());
	EXPECT_NE(dir.error().find("regular file"), std::string::npos) << dir.error();
}

TEST_F(KeyFile, FifoIsRefusedAtOnce)
{
	const std::string path = (dir_ / "fifo").string();
	ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0) << std::strerror(errno);
	auto pending = std::async(std::launch::async, [&] { return loadKeyFile(path); });
	if (pending.wait_for(std::chrono::seconds(5)) != std::future_status::ready) {
		/* Blocked waiting for a writer: give it one so the test ends, and fail. */
		const int fd = ::open(path.c_str(), O_WRONLY | O_NONBLOCK);
		pending.wait();
		if (fd >= 0)
			::close(fd);
		FAIL() << "loadKeyFile blocked on a FIFO";
	}
	auto k = pending.get();
	ASSERT_FALSE(k.ok());
	EXPECT_NE(k.error().find("regular file"), std::string::npos) << k.error();
}

TEST_F(KeyFile, SymbolicLinkIsRefused)
{
	const std::string target = write(kHex);
	const std::string link = (dir_ / "link").string();
	ASSERT_EQ(::symlink(target.c_str(), link.c_str()), 0) << std::strerror(errno);
	expectTestKey(loadKeyFile(target));
	auto k = loadKeyFile(link);
	ASSERT_FALSE(k.ok());
	EXPECT_NE(k.error().find("symbolic link"), std::string::npos) << k.error();
}

TEST_F(KeyFile, FileOfAnotherOwnerIsRefused)
{
	std::string path;
	uid_t owner;
	if (::geteuid() == 0) {
		/* As root: give a good key file to "nobody". */
		path = write(kHex);
		owner = 65534;
		ASSERT_EQ(::chown(path.c_str(), owner, static_cast<gid_t>(-1)), 0) << std::strerror(errno);
	} else {
		/* Not root: a file we can open but root owns. */
		path = "/etc/passwd";
		owner = 0;
	}
	auto k = loadKeyFile(path);
	ASSERT_FALSE(k.ok());
	EXPECT_NE(k.error().find("owned by uid " + std::to_string(owner)), std::string::npos) << k.error();
	EXPECT_NE(k.error().find("chown"), std::string::npos) << k.error();
}

TEST(KeyEnv, HexFromTheEnvironment)
{
	const char *name = "FACEWIRE_TEST_KEY_ENV";
	::unsetenv(name);
	auto unset = loadKeyFromEnv(name);
	ASSERT_FALSE(unset.ok());
	EXPECT_NE(unset.error().find("not set"), std::string::npos) << unset.error();

	::setenv(name, kHex.c_str(), 1);
	auto k = loadKeyFromEnv(name);
	ASSERT_TRUE(k.ok()) << k.error();
	EXPECT_EQ(k->bytes()[31], 31);

	/* 32 characters are not taken as a raw key from the environment. */
	::setenv(name, std::string(32, 'k').c_str(), 1);
	EXPECT_FALSE(loadKeyFromEnv(name).ok());
	::setenv(name, (kHex.substr(1) + "z").c_str(), 1);
	EXPECT_FALSE(loadKeyFromEnv(name).ok());
	::setenv(name, "", 1);
	EXPECT_FALSE(loadKeyFromEnv(name).ok());
	::unsetenv(name);
}

/* What a child process (ffmpeg, a shell) sees of the variable. */
std::string childSees(const char *name)
{
	const std::string command = std::string("sh -c 'echo ${") + name + "-unset}'";
	FILE *p = ::popen(command.c_str(), "r");
	if (p == nullptr)
		return "popen failed";
	char line[256] = {};
	const bool got = std::fgets(line, sizeof(line), p) != nullptr;
	::pclose(p);
	std::string s = got ? line : "";
	if (!s.empty() && s.back() == '\n')
		s.pop_back();
	return s;
}

TEST(KeyEnv, ReadingRemovesAndWipesTheVariable)
{
	/* putenv, so the test owns the memory the environment points at. */
	static char entry[] = "FACEWIRE_TEST_KEY_WIPE=000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";
	const char *name = "FACEWIRE_TEST_KEY_WIPE";
	char *value = entry + std::strlen(name) + 1;
	ASSERT_EQ(::putenv(entry), 0);
	ASSERT_EQ(childSees(name), kHex);

	auto k = loadKeyFromEnv(name);
	ASSERT_TRUE(k.ok()) << k.error();
	EXPECT_EQ(k->bytes()[31], 31);
	EXPECT_EQ(std::getenv(name), nullptr);
	EXPECT_EQ(childSees(name), "unset");
	for (std::size_t i = 0; i < kHex.size(); i++)
		ASSERT_EQ(value[i], '\0') << "offset " << i;

	/* A malformed value is removed as well. */
	::setenv(name, "not a key", 1);
	EXPECT_FALSE(loadKeyFromEnv(name).ok());
	EXPECT_EQ(childSees(name), "unset");
}

} /* namespace */
