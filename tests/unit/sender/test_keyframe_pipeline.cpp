/* SPDX-License-Identifier: MIT */
/* Keyframe pipeline: right frames, right feature vectors, face gaps. */
#include <gtest/gtest.h>

#include "facewire/sender/keyframe_pipeline.h"

using namespace facewire;
using namespace facewire::sender;

namespace {

/* A face whose mouth opening follows `mouth`, everything else still. */
common::FeatureVector face(float mouth, float shift = 0)
{
	common::FeatureVector fv{};
	for (std::size_t i = 0; i < fv.size(); ++i)
		fv[i] = common::Point(100.0f + 3.0f * static_cast<float>(i % 17) + shift,
				      100.0f + 5.0f * static_cast<float>(i / 17));
	fv[66].y = fv[62].y + mouth;
	return fv;
}

std::vector<int64_t> frames(const std::vector<Keyframe> &keys)
{
	std::vector<int64_t> f;
	for (const auto &k : keys)
		f.push_back(k.frame);
	return f;
}

} /* namespace */

TEST(KeyframePipeline, CarriesTheDecidedFramesPoints)
{
	KeyframePipeline p({ 5, 4.0f, common::ThresholdMode::Pixels }, KeyframeMode::Interp);
	std::vector<Keyframe> out;
	const float mouth[] = { 2, 4, 8, 14, 6, 2, 2, 2, 2, 2, 2 };
	for (int f = 0; f < 11; ++f)
		p.push(f, true, face(mouth[f], static_cast<float>(f)), out);
	p.finish(out);
	ASSERT_EQ(frames(out), (std::vector<int64_t>{ 0, 3, 8, 10 }));
	/* Each keyframe's points are its own frame's, not the deciding frame's. */
	for (const auto &k : out)
		EXPECT_EQ(k.points[0].x, face(mouth[k.frame], static_cast<float>(k.frame))[0].x);
	EXPECT_EQ(out[1].reason, common::KeyframeReason::Reversal);
	EXPECT_EQ(out[2].reason, common::KeyframeReason::Lookahead);
	EXPECT_EQ(out[3].reason, common::KeyframeReason::Flush);
}

TEST(KeyframePipeline, EveryModeSendsEveryFaceFrame)
{
	KeyframePipeline p({}, KeyframeMode::Every);
	std::vector<Keyframe> out;
	for (int f = 0; f < 6; ++f)
		p.push(f, f != 2, face(2), out);
	p.finish(out);
	EXPECT_EQ(frames(out), (std::vector<int64_t>{ 0, 1, 3, 4, 5 }));
}

TEST(KeyframePipeline, FaceGapClosesAndReopensARun)
{
	KeyframePipeline p({ 5, 4.0f, common::ThresholdMode::Pixels }, KeyframeMode::Interp);
	std::vector<Keyframe> out;
	for (int f = 0; f < 3; ++f)
		p.push(f, true, face(2), out);
	p.push(3, false, {}, out);
	p.push(4, false, {}, out);
	for (int f = 5; f < 8; ++f)
		p.push(f, true, face(2), out);
	p.finish(out);
	EXPECT_EQ(frames(out), (std::vector<int64_t>{ 0, 2, 5, 7 }));
}

TEST(KeyframePipeline, SelectsOnOnePointSetAndSendsAnother)
{
	/* The selection points reverse at frame 3; the sent points never move. */
	KeyframePipeline p({ 5, 4.0f, common::ThresholdMode::Pixels }, KeyframeMode::Interp);
	std::vector<Keyframe> out;
	const float mouth[] = { 2, 4, 8, 14, 6, 2 };
	for (int f = 0; f < 6; ++f)
		p.push(f, true, face(2, 100.0f + static_cast<float>(f)), face(mouth[f]), out);
	ASSERT_GE(out.size(), 2u);
	EXPECT_EQ(out[1].frame, 3);
	EXPECT_EQ(out[1].points[0].x, face(2, 103.0f)[0].x);
}

namespace {

common::SelectorConfig selector(common::SelectorKind kind, int lookahead, float maxError = 1.5f)
{
	common::SelectorConfig c;
	c.kind = kind;
	c.lookahead = lookahead;
	c.maxError = maxError;
	return c;
}

} /* namespace */

