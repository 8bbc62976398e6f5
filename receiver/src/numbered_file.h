/* SPDX-License-Identifier: MIT */
/* Private to the file sinks: the next free name.N.ext for a recording that changes size mid-run. */
#pragma once

#include <string>

#include "facewire/common/result.h"

namespace facewire::receiver::detail {

/* PATH with .N before its extension: out.y4m -> out.1.y4m, dir/rec -> dir/rec.1, a.b.mp4 -> a.b.1.mp4. */
std::string numberedPath(const std::string &path, int n);

/* A file this call created: nobody else's bytes are in it. */
struct CreatedFile {
	int fd = -1;
	std::string path;
};

/*
 * Creates numberedPath(path, N) for the first N >= 1 whose file does not
 * exist, with O_EXCL so that an existing file is never opened, let alone
 * truncated (a name taken between the check and the open just moves on to
 * N + 1). The caller owns the descriptor. Gives up after kMaxNumberedFiles
 * names, or at the first error other than EEXIST, with strerror in the text.
 */
common::Result<CreatedFile, std::string> createNextNumbered(const std::string &path);

/* A run that changes size this often is being attacked or is broken; more files would only fill the disk. */
inline constexpr int kMaxNumberedFiles = 10000;

} /* namespace facewire::receiver::detail */
