/* SPDX-License-Identifier: MIT */
/* Coordinate slack: a PREDICTIVE record may send any code within a coordinate's bounds, and takes the cheapest. */
#include <cstdio>
#include <numeric>

#include <gtest/gtest.h>

#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_coding.h"
#include "facewire/protocol/keyframe_decoder.h"
#include "facewire/protocol/keyframe_encoder.h"
#include "real_keyframes.h"

using namespace facewire::protocol;

namespace {

DatagramHeader shortV2(uint32_t sequence)
{
	DatagramHeader h;
	h.flags = 0;
	h.session = 0x0a0b0c0d;
	h.sequence = sequence;
	h.version = kVersion2;
	return h;
}

/* The real keyframes (1 px codes), each coordinate free to go one code either way. */
std::vector<KeyframeRecord> realWithSlack(int32_t slack)
{
	std::vector<KeyframeRecord> out;
	for (const auto &k : facewire::protocol::testing::kRealKeyframes) {
		KeyframeRecord r{ static_cast<uint32_t>(k[0]), std::vector<int32_t>(k.begin() + 1, k.end()) };
		if (slack > 0) {
			r.low = r.coords;
			r.high = r.coords;
			for (std::size_t i = 0; i < r.coords.size(); i++) {
				r.low[i] -= slack;
				r.high[i] += slack;
			}
		}
		out.push_back(std::move(r));
	}
	return out;
}

struct Sent {
	std::size_t bytes = 0;
	std::vector<KeyframeRecord> decoded;
};

/* Through the encoder, the wire and a decoder, one record a datagram. */
Sent send(const std::vector<KeyframeRecord> &records, PointPrediction prediction)
{
	KeyframeEncoder encoder({ kSchemeDlib68Iris2Points, 32, 1, prediction });
	KeyframeDecoder decoder;
	Sent out;
	uint32_t sequence = 1;
	for (const auto &r : records) {
		auto m = encoder.encode(r);
		EXPECT_TRUE(m.ok());
		if (!m.ok())
			return out;
		auto bytes = encodeDatagram(shortV2(sequence++), *m);
		EXPECT_TRUE(bytes.ok());
		out.bytes += bytes->size();
		auto d = decodeDatagram(*bytes);
		EXPECT_TRUE(d.ok());
		auto got = decoder.decode(std::get<KeyframeMessage>(d->message));
		EXPECT_TRUE(got.ok());
		if (!got.ok() || got->empty())
			return out;
		/* The encoder predicts the next record from exactly what the receiver holds. */
		EXPECT_EQ(encoder.last()->coords, got->back().coords);
		EXPECT_TRUE(encoder.last()->low.empty() && encoder.last()->high.empty());
		out.decoded.push_back(got->back());
	}
	return out;
}

} /* namespace */

TEST(CoordinateSlack, RecordsStayWithinTheBoundsAndGetSmaller)
{
	for (const PointPrediction prediction : { PointPrediction::Tree, PointPrediction::Chain }) {
		const auto exact = realWithSlack(0), loose = realWithSlack(1);
		const Sent a = send(exact, prediction), b = send(loose, prediction);
		ASSERT_EQ(a.decoded.size(), exact.size());
		ASSERT_EQ(b.decoded.size(), loose.size());
		std::size_t moved = 0;
		for (std::size_t k = 0; k < loose.size(); k++) {
			EXPECT_EQ(a.decoded[k].coords, exact[k].coords) << k;
			for (std::size_t i = 0; i < loose[k].coords.size(); i++) {
				const int32_t c = b.decoded[k].coords[i];
				EXPECT_GE(c, loose[k].low[i]) << k << " " << i;
				EXPECT_LE(c, loose[k].high[i]) << k << " " << i;
				moved += c != loose[k].coords[i];
			}
		}
		/* Intra records (the first and the 33rd) go as measured. */
		EXPECT_EQ(b.decoded[0].coords, exact[0].coords);
		EXPECT_EQ(b.decoded[32].coords, exact[32].coords);
		std::printf("%s: %zu bytes exact, %zu with one code of slack (%.1f%%), %zu coordinates moved\n",
			    prediction == PointPrediction::Tree ? "tree" : "chain", a.bytes, b.bytes,
			    100.0 * (static_cast<double>(b.bytes) / static_cast<double>(a.bytes) - 1.0), moved);
		/* Measured: -14.8% tree, -12.4% chain, datagram headers included. */
		EXPECT_LT(b.bytes * 100, a.bytes * 90);
		EXPECT_GT(moved, 0u);
	}
}

