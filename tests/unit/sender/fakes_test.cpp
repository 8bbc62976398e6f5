/* SPDX-License-Identifier: MIT */
/* The fakes keep the interface contracts the real sources and analyzers keep. */
#include "fakes.h"

#include <memory>

#include <gtest/gtest.h>

namespace facewire::sender {
namespace {

TEST(Fakes, SourceEndAndErrorStick)
{
	std::vector<cv::Mat> frames(3, cv::Mat(4, 4, CV_8UC3, cv::Scalar(1, 2, 3)));
	std::unique_ptr<FrameSource> src = std::make_unique<test::FakeFrameSource>(frames, 25.0);
	Frame f;
	for (int i = 0; i < 3; ++i) {
		ASSERT_EQ(src->read(f), ReadStatus::Ok);
		EXPECT_EQ(f.index, i);
		EXPECT_DOUBLE_EQ(f.timestampSec, i / 25.0);
	}
	EXPECT_EQ(src->read(f), ReadStatus::End);
	EXPECT_EQ(src->read(f), ReadStatus::End);
	EXPECT_EQ(src->size(), cv::Size(4, 4));

	test::FakeFrameSource broken(frames, 30.0, 1);
	EXPECT_EQ(broken.read(f), ReadStatus::Ok);
	EXPECT_EQ(broken.read(f), ReadStatus::Error);
	EXPECT_EQ(broken.read(f), ReadStatus::Error);
	EXPECT_FALSE(broken.lastError().empty());
}

TEST(Fakes, AnalyzerFollowsScript)
{
	AnalysisResult face;
	face.faceFound = true;
	face.points[0] = { 3.5f, 4.5f };
	test::FakeFaceAnalyzer a({ face });
	const AnalysisResult r = a.analyze(cv::Mat());
	EXPECT_TRUE(r.faceFound);
	EXPECT_FLOAT_EQ(r.points[0].x, 3.5f);
	EXPECT_FALSE(a.analyze(cv::Mat()).faceFound);
	a.reset();
	EXPECT_EQ(a.calls(), 2);
	EXPECT_EQ(a.resets(), 1);
}

} /* namespace */
} /* namespace facewire::sender */
