/* SPDX-License-Identifier: MIT */
/* KEYFRAME encode/decode speed for a predictive record of 70 points. */
#include <benchmark/benchmark.h>

#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_coding.h"
#include "facewire/protocol/keyframe_decoder.h"
#include "facewire/protocol/keyframe_encoder.h"

#include "../unit/protocol/synthetic_face.h"

using namespace facewire::protocol;

namespace {

const std::vector<KeyframeRecord> &sequence()
{
	static const std::vector<KeyframeRecord> seq = testing::syntheticSequence(64, 1.0, 3, 9);
	return seq;
}

/* One keyframe in: prediction, Rice parameter choice, bit packing, CRC. */
void BM_KeyframeEncode(benchmark::State &state)
{
	const auto &seq = sequence();
	const DatagramHeader h{ 0, 1, 0 };
	std::size_t i = 1, bytes = 0;
	for (auto _ : state) {
		KeyframeMessage m{ 70, { codePredictive(seq[i], seq[i - 1]) } };
		auto d = encodeDatagram(h, m);
		bytes += d->size();
		benchmark::DoNotOptimize(d);
		i = i + 1 < seq.size() ? i + 1 : 1;
	}
	state.counters["bytes"] = benchmark::Counter(static_cast<double>(bytes) / state.iterations());
}
BENCHMARK(BM_KeyframeEncode);

/* The stateful sender path as the sender daemon calls it. */
void BM_KeyframeEncoderStateful(benchmark::State &state)
{
	const auto &seq = sequence();
	KeyframeEncoder enc({ 70, 0, 1 });
	const DatagramHeader h{ 0, 1, 0 };
	uint32_t frame = 0;
	std::size_t i = 0;
	KeyframeRecord r;
	for (auto _ : state) {
		r = seq[i];
		r.frame = frame++;
		auto d = encodeDatagram(h, *enc.encode(r));
		benchmark::DoNotOptimize(d);
		i = (i + 1) % seq.size();
	}
}
BENCHMARK(BM_KeyframeEncoderStateful);

/* One datagram in: header, CRC, bit stream, then resolving against the reference. */
void BM_KeyframeDecode(benchmark::State &state)
{
	const auto &seq = sequence();
	std::vector<std::vector<uint8_t>> datagrams;
	for (std::size_t i = 1; i < seq.size(); i++)
		datagrams.push_back(*encodeDatagram({ 0, 1, 0 }, KeyframeMessage{ 70, { codePredictive(seq[i], seq[i - 1]) } }));
	std::size_t i = 0;
	for (auto _ : state) {
		auto d = decodeDatagram(datagrams[i]);
		const auto &m = std::get<KeyframeMessage>(d->message);
		auto r = resolveKeyframe(m.records[0], &seq[i]);
		benchmark::DoNotOptimize(r);
		i = (i + 1) % datagrams.size();
	}
}
BENCHMARK(BM_KeyframeDecode);

} /* namespace */
