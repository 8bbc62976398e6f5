/* SPDX-License-Identifier: MIT */
/* Private to the sinks: whole-buffer writes to a pipe or file that survive SIGPIPE. */
#pragma once

#include <cstddef>

namespace facewire::receiver::detail {

/*
 * Writes all n bytes to fd, retrying on EINTR and short writes. A closed
 * pipe returns false with errno EPIPE instead of killing the process: SIGPIPE
 * is blocked in the calling thread for the call and a pending one is consumed,
 * so the process-wide disposition is left as the program set it.
 */
bool writeAll(int fd, const void *data, std::size_t n);

} /* namespace facewire::receiver::detail */
