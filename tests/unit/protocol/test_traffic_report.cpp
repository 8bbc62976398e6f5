/* SPDX-License-Identifier: MIT */
/* Traffic reports: JSON per type with and without headers, and kbit/s between snapshots. */
#include <gtest/gtest.h>

#include "facewire/protocol/traffic_report.h"

using namespace facewire::protocol;

TEST(TrafficReport, JsonPerTypeWithAndWithoutHeaders)
{
	TrafficCounters c;
	c.add(MessageType::Keyframe, 100, 28);
	c.add(MessageType::Keyframe, 60, 28);
	c.add(MessageType{ 0 }, 7, 28);
	const nlohmann::json j = trafficJson(c);
	EXPECT_EQ(j["keyframe"]["datagrams"], 2);
	EXPECT_EQ(j["keyframe"]["bytes"], 160);
	EXPECT_EQ(j["keyframe"]["wire_bytes"], 216);
	EXPECT_EQ(j["malformed"]["bytes"], 7);
	EXPECT_FALSE(j.contains("session"));
	EXPECT_EQ(j["total"]["wire_bytes"], 251);
	EXPECT_EQ(trafficJson(TrafficCounters{})["total"]["datagrams"], 0);
}

TEST(TrafficReport, RatesBetweenSnapshotsBusiestFirst)
{
	TrafficCounters before, now;
	before.add(MessageType::Session, 72, 28);
	now = before;
	/* In 2 s: 10 keyframes of 222 wire bytes, one SESSION of 100. */
	for (int i = 0; i < 10; i++)
		now.add(MessageType::Keyframe, 194, 28);
	now.add(MessageType::Session, 72, 28);
	EXPECT_EQ(formatTrafficRates(now, before, 2.0), "9.3 kbit/s (keyframe 8.9, session 0.4)");
	EXPECT_EQ(formatTrafficRates(before, before, 2.0), "0.0 kbit/s");
	EXPECT_EQ(formatTrafficRates(now, before, 0), "0.0 kbit/s");
}