TEST(KeyframePipeline, EvenKindSendsEveryNthFrame)
{
	KeyframePipeline p(selector(common::SelectorKind::Even, 3), KeyframeMode::Interp);
	std::vector<Keyframe> out;
	for (int f = 0; f < 8; ++f)
		p.push(f, true, face(2, static_cast<float>(f)), out);
	p.finish(out);
	EXPECT_EQ(frames(out), (std::vector<int64_t>{ 0, 3, 6, 7 }));
	EXPECT_EQ(out[2].points[0].x, face(2, 6.0f)[0].x);
}

TEST(KeyframePipeline, ErrorBoundedKindCatchesAMouthThePaperSelectorMisses)
{
	/* The mouth opens 3 px for frames 3..4: below the paper's 4 px reversal threshold. */
	const float mouth[] = { 2, 2, 2, 5, 5, 2, 2, 2, 2, 2, 2 };
	std::vector<Keyframe> paper, bounded;
	KeyframePipeline pp({ 5, 4.0f, common::ThresholdMode::Pixels }, KeyframeMode::Interp);
	KeyframePipeline pb(selector(common::SelectorKind::ErrorBounded, 5, 0.9f), KeyframeMode::Interp);
	for (int f = 0; f < 11; ++f) {
		pp.push(f, true, face(mouth[f]), paper);
		pb.push(f, true, face(mouth[f]), bounded);
	}
	pp.finish(paper);
	pb.finish(bounded);
	EXPECT_EQ(frames(paper), (std::vector<int64_t>{ 0, 5, 10 }));
	/* Every edge of the opening is a keyframe: a ramp over any of them would miss by 1 px or more. */
	EXPECT_EQ(frames(bounded), (std::vector<int64_t>{ 0, 2, 3, 4, 5, 10 }));
	EXPECT_EQ(bounded[1].reason, common::KeyframeReason::Bound);
	EXPECT_EQ(bounded[2].points[66].y, face(5)[66].y);
	EXPECT_EQ(pb.framesOverBound(), 0);
}

TEST(KeyframePipeline, ErrorBoundedKindEndsARunAtAFaceGap)
{
	KeyframePipeline p(selector(common::SelectorKind::ErrorBounded, 8), KeyframeMode::Interp);
	std::vector<Keyframe> out;
	for (int f = 0; f < 4; ++f)
		p.push(f, true, face(2), out);
	p.push(4, false, {}, out);
	for (int f = 5; f < 8; ++f)
		p.push(f, true, face(2), out);
	p.finish(out);
	EXPECT_EQ(frames(out), (std::vector<int64_t>{ 0, 3, 5, 7 }));
	EXPECT_EQ(out[1].reason, common::KeyframeReason::Flush);
	EXPECT_EQ(out[2].reason, common::KeyframeReason::First);
}

TEST(KeyframePipeline, KeyframesSayWhenTheyWereDecidedAndWhatCameBefore)
{
	const float mouth[] = { 2, 2, 2, 5, 5, 2, 2, 2, 2, 2, 2 };
	KeyframePipeline p(selector(common::SelectorKind::ErrorBounded, 5, 0.9f), KeyframeMode::Interp);
	std::vector<Keyframe> out;
	for (int f = 0; f < 11; ++f)
		p.push(f, true, face(mouth[f]), out);
	p.push(11, false, {}, out);
	p.push(12, true, face(2), out);
	ASSERT_EQ(frames(out), (std::vector<int64_t>{ 0, 2, 3, 4, 5, 10, 12 }));
	std::vector<int64_t> previous, decided, slack;
	for (const auto &k : out) {
		previous.push_back(k.previous);
		decided.push_back(k.decidedAt);
		slack.push_back(keyframeSlackFrames(k, 5));
		EXPECT_GE(k.decidedAt, k.frame);
	}
	EXPECT_EQ(previous, (std::vector<int64_t>{ -1, 0, 2, 3, 4, 5, -1 }));
	/* The opening's edges are seen a frame later; frame 10 only when the window is full. */
	EXPECT_EQ(decided, (std::vector<int64_t>{ 0, 3, 4, 5, 6, 10, 12 }));
	/* Keyframe 3 (after 2, decided at 4) may go as late as a keyframe at 2 + 5 decided at once: 3 frames. */
	EXPECT_EQ(slack, (std::vector<int64_t>{ 0, 2, 3, 3, 3, 0, 0 }));
}
