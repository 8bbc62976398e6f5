/* SPDX-License-Identifier: MIT */
/* FeatureTrack: keyframes in any order, eq. 2 between them, bounded history. */
#include <gtest/gtest.h>

#include "facewire/receiver/feature_track.h"

using namespace facewire;
using namespace facewire::receiver;

namespace {

common::FeatureVector at(float x)
{
	common::FeatureVector fv;
	fv.fill(common::Point(x, 2 * x));
	return fv;
}

} /* namespace */

TEST(FeatureTrack, InterpolatesBetweenKeyframesArrivingOutOfOrder)
{
	FeatureTrack t;
	common::FeatureVector fv;
	EXPECT_EQ(t.featuresAt(0, fv), TrackStatus::Before);
	t.addKeyframe(10, at(20));
	t.addKeyframe(5, at(10));
	EXPECT_EQ(t.featuresAt(4, fv), TrackStatus::Before);
	EXPECT_EQ(t.featuresAt(5, fv), TrackStatus::Keyframe);
	EXPECT_FLOAT_EQ(fv[0].x, 10);
	EXPECT_EQ(t.featuresAt(7, fv), TrackStatus::Interpolated);
	EXPECT_FLOAT_EQ(fv[0].x, 14); /* 10 + 2/5 * 10 */
	EXPECT_FLOAT_EQ(fv[3].y, 28);
	EXPECT_EQ(t.featuresAt(12, fv), TrackStatus::Held);
	EXPECT_FLOAT_EQ(fv[0].x, 20);
}

TEST(FeatureTrack, DropBeforeKeepsTheLeftEnd)
{
	FeatureTrack t;
	for (int f = 0; f <= 20; f += 5)
		t.addKeyframe(f, at(static_cast<float>(f)));
	t.dropBefore(12);
	EXPECT_EQ(t.size(), 3u); /* 10, 15, 20 */
	common::FeatureVector fv;
	EXPECT_EQ(t.featuresAt(12, fv), TrackStatus::Interpolated);
	EXPECT_FLOAT_EQ(fv[0].x, 12);
	EXPECT_EQ(t.featuresAt(9, fv), TrackStatus::Before);
}
