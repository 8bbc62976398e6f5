/* SPDX-License-Identifier: MIT */
/* Replace a file's contents so that a reader sees the old text or the new, never half of one. */
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace facewire::common {

/*
 * The daemons rewrite their stats file every interval while scripts and
 * monitors read it. A regular file (or a new one) is written beside it
 * under a fresh name that no one can have placed a link at (mkstemp:
 * O_CREAT | O_EXCL, random), flushed, made 0644 and renamed over it
 * (atomic within a filesystem; a symbolic link at the path is replaced,
 * not followed). A path that exists and is not a regular file (a FIFO,
 * /dev/stdout) is written in place, as asked. False when any step failed;
 * the old file is then left as it was.
 */
inline bool writeFileAtomically(const std::string &path, std::string_view text)
{
	struct stat st{};
	if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
		std::FILE *f = std::fopen(path.c_str(), "wb");
		if (!f)
			return false;
		const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
		return std::fclose(f) == 0 && written;
	}
	std::string tmp = path + ".XXXXXX";
	const int fd = ::mkostemp(tmp.data(), O_CLOEXEC);
	if (fd < 0)
		return false;
	bool ok = ::fchmod(fd, 0644) == 0;
	for (std::size_t done = 0; ok && done < text.size();) {
		const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
		if (n < 0)
			ok = false;
		else
			done += static_cast<std::size_t>(n);
	}
	ok = ::close(fd) == 0 && ok;
	if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
		::unlink(tmp.c_str());
		return false;
	}
	return true;
}

} /* namespace facewire::common */
