/* SPDX-License-Identifier: MIT */
/* The relay's decisions (rates, determinism, reorder, corruption) and one real relay run at 10% loss. */
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <map>

#include "facewire/protocol/transport/impair_relay.h"
#include "facewire/protocol/transport/impairment.h"
#include "facewire/protocol/transport/link.h"
#include "io_helpers.h"

using namespace facewire::protocol::transport;
using namespace facewire::protocol::transport::test;
using namespace std::chrono_literals;

namespace {

constexpr int kCount = 10000;

/* Four standard deviations of a binomial count: fails by chance about once in 15000 runs per check. */
double tolerance(double p)
{
	return 4.0 * std::sqrt(kCount * p * (1.0 - p)) + 1.0;
}

TEST(Impairment, RatesOver10000Datagrams)
{
	ImpairmentConfig config;
	config.loss = 0.10;
	config.duplicate = 0.02;
	config.reorder = 0.05;
	config.corrupt = 0.01;
	config.seed = 7;
	const Impairment impairment(config);

	for (ImpairDirection direction : { ImpairDirection::Forward, ImpairDirection::Backward }) {
		int dropped = 0, duplicated = 0, reordered = 0, corrupted = 0;
		for (int i = 0; i < kCount; ++i) {
			const ImpairDecision d = impairment.decide(direction, i);
			dropped += d.dropped;
			duplicated += d.duplicated;
			reordered += d.reordered;
			corrupted += d.corrupted;
		}
		const int kept = kCount - dropped;
		EXPECT_NEAR(dropped, kCount * 0.10, tolerance(0.10));
		/* The others are drawn for kept datagrams only. */
		EXPECT_NEAR(duplicated, kept * 0.02, tolerance(0.02));
		EXPECT_NEAR(reordered, kept * 0.05, tolerance(0.05));
		EXPECT_NEAR(corrupted, kept * 0.01, tolerance(0.01));
	}
}

TEST(Impairment, ZeroAndOneAreExact)
{
	ImpairmentConfig never;
	ImpairmentConfig always;
	always.loss = 1.0;
	for (int i = 0; i < 2000; ++i) {
		const ImpairDecision n = Impairment(never).decide(ImpairDirection::Forward, i);
		EXPECT_FALSE(n.dropped || n.duplicated || n.reordered || n.corrupted);
		EXPECT_EQ(n.delay, 0us);
		EXPECT_TRUE(Impairment(always).decide(ImpairDirection::Forward, i).dropped);
	}
}

TEST(Impairment, DeterministicBySeedAndIndex)
{
	ImpairmentConfig config;
	config.loss = 0.3;
	config.duplicate = 0.1;
	config.reorder = 0.1;
	config.corrupt = 0.1;
	config.jitter = 5000us;
	config.seed = 42;
	ImpairmentConfig other = config;
	other.seed = 43;

	const Impairment a(config), b(config), c(other);
	int differences = 0;
	int directionDifferences = 0;
	/* Asked in a different order: the answer depends on the index, not on history. */
	for (int i = kCount - 1; i >= 0; --i) {
		const ImpairDecision x = a.decide(ImpairDirection::Forward, i);
		const ImpairDecision y = b.decide(ImpairDirection::Forward, i);
		EXPECT_EQ(x.dropped, y.dropped);
		EXPECT_EQ(x.reordered, y.reordered);
		EXPECT_EQ(x.duplicated, y.duplicated);
		EXPECT_EQ(x.corrupted, y.corrupted);
		EXPECT_EQ(x.delay, y.delay);
		EXPECT_EQ(x.corruptBits, y.corruptBits);
		differences += x.dropped != c.decide(ImpairDirection::Forward, i).dropped;
		directionDifferences += x.dropped != a.decide(ImpairDirection::Backward, i).dropped;
	}
	/* Independent draws at p = 0.3 disagree 42% of the time. */
	EXPECT_GT(differences, kCount / 4);
	EXPECT_GT(directionDifferences, kCount / 4);
}

TEST(Impairment, JitterStaysInItsRange)
{
	ImpairmentConfig config;
	config.delay = 20000us;
	config.jitter = 10000us;
	const Impairment impairment(config);
	int64_t lo = INT64_MAX, hi = 0;
	for (int i = 0; i < kCount; ++i) {
		const int64_t d = impairment.decide(ImpairDirection::Forward, i).delay.count();
		lo = std::min(lo, d);
		hi = std::max(hi, d);
	}
	EXPECT_GE(lo, 10000);
	EXPECT_LE(hi, 30000);
	/* And it spreads over the range. */
	EXPECT_LT(lo, 10500);
	EXPECT_GT(hi, 29500);
}

/* Simulates the relay's due-time queue: arrivals 1 ms apart, delivered in (due, order) order. */
TEST(Impairment, ReorderNeverLosesADatagram)
{
	ImpairmentConfig config;
	config.reorder = 0.05;
	config.duplicate = 0.02;
	config.reorderHold = 5000us;
	config.seed = 3;
	const Impairment impairment(config);

	struct Out {
		int64_t due;
		uint64_t order;
		int index;
	};
	std::vector<Out> out;
	uint64_t order = 0;
	int duplicates = 0;
	for (int i = 0; i < kCount; ++i) {
		const ImpairDecision d = impairment.decide(ImpairDirection::Forward, i);
		ASSERT_FALSE(d.dropped);
		const int64_t arrival = int64_t(i) * 1000;
		if (d.duplicated) {
			out.push_back({ arrival + d.duplicateDelay.count(), order++, i });
			duplicates++;
		}
		out.push_back({ arrival + d.delay.count(), order++, i });
	}
	std::sort(out.begin(), out.end(),
		  [](const Out &a, const Out &b) { return a.due != b.due ? a.due < b.due : a.order < b.order; });

	std::map<int, int> seen;
	int inversions = 0;
	int highest = -1;
	for (const Out &o : out) {
		seen[o.index]++;
		if (o.index < highest)
			inversions++;
		highest = std::max(highest, o.index);
	}
	ASSERT_EQ(seen.size(), std::size_t(kCount));
	EXPECT_EQ(int(out.size()), kCount + duplicates);
	/* Every reordered datagram is overtaken by the ~5 behind it. */
	EXPECT_GT(inversions, kCount * 0.05 * 0.5);
}

TEST(Impairment, CorruptionFlipsBitsKeepsLength)
{
	ImpairmentConfig config;
	config.corrupt = 1.0;
	config.seed = 11;
	const Impairment impairment(config);
	for (int i = 0; i < 2000; ++i) {
		const std::size_t size = 1 + i % 300;
		std::vector<uint8_t> original(size);
		for (std::size_t k = 0; k < size; ++k)
			original[k] = static_cast<uint8_t>(k * 31 + i);
		std::vector<uint8_t> bytes = original;
		const ImpairDecision d = impairment.decide(ImpairDirection::Forward, i);
		ASSERT_TRUE(d.corrupted);
		Impairment::corrupt(d, bytes);
		ASSERT_EQ(bytes.size(), size);
		int flipped = 0;
		for (std::size_t k = 0; k < size; ++k)
			flipped += std::popcount(static_cast<unsigned>(original[k] ^ bytes[k]));
		EXPECT_GE(flipped, 1);
		EXPECT_LE(flipped, Impairment::kMaxFlippedBits);
		/* Same decision, same flips. */
		std::vector<uint8_t> again = original;
		Impairment::corrupt(d, again);
		EXPECT_EQ(again, bytes);
	}
}

TEST(Impairment, ValidateNamesTheBadField)
{
	ImpairmentConfig config;
	EXPECT_FALSE(config.validate().has_value());
	config.loss = 1.5;
	ASSERT_TRUE(config.validate().has_value());
	EXPECT_NE(config.validate()->find("loss"), std::string::npos);
	config.loss = 0.0;
	config.corrupt = -0.1;
	EXPECT_NE(config.validate()->find("corrupt"), std::string::npos);
}

/* sender -> relay (10% loss both ways) -> receiver, with the receiver echoing back through it. */
TEST(ImpairRelay, LoopbackAtTenPercentLoss)
{
	asio::io_context io;
	auto receiver = openReceiverLink(io, literal("udp://127.0.0.1:0"));
	ASSERT_TRUE(receiver.ok());
	Address forward = literal("udp://127.0.0.1:0");
	forward.port = (*receiver)->localPort();

	ImpairmentConfig config;
	config.loss = 0.10;
	config.seed = 5;
	auto relay = ImpairRelay::open(io, literal("udp://127.0.0.1:0"), forward, config);
	ASSERT_TRUE(relay.ok()) << relay.error().message;
	Address viaRelay = literal("udp://127.0.0.1:0");
	viaRelay.port = (*relay)->listenPort();
	auto sender = openSenderLink(io, viaRelay);
	ASSERT_TRUE(sender.ok());

	std::vector<int> atReceiver, atSender;
	(*receiver)->setReceiveHandler([&](PeerId from, std::span<const uint8_t> bytes) {
		atReceiver.push_back(bytes[0] | bytes[1] << 8);
		(*receiver)->send(bytes, from);
	});
	(*sender)->setReceiveHandler([&](PeerId, std::span<const uint8_t> bytes) {
		atSender.push_back(bytes[0] | bytes[1] << 8);
	});

	constexpr int kSent = 1000;
	for (int i = 0; i < kSent; ++i) {
		const uint8_t payload[] = { static_cast<uint8_t>(i), static_cast<uint8_t>(i >> 8), 0, 0 };
		(*sender)->send(payload);
		/* Paced, so the loopback socket buffers never add losses of their own. */
		if (i % 50 == 49)
			runFor(io, 2ms);
	}
	const Impairment expected(config);
	int expectForward = 0, expectBoth = 0;
	for (int i = 0, back = 0; i < kSent; ++i) {
		if (expected.decide(ImpairDirection::Forward, i).dropped)
			continue;
		expectForward++;
		expectBoth += !expected.decide(ImpairDirection::Backward, back++).dropped;
	}
	ASSERT_TRUE(runUntil(io, [&] { return int(atSender.size()) == expectBoth; }, 5000ms))
		<< atReceiver.size() << " at receiver, " << atSender.size() << " back at sender";
	runFor(io, 50ms);

	/* Exactly the datagrams the seed says survive, in order. */
	EXPECT_EQ(int(atReceiver.size()), expectForward);
	EXPECT_EQ(int(atSender.size()), expectBoth);
	EXPECT_TRUE(std::is_sorted(atReceiver.begin(), atReceiver.end()));
	EXPECT_NEAR(atReceiver.size(), kSent * 0.9, 4 * std::sqrt(kSent * 0.09) + 1);
	const RelayStats &stats = (*relay)->stats();
	EXPECT_EQ(stats.forward.in, uint64_t(kSent));
	EXPECT_EQ(stats.forward.dropped, uint64_t(kSent - expectForward));
	EXPECT_EQ(stats.forward.out, uint64_t(expectForward));
	EXPECT_EQ(stats.backward.in, uint64_t(expectForward));
	EXPECT_EQ(stats.backward.out, uint64_t(expectBoth));
	EXPECT_EQ(stats.forward.overflow, 0u);
}

TEST(ImpairRelay, DelayHoldsDatagrams)
{
	asio::io_context io;
	auto receiver = openReceiverLink(io, literal("udp://127.0.0.1:0"));
	ASSERT_TRUE(receiver.ok());
	Address forward = literal("udp://127.0.0.1:0");
	forward.port = (*receiver)->localPort();
	ImpairmentConfig config;
	config.delay = 80ms;
	auto relay = ImpairRelay::open(io, literal("udp://127.0.0.1:0"), forward, config);
	ASSERT_TRUE(relay.ok());
	Address viaRelay = literal("udp://127.0.0.1:0");
	viaRelay.port = (*relay)->listenPort();
	auto sender = openSenderLink(io, viaRelay);
	ASSERT_TRUE(sender.ok());
	int got = 0;
	(*receiver)->setReceiveHandler([&](PeerId, std::span<const uint8_t>) { got++; });

	const auto start = std::chrono::steady_clock::now();
	(*sender)->send(bytesOf({ 1 }));
	ASSERT_TRUE(runUntil(io, [&] { return got == 1; }));
	EXPECT_GE(std::chrono::steady_clock::now() - start, 75ms);
}

} /* namespace */
