/* SPDX-License-Identifier: MIT */
/* libFuzzer target: the receiver daemon's handlers (ReceiverCore) on datagrams from several addresses, over time. */
#include <algorithm>
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include <opencv2/core.hpp>
#include <sanitizer/allocator_interface.h>

#include "facewire/common/log.h"
#include "facewire/protocol/amplification_budget.h"
#include "facewire/protocol/datagram.h"
#include "facewire/receiver/frame_sink.h"
#include "facewire/receiver/receiver_core.h"

#include "real_stream.h"

namespace {

namespace proto = facewire::protocol;
namespace rx = facewire::receiver;
using proto::PeerId;
using proto::SessionTime;

/*
 * Input: [u8 flags] then pieces [u8 source][u16 big-endian length][datagram][u8 time step].
 * flags: bit 0 a real sender streams from address 1 alongside (SESSION, a 64x64 JPEG
 * texture, keyframes, BYE), bit 1 exitAfterBye, bit 2 requireFresh, bit 3 no return
 * path, bit 4 no reorder hold. source: address 1 + source % 7 (1 is the real sender's:
 * a piece from it is a spoofed datagram); bit 7 hands the bytes to onUnreadable (a
 * sealed datagram without its key) instead; bit 6 replaces them by a sender HEARTBEAT
 * echoing the last challenge the receiver sent that address, so fuzzed addresses can
 * prove themselves and take over. time step: step ms below 128, else (step - 128) x 100 ms.
 */
constexpr PeerId kRealSender = 1;
constexpr unsigned kAddresses = 7;
/* Fuzzer's choice, not the daemon's default (4K): the per-pixel costs scale linearly, a small frame keeps runs fast. */
constexpr uint64_t kMaxPixels = 320 * 240;
constexpr int64_t kWallAtZero = 1'700'000'000'000'000;
const rx::CoreClock::time_point kEpoch = rx::CoreClock::time_point{} + std::chrono::hours(1);
/* Woken at one instant this many times in a row without time passing: the daemon would spin. */
constexpr int kMaxWakeupsAtOneInstant = 1000;
/*
 * Heap the receiver may hold at once at this config, far above what its caps add up to
 * (a 320x240 frame and maps, the 64 held datagrams, a texture within maxTextureSize, the
 * keyframes of the frame window): more means something grows without a bound.
 */
constexpr std::size_t kHeapCap = std::size_t{ 64 } << 20;
/* What one piece may take the clock through: a bound on the run, not a property. */
constexpr int kMaxWakeupsPerPiece = 4000;

/* Counts frames, checks each against what open() said; writes nothing anywhere. */
class CountingSink : public rx::FrameSink
{
public:
	std::string open(cv::Size size, double fps) override
	{
		if (size.width <= 0 || size.height <= 0 || uint64_t(size.width) * uint64_t(size.height) > kMaxPixels)
			__builtin_trap();
		if (!(fps >= 1 && fps <= 240))
			__builtin_trap();
		size_ = size;
		opened_ = true;
		return {};
	}
	bool write(const cv::Mat &bgr, int64_t frame) override
	{
		if (!opened_ || closed_ || bgr.size() != size_ || bgr.type() != CV_8UC3)
			__builtin_trap();
		if (frame <= last_)
			__builtin_trap();
		last_ = frame;
		frames++;
		return true;
	}
	void close() override { closed_ = true; }
	std::string describe() const override { return "fuzz:count"; }
	void updateStats(const std::string &json) override
	{
		if (json.empty() || json.front() != '{')
			__builtin_trap();
	}

	uint64_t frames = 0;

private:
	cv::Size size_;
	bool opened_ = false, closed_ = false;
	int64_t last_ = -1;
};

rx::ReceiverCoreConfig coreConfig(uint8_t flags)
{
	rx::ReceiverCoreConfig c;
	c.session.challengeKey.fill(0x5a);
	c.session.maxPixels = kMaxPixels;
	c.session.wallClockAtZero = kWallAtZero;
	c.session.requireFresh = flags & 4;
	c.session.returnPath = !(flags & 8);
	if (flags & 16)
		c.session.reorderHold = SessionTime{ 0 };
	c.exitAfterBye = flags & 2;
	c.wallMicrosAtStart = kWallAtZero;
	return c;
}

struct Harness {
	explicit Harness(uint8_t flags) : config(coreConfig(flags))
	{
		auto s = std::make_unique<CountingSink>();
		sink = s.get();
		std::vector<std::unique_ptr<rx::FrameSink>> sinks;
		sinks.push_back(std::move(s));
		core = std::make_unique<rx::ReceiverCore>(config, std::move(sinks), kEpoch);
		if (flags & 1)
			stream.emplace(SessionTime{ 0 });
		heapAtStart = __sanitizer_get_current_allocated_bytes();
	}

