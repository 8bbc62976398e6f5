/* SPDX-License-Identifier: MIT */
/* writeAll: the sinks' SIGPIPE-safe write loop. */
#include "fd_write.h"

#include <cerrno>
#include <csignal>
#include <ctime>

#include <pthread.h>
#include <unistd.h>

namespace facewire::receiver::detail {

bool writeAll(int fd, const void *data, std::size_t n)
{
	sigset_t pipeSet, oldSet, pending;
	sigemptyset(&pipeSet);
	sigaddset(&pipeSet, SIGPIPE);
	/* A SIGPIPE already pending for another reason is not ours to consume. */
	sigemptyset(&pending);
	sigpending(&pending);
	const bool wasPending = sigismember(&pending, SIGPIPE) == 1;
	pthread_sigmask(SIG_BLOCK, &pipeSet, &oldSet);

	const auto *p = static_cast<const unsigned char *>(data);
	bool ok = true;
	int err = 0;
	while (n > 0) {
		const ssize_t w = ::write(fd, p, n);
		if (w < 0) {
			if (errno == EINTR)
				continue;
			err = errno;
			ok = false;
			break;
		}
		p += w;
		n -= static_cast<std::size_t>(w);
	}

	if (err == EPIPE && !wasPending) {
		const timespec zero = {};
		sigtimedwait(&pipeSet, nullptr, &zero);
	}
	pthread_sigmask(SIG_SETMASK, &oldSet, nullptr);
	if (!ok)
		errno = err;
	return ok;
}

} /* namespace facewire::receiver::detail */
