/* SPDX-License-Identifier: MIT */
/* Fig. 3 selector: hand-made sequences and agreement with a batch transcription. */
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "facewire/common/keyframe_selector.h"

using namespace facewire::common;

namespace {

Criteria flat(float v)
{
	Criteria c;
	c.fill(v);
	return c;
}

/* Runs the selector over a whole sequence; returns the keyframe numbers. */
std::vector<int64_t> runStream(const std::vector<Criteria> &seq, const SelectorConfig &cfg,
			       std::vector<float> iods = {})
{
	KeyframeSelector sel(cfg);
	std::vector<int64_t> keys;
	for (std::size_t f = 0; f < seq.size(); ++f) {
		const float iod = iods.empty() ? 100.0f : iods[f];
		if (auto d = sel.push(static_cast<int64_t>(f), seq[f], iod))
			keys.push_back(d->frame);
	}
	if (auto d = sel.flush())
		keys.push_back(d->frame);
	return keys;
}

/*
 * Fig. 3 transcribed as printed, with the documented reading: row r (1-based)
 * is the frame at offset r from the current keyframe k, and the found row is
 * the offset of the next keyframe.
 */
std::vector<int64_t> runBatch(const std::vector<Criteria> &seq, int n, float threshold)
{
	std::vector<int64_t> keys{ 0 };
	std::size_t k = 0;
	for (;;) {
		/* Near the end of a clip only the rows that exist can be read. */
		const int rows = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(n), seq.size() - 1 - k));
		auto S = [&](int row, std::size_t j) { return seq[k + static_cast<std::size_t>(row)][j]; };
		int finalOffset = n;
		for (std::size_t j = 0; j < kCriteriaCount; ++j) {
			int found = n;
			for (int i = 1; i <= n - 2 && i + 2 <= rows; ++i) {
				const float d1 = S(i, j) - S(i + 1, j);
				const float d2 = S(i + 1, j) - S(i + 2, j);
				if (d1 * d2 < 0 && std::abs(d1 - d2) >= threshold) {
					found = i + 1;
					break;
				}
			}
			finalOffset = std::min(finalOffset, found);
		}
		if (finalOffset > rows)
			break;
		k += static_cast<std::size_t>(finalOffset);
		keys.push_back(static_cast<int64_t>(k));
	}
	if (k + 1 < seq.size())
		keys.push_back(static_cast<int64_t>(seq.size() - 1));
	return keys;
}

} /* namespace */

TEST(KeyframeSelector, FirstFrameIsAKeyframe)
{
	KeyframeSelector sel({});
	auto d = sel.push(7, flat(10), 100);
	ASSERT_TRUE(d);
	EXPECT_EQ(d->frame, 7);
	EXPECT_EQ(d->reason, KeyframeReason::First);
}

TEST(KeyframeSelector, StillFaceGivesEveryNthFrame)
{
	std::vector<Criteria> seq(21, flat(10));
	const auto keys = runStream(seq, { 5, 4.0f, ThresholdMode::Pixels });
	EXPECT_EQ(keys, (std::vector<int64_t>{ 0, 5, 10, 15, 20 }));
}

TEST(KeyframeSelector, PeakBecomesKeyframeAsSoonAsItIsSeen)
{
	/* Criterion 9 (mouth) opens to a peak at frame 3 and closes again. */
	std::vector<Criteria> seq(10, flat(10));
	const float mouth[] = { 10, 12, 16, 22, 14, 10, 10, 10, 10, 10 };
	for (std::size_t f = 0; f < seq.size(); ++f)
		seq[f][8] = mouth[f];

	KeyframeSelector sel({ 5, 4.0f, ThresholdMode::Pixels });
	ASSERT_TRUE(sel.push(0, seq[0], 100));
	for (int f = 1; f <= 3; ++f)
		EXPECT_FALSE(sel.push(f, seq[f], 100)) << f;
	/* d1 = 16 - 22 = -6, d2 = 22 - 14 = 8: reversal, |d1 - d2| = 14. */
	auto d = sel.push(4, seq[4], 100);
	ASSERT_TRUE(d);
	EXPECT_EQ(d->frame, 3);
	EXPECT_EQ(d->reason, KeyframeReason::Reversal);
	EXPECT_EQ(d->criterion, 8);
}

TEST(KeyframeSelector, SmallReversalBelowThresholdIsIgnored)
{
	std::vector<Criteria> seq(6, flat(10));
	const float eye[] = { 10, 11, 12, 13, 12, 11 }; /* |d1 - d2| = |-1 - 1| = 2 < 4 */
	for (std::size_t f = 0; f < seq.size(); ++f)
		seq[f][2] = eye[f];
	const auto keys = runStream(seq, { 5, 4.0f, ThresholdMode::Pixels });
	EXPECT_EQ(keys, (std::vector<int64_t>{ 0, 5 }));
	/* The same motion at threshold 2 is a reversal at frame 3. */
	const auto keys2 = runStream(seq, { 5, 2.0f, ThresholdMode::Pixels });
	EXPECT_EQ(keys2, (std::vector<int64_t>{ 0, 3, 5 }));
}