	rx::ReceiverCoreConfig config;
	CountingSink *sink = nullptr;	/* owned by core */
	std::unique_ptr<rx::ReceiverCore> core;
	std::optional<facewire_fuzz::RealStream> stream;
	SessionTime now{ 0 };
	std::size_t heapAtStart = 0;
	/* Wake-ups in a row at one instant, the core's and the real sender's apart. */
	int coreSpins = 0, streamSpins = 0;

	/* The shadow of the 3x rule: bytes from and to each address, and whether the receiver counts it proven. */
	std::map<PeerId, uint64_t> received, sent;
	std::map<PeerId, bool> validated;
	/* The last challenge the receiver sent each address: (session, challenge, the sequence it echoed). */
	struct Challenge {
		uint32_t session = 0;
		uint64_t challenge = 0;
		uint32_t echo = 0;
	};
	std::map<PeerId, Challenge> challenges;

	rx::CoreClock::time_point at() const { return kEpoch + now; }

	/* After every call: what it sent, to whom, how much, how many frames; the caps. */
	void take(rx::CoreStep step, std::optional<PeerId> from, uint64_t validationsBefore, bool senderValidatedBefore,
		  uint64_t framesBefore, bool wasFinished)
	{
		const proto::ReceiverSession &session = core->session();
		/*
		 * Who is proven now: the live sender when its budget says so; any
		 * other validation of this call was the datagram's own address (only
		 * a HEARTBEAT from an address validates that address).
		 */
		uint64_t newValidations = session.stats().validations - validationsBefore;
		if (session.senderValidated() && session.senderPeer()) {
			if (!senderValidatedBefore && newValidations > 0)
				newValidations--;
			validated[*session.senderPeer()] = true;
		}
		if (newValidations > 0 && from)
			validated[*from] = true;

		std::size_t toOthers = 0;
		for (const proto::Outgoing &o : step.send) {
			/* A receiver has no stream destination: every datagram names its address. */
			if (!o.to || *o.to < 1 || *o.to > kAddresses)
				__builtin_trap();
			const PeerId to = *o.to;
			sent[to] += o.bytes.size();
			if (!validated[to] && sent[to] > proto::AmplificationBudget::kFactor * received[to])
				__builtin_trap();
			if (!session.senderPeer() || to != *session.senderPeer())
				toOthers++;
			if (auto d = proto::decodeDatagram(o.bytes)) {
				if (auto *h = std::get_if<proto::Heartbeat>(&d->message); h && h->challenge != 0)
					challenges[to] = { d->header.session, h->challenge, h->echoSequence };
			} else {
				__builtin_trap();	/* the receiver sends only what it can decode */
			}
			if (to == kRealSender && stream)
				stream->onDatagram(o.bytes, now);
		}
		/* Per call: a challenge and a SESSION request per newcomer watched, a handful for the sender. */
		const std::size_t cap = config.session.maxCandidates;
		if (toOthers > 2 * cap || step.send.size() > 2 * cap + 4)
			__builtin_trap();
		if (session.heldDatagrams() > config.session.reorderCapacity)
			__builtin_trap();
		if (__sanitizer_get_current_allocated_bytes() > heapAtStart + kHeapCap)
			__builtin_trap();

		const uint64_t frames = sink->frames - framesBefore;
		if (sink->frames != core->framesRendered())
			__builtin_trap();
		/* A BYE with exitAfterBye drains tick by tick, within the same cap. */
		if (frames > config.maxFramesPerTick)
			__builtin_trap();
		if (wasFinished && (frames || !step.send.empty()))
			__builtin_trap();
		finished = finished || step.finished;
	}

	bool finished = false;

	template <typename F> void call(std::optional<PeerId> from, F &&f)
	{
		const uint64_t validations = core->session().stats().validations;
		const bool senderValidated = core->session().senderValidated();
		const uint64_t frames = sink->frames;
		const bool wasFinished = finished;
		take(f(), from, validations, senderValidated, frames, wasFinished);
	}

	void datagram(PeerId from, std::span<const uint8_t> bytes)
	{
		received[from] += bytes.size();
		call(from, [&] { return core->onDatagram(from, bytes, at()); });
	}

	void unreadable(PeerId from, std::span<const uint8_t> bytes)
	{
		uint32_t session = 0;
		for (std::size_t i = 0; i < 4 && i < bytes.size(); i++)
			session = session << 8 | bytes[i];
		received[from] += bytes.size();
		call(from, [&] { return core->onUnreadable(from, session, bytes.size(), at()); });
	}

