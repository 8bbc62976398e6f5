/* SPDX-License-Identifier: MIT */
/* numberedPath / createNextNumbered: name.N.ext, created exclusively. */
#include "numbered_file.h"

#include <cerrno>
#include <cstring>
#include <filesystem>

#include <fcntl.h>

#include <fmt/format.h>

namespace facewire::receiver::detail {

std::string numberedPath(const std::string &path, int n)
{
	/* std::filesystem's stem/extension: ".hidden" has no extension, "a.tar.y4m" has ".y4m". */
	const std::filesystem::path p(path);
	const std::string name = fmt::format("{}.{}{}", p.stem().string(), n, p.extension().string());
	return (p.parent_path() / name).string();
}

common::Result<CreatedFile, std::string> createNextNumbered(const std::string &path)
{
	for (int n = 1; n <= kMaxNumberedFiles; ++n) {
		std::string candidate = numberedPath(path, n);
		const int fd = ::open(candidate.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
		if (fd >= 0)
			return CreatedFile{ fd, std::move(candidate) };
		if (errno != EEXIST)
			return common::unexpected(fmt::format("{}: {}", candidate, std::strerror(errno)));
	}
	return common::unexpected(fmt::format("{}: {} numbered files exist already", path, kMaxNumberedFiles));
}

} /* namespace facewire::receiver::detail */
