/* SPDX-License-Identifier: MIT */
/* Secure mode cost: seal and open of one ~80-byte KEYFRAME datagram, of a full fragment, and of SESSIONs. */
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <vector>

#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_coding.h"
#include "facewire/protocol/secure_channel.h"

#include "../unit/protocol/synthetic_face.h"

using namespace facewire::protocol;

namespace {

/* The predictive KEYFRAME datagram of the synthetic face closest to 80 bytes. */
const std::vector<uint8_t> &keyframeDatagram()
{
	static const std::vector<uint8_t> best = [] {
		const auto seq = testing::syntheticSequence(64, 1.5, 3, 9);
		std::vector<uint8_t> pick;
		for (std::size_t i = 1; i < seq.size(); i++) {
			KeyframeMessage m{ 70, { codePredictive(seq[i], seq[i - 1]) } };
			auto d = encodeDatagram({ 0, 0x46570001, static_cast<uint32_t>(i) }, m);
			if (d && (pick.empty() || std::labs(long(d->size()) - 80) < std::labs(long(pick.size()) - 80)))
				pick = *d;
		}
		return pick;
	}();
	return best;
}

const std::vector<uint8_t> &fragmentDatagram()
{
	static const std::vector<uint8_t> d =
		*encodeDatagram({ 0, 0x46570001, 1 },
				TextureFragment{ 0, 4, std::vector<uint8_t>(kMaxSecureFragmentPayload, 0xa5) });
	return d;
}

const std::vector<uint8_t> &sessionDatagram()
{
	static const std::vector<uint8_t> d = [] {
		SessionParams p;
		p.width = 640;
		p.height = 480;
		p.frameRateNum = 30;
		p.textureSize = 20000;
		p.fragmentSize = kMaxSecureFragmentPayload;
		p.fragmentCount = 18;
		return *encodeDatagram({ 0, 0x46570001, 0 }, p);
	}();
	return d;
}

/* The same message under distinct sequence numbers: a sender never seals one twice. */
std::vector<std::vector<uint8_t>> numbered(const std::vector<uint8_t> &plain, std::size_t count)
{
	const Message m = decodeDatagram(plain)->message;
	std::vector<std::vector<uint8_t>> out;
	for (uint32_t seq = 1; seq <= count; seq++)
		out.push_back(*encodeDatagram({ 0, 0x46570001, seq }, m));
	return out;
}

void sealBench(benchmark::State &state, const std::vector<uint8_t> &plain)
{
	const auto plains = numbered(plain, 4096);
	auto tx = std::make_unique<SecureChannel>(Key::random(), SecureRole::Sender);
	/* The session's key is derived at its first datagram, not in the loop. */
	(void)tx->seal(sessionDatagram());
	std::size_t i = 0;
	for (auto _ : state) {
		if (i == plains.size()) {
			state.PauseTiming();
			tx = std::make_unique<SecureChannel>(Key::random(), SecureRole::Sender);
			(void)tx->seal(sessionDatagram());
			i = 0;
			state.ResumeTiming();
		}
		auto s = tx->seal(plains[i++]);
		if (!s)
			state.SkipWithError("seal failed");
		benchmark::DoNotOptimize(s);
	}
	state.counters["bytes"] = static_cast<double>(plain.size());
	state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * plain.size()));
}

void openBench(benchmark::State &state, const std::vector<uint8_t> &plain)
{
	Key k = Key::random();
	SecureChannel tx(Key(k.bytes()), SecureRole::Sender);
	SecureChannel rx(std::move(k), SecureRole::Receiver);
	(void)rx.open(*tx.seal(sessionDatagram()));
	const auto sealed = *tx.seal(numbered(plain, 1)[0]);
	for (auto _ : state) {
		auto o = rx.open(sealed);
		if (!o)
			state.SkipWithError("open failed");
		benchmark::DoNotOptimize(o);
	}
	state.counters["bytes"] = static_cast<double>(sealed.size());
	state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * sealed.size()));
}

void BM_SecureSealKeyframe(benchmark::State &state) { sealBench(state, keyframeDatagram()); }
void BM_SecureOpenKeyframe(benchmark::State &state) { openBench(state, keyframeDatagram()); }
void BM_SecureSealFragment(benchmark::State &state) { sealBench(state, fragmentDatagram()); }
void BM_SecureOpenFragment(benchmark::State &state) { openBench(state, fragmentDatagram()); }

/* A SESSION whose salt the receiver holds: as a repeat costs. */
void BM_SecureOpenSessionRepeat(benchmark::State &state)
{
	Key k = Key::random();
	SecureChannel tx(Key(k.bytes()), SecureRole::Sender);
	SecureChannel rx(std::move(k), SecureRole::Receiver);
	const auto sealed = *tx.seal(sessionDatagram());
	(void)rx.open(sealed);
	for (auto _ : state) {
		auto o = rx.open(sealed);
		if (!o)
			state.SkipWithError("open failed");
		benchmark::DoNotOptimize(o);
	}
}

/* A SESSION with a salt the receiver does not hold: the key is derived (BLAKE2b) and learned. */
void BM_SecureOpenSessionNewSalt(benchmark::State &state)
{
	Key k = Key::random();
	SecureChannel runA(Key(k.bytes()), SecureRole::Sender);
	SecureChannel runB(Key(k.bytes()), SecureRole::Sender);
	SecureChannel rx(std::move(k), SecureRole::Receiver);
	/* Two runs under one session id: each SESSION replaces the other's key. */
	const std::vector<uint8_t> sealed[2] = { *runA.seal(sessionDatagram()), *runB.seal(sessionDatagram()) };
	std::size_t i = 0;
	for (auto _ : state) {
		auto o = rx.open(sealed[i++ & 1]);
		if (!o)
			state.SkipWithError("open failed");
		benchmark::DoNotOptimize(o);
	}
}

/* open() plus the replay check, as a receiver runs it per datagram. */
void BM_SecureOpenKeyframeWithReplay(benchmark::State &state)
{
	Key k = Key::random();
	SecureChannel tx(Key(k.bytes()), SecureRole::Sender);
	SecureChannel rx(std::move(k), SecureRole::Receiver);
	(void)rx.open(*tx.seal(sessionDatagram()));
	/* Distinct sequence numbers, so every open passes the window. */
	std::vector<std::vector<uint8_t>> sealed;
	for (const auto &plain : numbered(keyframeDatagram(), 4096))
		sealed.push_back(*tx.seal(plain));
	auto replay = std::make_unique<ReplayTracker>();
	std::size_t i = 0;
	for (auto _ : state) {
		if (i == sealed.size()) {
			state.PauseTiming();
			replay = std::make_unique<ReplayTracker>();
			i = 0;
			state.ResumeTiming();
		}
		auto o = rx.open(sealed[i++], *replay);
		if (!o)
			state.SkipWithError("open failed");
		benchmark::DoNotOptimize(o);
	}
}

} /* namespace */

BENCHMARK(BM_SecureSealKeyframe);
BENCHMARK(BM_SecureOpenKeyframe);
BENCHMARK(BM_SecureSealFragment);
BENCHMARK(BM_SecureOpenFragment);
BENCHMARK(BM_SecureOpenKeyframeWithReplay);
BENCHMARK(BM_SecureOpenSessionRepeat);
BENCHMARK(BM_SecureOpenSessionNewSalt);