	/*
	 * A sender HEARTBEAT from `from` echoing the receiver's last challenge to it. The piece's
	 * bytes choose its own challenge (the first 12), whether it carries a clock report of now
	 * (bit 0 of the first) and how far past the echoed sequence its own goes (the 13th).
	 */
	void echo(PeerId from, std::span<const uint8_t> bytes)
	{
		auto c = challenges.find(from);
		if (c == challenges.end())
			return;
		proto::Heartbeat h;
		h.role = proto::PeerRole::Sender;
		h.response = c->second.challenge;
		uint64_t v = 0;
		for (std::size_t i = 0; i < bytes.size() && i < 12; i++)
			v = v << 8 | bytes[i];
		h.challenge = v | 1;
		if (!bytes.empty() && bytes[0] & 1) {
			h.clockFrame = c->second.echo;
			h.clockTime = static_cast<uint64_t>(kWallAtZero + std::chrono::duration_cast<std::chrono::microseconds>(now).count());
		}
		const uint32_t sequence = c->second.echo + 1 + (bytes.size() > 12 ? bytes[12] : 0);
		auto d = proto::encodeDatagram({ 0, c->second.session, sequence }, proto::Message{ h });
		if (!d)
			__builtin_trap();
		datagram(from, *d);
	}

	/* The real sender's datagrams due now, to the receiver. */
	void runStream()
	{
		if (!stream)
			return;
		for (const proto::Outgoing &o : stream->poll(now))
			datagram(kRealSender, o.bytes);
	}

	void tick() { call(std::nullopt, [&] { return core->tick(at()); }); }

	/* The clock through `until`: the core's and the real sender's wake-ups on the way. */
	void advance(SessionTime until)
	{
		/* Finished (exitAfterBye): the daemon stops, nothing wakes the core again. */
		for (int i = 0; i < kMaxWakeupsPerPiece && !finished; i++) {
			const auto wake = core->nextWakeup(at());
			/* "at most 100 ms ahead", never in the past. */
			if (wake < at() || wake > at() + std::chrono::milliseconds(100))
				__builtin_trap();
			const SessionTime coreNext = std::chrono::ceil<SessionTime>(wake - kEpoch);
			const SessionTime streamNext = stream ? std::max(stream->nextWakeup(), now) : proto::kNever;
			const SessionTime next = std::min(coreNext, streamNext);
			if (next > until)
				break;
			/* Each asked to be woken now again and again, and nothing moved: it would spin. */
			coreSpins = coreNext == now ? coreSpins + 1 : 0;
			streamSpins = streamNext == now ? streamSpins + 1 : 0;
			if (coreSpins > kMaxWakeupsAtOneInstant || streamSpins > kMaxWakeupsAtOneInstant)
				__builtin_trap();
			now = next;
			runStream();
			tick();
		}
		now = std::max(now, until);
		if (finished)
			return;
		runStream();
		tick();
	}
};

} /* namespace */

extern "C" int LLVMFuzzerInitialize(int *, char ***)
{
	facewire::common::setLogLevel("off");
	/* OpenCV's own threads would only make runs slower and less repeatable. */
	cv::setNumThreads(0);
	(void)facewire_fuzz::smallJpeg();
	return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	if (size < 1)
		return 0;
	Harness h(data[0]);
	h.advance(SessionTime{ 0 });
	std::size_t pos = 1;
	while (size - pos >= 3 && !h.finished) {
		const uint8_t source = data[pos];
		const std::size_t len = (static_cast<std::size_t>(data[pos + 1]) << 8) | data[pos + 2];
		pos += 3;
		if (len > size - pos)
			break;
		const std::span<const uint8_t> bytes(data + pos, len);
		pos += len;
		const PeerId from = 1 + source % kAddresses;
		if (source & 0x80)
			h.unreadable(from, bytes);
		else if (source & 0x40)
			h.echo(from, bytes);
		else
			h.datagram(from, bytes);
		const uint8_t step = pos < size ? data[pos++] : 0;
		const auto ms = step < 128 ? std::chrono::milliseconds(step) : std::chrono::milliseconds((step - 128) * 100);
		h.advance(h.now + ms);
	}
	/* The real stream to its end, then what a daemon does at exit. */
	if (h.stream)
		h.advance(h.now + std::chrono::seconds(2));
	h.core->publishStats();
	(void)h.core->statsJson().dump();
	h.core->close();
	return 0;
}
