/* SPDX-License-Identifier: MIT */
/* Writes fuzz_receiver_core's seeds: a real sender's stream (64x64 JPEG) as input pieces; see tests/fuzz/CMakeLists.txt. */
#include <cstdio>
#include <string>
#include <vector>

#include "real_stream.h"

using namespace facewire_fuzz;
using proto::SessionTime;

namespace {

struct Piece {
	uint8_t source;
	std::vector<uint8_t> bytes;
	uint8_t step;
};

void write(const std::string &dir, const std::string &name, uint8_t flags, const std::vector<Piece> &pieces)
{
	std::vector<uint8_t> out{ flags };
	for (const Piece &p : pieces) {
		out.push_back(p.source);
		out.push_back(static_cast<uint8_t>(p.bytes.size() >> 8));
		out.push_back(static_cast<uint8_t>(p.bytes.size()));
		out.insert(out.end(), p.bytes.begin(), p.bytes.end());
		out.push_back(p.step);
	}
	const std::string path = dir + "/" + name;
	FILE *f = std::fopen(path.c_str(), "wb");
	if (!f || std::fwrite(out.data(), 1, out.size(), f) != out.size()) {
		std::fprintf(stderr, "cannot write %s\n", path.c_str());
		std::exit(1);
	}
	std::fclose(f);
}

/* The time step byte for `ms` (the harness: below 128 in ms, else in 100 ms units). */
uint8_t step(int64_t ms)
{
	return ms < 128 ? static_cast<uint8_t>(ms) : static_cast<uint8_t>(128 + std::min<int64_t>(ms / 100, 127));
}

/* The stream without a receiver talking back: SESSION, texture, keyframes, heartbeats, BYE. */
std::vector<Piece> record(uint8_t source, std::size_t limit = SIZE_MAX)
{
	RealStream stream(SessionTime{ 0 });
	std::vector<Piece> pieces;
	SessionTime now{ 0 }, last{ 0 };
	while (!stream.done() && pieces.size() < limit) {
		for (auto &o : stream.poll(now)) {
			if (!pieces.empty())
				pieces.back().step = step((now - last).count() / 1000);
			last = now;
			pieces.push_back({ source, std::move(o.bytes), 0 });
		}
		now = std::max(now + SessionTime{ 1000 }, std::min(stream.nextWakeup(), now + std::chrono::seconds(1)));
	}
	if (pieces.size() > limit)
		pieces.resize(limit);
	return pieces;
}

} /* namespace */

int main(int argc, char **argv)
{
	if (argc != 2) {
		std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
		return 1;
	}
	const std::string dir = argv[1];
	const std::vector<uint8_t> junk{ 0x46, 0x57, 0x01, 0x00, 0xde, 0xad, 0xbe, 0xef };

	/* The real stream runs in the harness; a stranger sends junk, then waits. */
	write(dir, "live_stream_and_junk", 0x01, { { 2, junk, 50 }, { 3, junk, 200 } });
	/* The recorded stream as input, from the real sender's address: the fuzzer mutates it. */
	write(dir, "recorded_stream", 0x00, record(0));
	write(dir, "recorded_stream_exit_after_bye", 0x02, record(0));
	write(dir, "recorded_stream_no_return_path_no_hold", 0x18, record(0));
	/* The live stream, and the same datagrams again from another address (a newcomer of the same session). */
	write(dir, "live_stream_and_copy_from_another_address", 0x01, record(3, 40));
	/* A newcomer that echoes the challenges it gets, then the live one falls silent: a takeover. */
	{
		std::vector<Piece> p = record(2, 12);
		for (int i = 0; i < 6; i++)
			p.push_back({ static_cast<uint8_t>(0x40 | 2), { 0x01, 0, 0, 0, 0, 0, 0, 0, 0x11, 0x22, 0x33, 0x44, 0 }, 200 });
		write(dir, "stream_newcomer_echoes_and_takes_over", 0x01, p);
	}
	/* Sealed datagrams without their key: SESSION requests within the 3x budget. */
	write(dir, "live_stream_and_unreadable", 0x05, { { 0x80 | 4, junk, 120 }, { 0x80 | 4, junk, 180 }, { 0x80 | 5, junk, 140 } });
	return 0;
}
