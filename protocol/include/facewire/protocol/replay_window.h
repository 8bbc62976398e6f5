/* SPDX-License-Identifier: MIT */
/* Replay protection by sequence number: one sliding window, and a bounded set of them. */
#pragma once

#include <cstddef>
#include <cstdint>
#include <list>
#include <unordered_map>

namespace facewire::protocol {

/*
 * The last kSize sequence numbers of one (endpoint, session) stream, as in
 * IPsec and DTLS (RFC 4303 3.4.3): anything newer than the highest seen is
 * accepted and slides the window; anything within the window is accepted
 * once; anything older than the window is refused. Sequence numbers are
 * compared modulo 2^32 (serial number arithmetic, RFC 1982) so a stream may
 * start anywhere and wrap.
 *
 * Only feed it sequence numbers of datagrams whose tag verified: a forged
 * datagram must not be able to slide the window.
 */
class ReplayWindow
{
public:
	static constexpr uint32_t kSize = 128;

	/* True once for each sequence number within or ahead of the window. */
	bool accept(uint32_t sequence);

	bool empty() const { return !started_; }
	uint32_t highest() const { return highest_; }

private:
	bool test(uint32_t back) const;
	void set(uint32_t back);
	void shift(uint32_t by);

	/* Bit i of the mask is sequence highest_ - i. */
	uint64_t mask_[kSize / 64] = {};
	uint32_t highest_ = 0;
	bool started_ = false;
};

/*
 * One window per (endpoint id, session id), at most maxStreams of them; the
 * least recently accepted stream is forgotten first. The endpoint id is the
 * authenticated one from the sealed datagram (0 for the stream sender), never
 * the source address, which an attacker chooses freely.
 */
class ReplayTracker
{
public:
	static constexpr std::size_t kDefaultMaxStreams = 64;

	explicit ReplayTracker(std::size_t maxStreams = kDefaultMaxStreams);

	bool accept(uint64_t endpoint, uint32_t session, uint32_t sequence);

	std::size_t size() const { return streams_.size(); }
	std::size_t evictions() const { return evictions_; }

private:
	struct StreamKey {
		uint64_t endpoint;
		uint32_t session;
		bool operator==(const StreamKey &) const = default;
	};
	struct StreamKeyHash {
		std::size_t operator()(const StreamKey &k) const
		{
			return std::hash<uint64_t>{}(k.endpoint * 0x9e3779b97f4a7c15ull ^ k.session);
		}
	};
	struct Stream {
		ReplayWindow window;
		std::list<StreamKey>::iterator lru;
	};

	std::size_t maxStreams_;
	std::size_t evictions_ = 0;
	/* Most recently used at the front. */
	std::list<StreamKey> lru_;
	std::unordered_map<StreamKey, Stream, StreamKeyHash> streams_;
};

} /* namespace facewire::protocol */