TEST(CoordinateSlack, NoSlackOrOddSizesLeaveTheCodesAlone)
{
	const auto exact = realWithSlack(0);
	EXPECT_EQ(chooseWithinSlack(exact[1], exact[0], PointPrediction::Tree), exact[1].coords);
	KeyframeRecord halfDone = realWithSlack(1)[1];
	halfDone.high.pop_back();
	EXPECT_EQ(chooseWithinSlack(halfDone, exact[0], PointPrediction::Tree), halfDone.coords);
	/* A bound on the wrong side of the code widens to it: the code itself is always allowed. */
	KeyframeRecord inverted = exact[1];
	inverted.low = inverted.coords;
	inverted.high = inverted.coords;
	for (auto &v : inverted.low)
		v += 5;
	for (auto &v : inverted.high)
		v -= 5;
	EXPECT_EQ(chooseWithinSlack(inverted, exact[0], PointPrediction::Chain), inverted.coords);
}

TEST(CoordinateSlack, TheEncoderRefusesSlackThatIsNotAroundTheCodes)
{
	const auto loose = realWithSlack(1);
	auto refused = [&](auto change) {
		KeyframeEncoder encoder({ kSchemeDlib68Iris2Points, 32, 1, PointPrediction::Tree });
		KeyframeRecord r = loose[0];
		change(r);
		EXPECT_EQ(encoder.check(r), EncodeError::BadValue);
		EXPECT_EQ(encoder.encode(r).error(), EncodeError::BadValue);
		EXPECT_FALSE(encoder.last().has_value());
	};
	refused([](KeyframeRecord &r) { r.low.clear(); });
	refused([](KeyframeRecord &r) { r.high.pop_back(); r.low.pop_back(); });
	refused([](KeyframeRecord &r) { r.low[3] = r.coords[3] + 1; });
	refused([](KeyframeRecord &r) { r.high[7] = r.coords[7] - 1; });
	refused([](KeyframeRecord &r) { r.low[0] = kCoordMin - 1; r.coords[0] = kCoordMin; });
	refused([](KeyframeRecord &r) { r.high[0] = kCoordMax + 1; r.coords[0] = kCoordMax; });
	KeyframeEncoder encoder({ kSchemeDlib68Iris2Points, 32, 1, PointPrediction::Tree });
	EXPECT_FALSE(encoder.check(loose[0]).has_value());
}

/* The session's own period, narrowed or widened at run time (SenderSession stretches it for receivers that repair). */
TEST(CoordinateSlack, TheIntraPeriodCanChangeAtRunTime)
{
	const auto exact = realWithSlack(0);
	KeyframeEncoder encoder({ kSchemeDlib68Iris2Points, 4, 1, PointPrediction::Tree });
	EXPECT_EQ(encoder.intraPeriod(), 4u);
	auto intraCount = [&](std::size_t from, std::size_t to) {
		std::size_t n = 0;
		for (std::size_t k = from; k < to; k++) {
			auto m = encoder.encode(exact[k]);
			EXPECT_TRUE(m.ok());
			n += m.ok() && m->records.front().coding == KeyframeCoding::Intra;
		}
		return n;
	};
	EXPECT_EQ(intraCount(0, 8), 2u);
	encoder.setIntraPeriod(16);
	EXPECT_EQ(intraCount(8, 40), 2u);	/* records 16 and 32 */
	encoder.setIntraPeriod(0);
	EXPECT_EQ(intraCount(40, exact.size()), 0u);
}
