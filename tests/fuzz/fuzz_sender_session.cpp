/* SPDX-License-Identifier: MIT */
/* libFuzzer target: what receivers (or anyone) send a sender: no crash, no amplification, the rate kept. */
#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <span>
#include <variant>

#include "facewire/protocol/amplification_budget.h"
#include "facewire/protocol/datagram.h"
#include "facewire/protocol/path_token.h"
#include "facewire/protocol/sender_session.h"

using namespace facewire::protocol;

namespace {

constexpr uint32_t kSessionId = 0x01020304;
constexpr double kKbps = 64;
constexpr std::size_t kBudget = static_cast<std::size_t>(kKbps * 1000 / 8);

SenderConfig config()
{
	SenderConfig c;
	c.sessionId = kSessionId;
	c.maxKbps = kKbps;
	c.maxPeers = 4;
	return c;
}

SessionParams params()
{
	SessionParams p;
	p.width = 64;
	p.height = 64;
	p.frameRateNum = 30;
	p.frameRateDen = 1;
	return p;
}

KeyframeRecord record(uint32_t frame)
{
	KeyframeRecord r;
	r.frame = frame;
	for (int i = 0; i < 70; i++) {
		r.coords.push_back(200 + 3 * i + static_cast<int32_t>(frame % 7));
		r.coords.push_back(150 + (i % 13) * 4);
	}
	return r;
}

struct Harness {
	SenderSession sender{ config() };
	/* What the sender sent, for the one-second rate check. */
	std::deque<std::pair<SessionTime, std::size_t>> window;
	std::size_t windowSum = 0;
	uint32_t sent = 0;	/* datagrams so far: the sequence numbers a real receiver can echo */
	std::map<PeerId, bool> proven;
	/* Bytes from and to each peer, for the 3x rule before it is proven. */
	std::map<PeerId, uint64_t> from, to;
	uint32_t nextFrame = 0;

	void take(const std::vector<Outgoing> &out, SessionTime now)
	{
		for (const Outgoing &o : out) {
			/* No amplification: an unproven peer gets at most 3x what it sent. */
			if (o.to) {
				to[*o.to] += o.bytes.size();
				if (!proven[*o.to] && to[*o.to] > AmplificationBudget::kFactor * from[*o.to])
					__builtin_trap();
				/* And nothing but a challenge before it proved itself. */
				if (!proven[*o.to] && o.type != MessageType::Heartbeat)
					__builtin_trap();
			}
			sent++;
			window.emplace_back(now, o.bytes.size() + kUdpIpv4HeaderSize);
			windowSum += o.bytes.size() + kUdpIpv4HeaderSize;
		}
		while (!window.empty() && window.front().first + std::chrono::seconds(1) <= now) {
			windowSum -= window.front().second;
			window.pop_front();
		}
		if (windowSum > kBudget)
			__builtin_trap();
		if (sender.stats().peers > 4)
			__builtin_trap();
	}

	void feed(PeerId peer, std::span<const uint8_t> bytes, SessionTime now)
	{
		/*
		 * The shadow of the handshake rule: a receiver HEARTBEAT of this
		 * session echoing what was sent and our token for its address.
		 */
		if (auto d = decodeDatagram(bytes); d && d->header.session == kSessionId) {
			from[peer] += bytes.size();
			if (auto *h = std::get_if<Heartbeat>(&d->message); h && h->role == PeerRole::Receiver) {
				const uint32_t behind = sent - h->echoSequence;
				if (sent != 0 && behind >= 1 && behind <= config().handshakeEchoWindow &&
				    h->response == pathToken(config().tokenKey, peer, kSessionId))
					proven[peer] = true;
			}
		}
		sender.onDatagram(peer, bytes, now);
		take(sender.poll(now), now);
	}
};

} /* namespace */

/*
 * The input is a stream of [u8 peer][u16 big-endian length][datagram]
 * pieces, 7 ms apart, to one running sender that pushes a keyframe every
 * fourth piece.
 */
extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	Harness h;
	std::vector<uint8_t> texture(3000);
	for (std::size_t i = 0; i < texture.size(); i++)
		texture[i] = static_cast<uint8_t>(i * 131 + 7);
	if (!h.sender.start(params(), texture, SessionTime{ 0 }))
		__builtin_trap();
	h.take(h.sender.poll(SessionTime{ 0 }), SessionTime{ 0 });

	const std::span<const uint8_t> input(data, size);
	std::size_t pos = 0;
	int piece = 0;
	while (size - pos >= 3) {
		const PeerId from = data[pos] % 6 + 1;
		const std::size_t len = (static_cast<std::size_t>(data[pos + 1]) << 8) | data[pos + 2];
		pos += 3;
		if (len > size - pos)
			break;
		const SessionTime now{ static_cast<int64_t>(++piece) * 7000 };
		if (piece % 4 == 0) {
			(void)h.sender.pushKeyframe(record(h.nextFrame), now);
			h.nextFrame += 3;
		}
		h.feed(from, input.subspan(pos, len), now);
		pos += len;
	}
	return 0;
}
