/* SPDX-License-Identifier: MIT */
/* Secure mode cost: seal and open of one ~80-byte KEYFRAME datagram, and of a full fragment. */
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

void sealBench(benchmark::State &state, const std::vector<uint8_t> &plain)
{
	const SecureChannel tx(Key::random(), SecureRole::Sender);
	for (auto _ : state) {
		auto s = tx.seal(plain);
		benchmark::DoNotOptimize(s);
	}
	state.counters["bytes"] = static_cast<double>(plain.size());
	state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * plain.size()));
}

void openBench(benchmark::State &state, const std::vector<uint8_t> &plain)
{
	Key k = Key::random();
	const SecureChannel tx(Key(k.bytes()), SecureRole::Sender);
	const SecureChannel rx(std::move(k), SecureRole::Receiver);
	const auto sealed = *tx.seal(plain);
	for (auto _ : state) {
		auto o = rx.open(sealed);
		benchmark::DoNotOptimize(o);
	}
	state.counters["bytes"] = static_cast<double>(sealed.size());
	state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * sealed.size()));
}

void BM_SecureSealKeyframe(benchmark::State &state) { sealBench(state, keyframeDatagram()); }
void BM_SecureOpenKeyframe(benchmark::State &state) { openBench(state, keyframeDatagram()); }
void BM_SecureSealFragment(benchmark::State &state) { sealBench(state, fragmentDatagram()); }
void BM_SecureOpenFragment(benchmark::State &state) { openBench(state, fragmentDatagram()); }

/* open() plus the replay check, as a receiver runs it per datagram. */
void BM_SecureOpenKeyframeWithReplay(benchmark::State &state)
{
	Key k = Key::random();
	const SecureChannel tx(Key(k.bytes()), SecureRole::Sender);
	const SecureChannel rx(std::move(k), SecureRole::Receiver);
	/* Distinct sequence numbers, so every open passes the window. */
	const Message m = decodeDatagram(keyframeDatagram())->message;
	std::vector<std::vector<uint8_t>> sealed;
	for (uint32_t seq = 0; seq < 4096; seq++)
		sealed.push_back(*tx.seal(*encodeDatagram({ 0, 0x46570001, seq }, m)));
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
