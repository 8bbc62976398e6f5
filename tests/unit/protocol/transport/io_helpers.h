/* SPDX-License-Identifier: MIT */
/* Helpers for the transport tests: run an io_context until a condition holds, bounded in time. */
#pragma once

#include <chrono>
#include <functional>
#include <vector>

#include <asio/io_context.hpp>

#include "facewire/protocol/transport/address.h"

namespace facewire::protocol::transport::test {

/* True if `done` became true before the deadline. */
inline bool runUntil(asio::io_context &io, const std::function<bool()> &done,
		     std::chrono::milliseconds limit = std::chrono::milliseconds(3000))
{
	const auto deadline = std::chrono::steady_clock::now() + limit;
	while (!done()) {
		if (std::chrono::steady_clock::now() >= deadline)
			return false;
		io.restart();
		io.run_one_for(std::chrono::milliseconds(10));
	}
	return true;
}

/* Runs for a fixed time, for "nothing more arrives" checks. */
inline void runFor(asio::io_context &io, std::chrono::milliseconds time)
{
	const auto deadline = std::chrono::steady_clock::now() + time;
	while (std::chrono::steady_clock::now() < deadline) {
		io.restart();
		io.run_one_for(std::chrono::milliseconds(5));
	}
}

inline Address literal(const char *text)
{
	auto address = parseAddress(text, Resolve::No);
	return address.value();
}

inline std::vector<uint8_t> bytesOf(std::initializer_list<int> values)
{
	std::vector<uint8_t> out;
	for (int v : values)
		out.push_back(static_cast<uint8_t>(v));
	return out;
}

} /* namespace facewire::protocol::transport::test */
