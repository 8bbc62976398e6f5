/* SPDX-License-Identifier: MIT */
/* Replace a file's contents so that a reader sees the old text or the new, never half of one. */
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

#include <unistd.h>

namespace facewire::common {

/*
 * The daemons rewrite their stats file every interval while scripts and
 * monitors read it: written beside it under a temporary name, flushed, then
 * renamed over it (rename is atomic within a filesystem). False when any
 * step failed; the old file is then left as it was.
 */
inline bool writeFileAtomically(const std::string &path, std::string_view text)
{
	const std::string tmp = path + ".tmp." + std::to_string(::getpid());
	std::FILE *f = std::fopen(tmp.c_str(), "wb");
	if (!f)
		return false;
	const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
	const bool closed = std::fclose(f) == 0;
	if (!written || !closed || std::rename(tmp.c_str(), path.c_str()) != 0) {
		std::remove(tmp.c_str());
		return false;
	}
	return true;
}

} /* namespace facewire::common */
