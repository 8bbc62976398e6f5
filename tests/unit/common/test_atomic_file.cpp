/* SPDX-License-Identifier: MIT */
/* writeFileAtomically: whole replacement, links replaced not followed, devices written in place. */
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "facewire/common/atomic_file.h"

namespace fs = std::filesystem;
using facewire::common::writeFileAtomically;

namespace {

std::string slurp(const fs::path &p)
{
	std::ifstream in(p, std::ios::binary);
	std::stringstream s;
	s << in.rdbuf();
	return s.str();
}

struct TempDir {
	TempDir()
	{
		char tmpl[] = "/tmp/facewire-atomic-XXXXXX";
		path = ::mkdtemp(tmpl);
	}
	~TempDir() { fs::remove_all(path); }
	fs::path path;
};

/* Nothing but the file itself is left in the directory. */
std::size_t entries(const fs::path &dir)
{
	return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

TEST(AtomicFile, WritesAndReplacesTheWholeFile)
{
	TempDir d;
	const fs::path f = d.path / "stats.json";
	ASSERT_TRUE(writeFileAtomically(f.string(), "a much longer first version\n"));
	EXPECT_EQ(slurp(f), "a much longer first version\n");
	ASSERT_TRUE(writeFileAtomically(f.string(), "short\n"));
	EXPECT_EQ(slurp(f), "short\n");
	EXPECT_EQ(fs::status(f).permissions() & fs::perms::all,
		  fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read | fs::perms::others_read);
	EXPECT_EQ(entries(d.path), 1u);
}

TEST(AtomicFile, ALinkAtThePathIsReplacedNotFollowed)
{
	TempDir d;
	const fs::path victim = d.path / "victim", link = d.path / "stats.json";
	{
		std::ofstream(victim) << "keep me";
	}
	fs::create_symlink(victim, link);
	ASSERT_TRUE(writeFileAtomically(link.string(), "stats\n"));
	EXPECT_EQ(slurp(victim), "keep me");
	EXPECT_FALSE(fs::is_symlink(link));
	EXPECT_EQ(slurp(link), "stats\n");
}

TEST(AtomicFile, ADeviceIsWrittenInPlace)
{
	EXPECT_TRUE(writeFileAtomically("/dev/null", "into the void\n"));
}

TEST(AtomicFile, AnUnwritableDirectoryIsFalseAndLeavesNothing)
{
	TempDir d;
	EXPECT_FALSE(writeFileAtomically((d.path / "no" / "such" / "dir.json").string(), "x"));
	EXPECT_EQ(entries(d.path), 0u);
}

} /* namespace */