TEST(KeyframeSelector, ReversalRightAfterKeyframeIsNotTested)
{
	/* A peak at offset 1 needs the keyframe's own column, which Fig. 3 never reads. */
	std::vector<Criteria> seq(6, flat(10));
	seq[1][9] = 30;
	const auto keys = runStream(seq, { 5, 4.0f, ThresholdMode::Pixels });
	EXPECT_EQ(keys, (std::vector<int64_t>{ 0, 5 }));
}

TEST(KeyframeSelector, ReversalAtLastTestedOffsetIsKept)
{
	/* Peak at offset N-1 = 4 (the printed code's last i) must stay 4, not become N. */
	std::vector<Criteria> seq(6, flat(10));
	const float brow[] = { 10, 10, 10, 12, 20, 12 };
	for (std::size_t f = 0; f < seq.size(); ++f)
		seq[f][0] = brow[f];
	KeyframeSelector sel({ 5, 4.0f, ThresholdMode::Pixels });
	std::optional<KeyframeDecision> last;
	for (std::size_t f = 0; f < seq.size(); ++f)
		if (auto d = sel.push(static_cast<int64_t>(f), seq[f], 100))
			last = d;
	ASSERT_TRUE(last);
	EXPECT_EQ(last->frame, 4);
	EXPECT_EQ(last->reason, KeyframeReason::Reversal);
}

TEST(KeyframeSelector, InterOcularThresholdScalesWithTheFace)
{
	std::vector<Criteria> seq(6, flat(10));
	const float mouth[] = { 10, 10, 13, 16, 13, 10 }; /* |d1 - d2| = 6 at frame 3 */
	for (std::size_t f = 0; f < seq.size(); ++f)
		seq[f][8] = mouth[f];
	const SelectorConfig rel{ 5, 0.05f, ThresholdMode::InterOcular };
	/* IOD 100: threshold 5 -> reversal. IOD 200: threshold 10 -> none. */
	EXPECT_EQ(runStream(seq, rel, std::vector<float>(6, 100.0f)), (std::vector<int64_t>{ 0, 3, 5 }));
	EXPECT_EQ(runStream(seq, rel, std::vector<float>(6, 200.0f)), (std::vector<int64_t>{ 0, 5 }));
}

TEST(KeyframeSelector, FlushEndsARunAndRestarts)
{
	KeyframeSelector sel({ 5, 4.0f, ThresholdMode::Pixels });
	ASSERT_TRUE(sel.push(0, flat(1), 100));
	EXPECT_FALSE(sel.push(1, flat(1), 100));
	EXPECT_FALSE(sel.push(2, flat(1), 100));
	auto f = sel.flush();
	ASSERT_TRUE(f);
	EXPECT_EQ(f->frame, 2);
	EXPECT_EQ(f->reason, KeyframeReason::Flush);
	EXPECT_FALSE(sel.flush());
	auto d = sel.push(9, flat(1), 100);
	ASSERT_TRUE(d);
	EXPECT_EQ(d->reason, KeyframeReason::First);
}

TEST(KeyframeSelector, StreamEqualsBatchOnRandomSequences)
{
	std::mt19937 rng(1234);
	std::normal_distribution<float> step(0.0f, 3.0f);
	for (int n : { 3, 4, 5, 7 }) {
		for (float thr : { 0.5f, 2.0f, 4.0f, 8.0f }) {
			std::vector<Criteria> seq(200);
			Criteria c = flat(20);
			for (auto &s : seq) {
				for (auto &v : c)
					v += step(rng);
				s = c;
			}
			EXPECT_EQ(runStream(seq, { n, thr, ThresholdMode::Pixels }), runBatch(seq, n, thr))
				<< "N " << n << " threshold " << thr;
		}
	}
}

TEST(KeyframeSelector, GapsStayWithinTwoToN)
{
	std::mt19937 rng(99);
	std::normal_distribution<float> step(0.0f, 5.0f);
	std::vector<Criteria> seq(500);
	Criteria c = flat(20);
	for (auto &s : seq) {
		for (auto &v : c)
			v += step(rng);
		s = c;
	}
	const auto keys = runStream(seq, { 5, 1.0f, ThresholdMode::Pixels });
	for (std::size_t i = 1; i + 1 < keys.size(); ++i) {
		EXPECT_GE(keys[i] - keys[i - 1], 2);
		EXPECT_LE(keys[i] - keys[i - 1], 5);
	}
}
