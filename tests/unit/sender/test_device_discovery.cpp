/* SPDX-License-Identifier: MIT */
/* Camera discovery over a fake /dev: which nodes are listed, their modes, the table, and "no cameras found". */
#include <gtest/gtest.h>

#include <fstream>
#include <map>

#include <linux/videodev2.h>

#include "facewire/common/pixel_format_conversion.h"
#include "facewire/sender/device_discovery.h"

#include "fake_v4l2_capture_device.h"
#include "test_helpers.h"

using namespace facewire;
using namespace facewire::sender;
using facewire::sender::test::FakeV4l2CaptureDevice;
using facewire::sender::test::FakeV4l2Script;

namespace {

bool contains(const std::string &s, const std::string &part)
{
	return s.find(part) != std::string::npos;
}

void touch(const std::filesystem::path &p)
{
	std::ofstream(p).put('\n');
}

/* A /dev with a camera, its metadata node, a locked camera, an output and a second camera. */
struct FakeDev {
	test::TempDir dir;
	std::map<std::string, FakeV4l2Script> scripts;

	FakeDev()
	{
		for (const char *n : { "video0", "video1", "video2", "video3", "video10", "videoX", "media0", "v4l-subdev0" })
			touch(dir.path() / n);
		scripts[node("video0")] = FakeV4l2Script{};
		FakeV4l2Script meta;
		meta.caps.capabilities = V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING;
		scripts[node("video1")] = meta;
		FakeV4l2Script locked;
		locked.openErrno = EACCES;
		scripts[node("video2")] = locked;
		FakeV4l2Script loopback;
		loopback.caps.capabilities = V4L2_CAP_VIDEO_OUTPUT | V4L2_CAP_READWRITE;
		scripts[node("video3")] = loopback;
		FakeV4l2Script second;
		second.caps.card = "Second Camera";
		second.formats = { { common::kFourccMjpeg, { { { 1920, 1080 }, { 30, 60 } } } },
				   { common::makeFourcc('G', 'R', 'E', 'Y'), { { { 640, 480 }, {} } } } };
		scripts[node("video10")] = second;
	}

	std::string node(const std::string &n) const { return (dir.path() / n).string(); }

	CaptureDeviceFactory factory()
	{
		return [this](const std::string &path) -> std::unique_ptr<V4l2CaptureDevice> {
			auto it = scripts.find(path);
			if (it == scripts.end()) {
				FakeV4l2Script none;
				none.openErrno = ENOTTY; /* opens, but QUERYCAP fails: not V4L2 */
				return std::make_unique<FakeV4l2CaptureDevice>(none);
			}
			return std::make_unique<FakeV4l2CaptureDevice>(it->second);
		};
	}
};

} /* namespace */

TEST(DeviceDiscovery, ListsCaptureDevicesInNodeOrder)
{
	FakeDev dev;
	const std::vector<CameraInfo> cams = listV4l2Cameras(dev.dir.path().string(), dev.factory());
	ASSERT_EQ(cams.size(), 3u);
	EXPECT_EQ(cams[0].spec, "v4l2:" + dev.node("video0"));
	EXPECT_EQ(cams[1].spec, "v4l2:" + dev.node("video2"));
	EXPECT_EQ(cams[2].spec, "v4l2:" + dev.node("video10"));
	for (const CameraInfo &c : cams)
		EXPECT_EQ(c.backend, "v4l2");

	const CameraInfo &cam = cams[0];
	EXPECT_EQ(cam.name, "Fake Camera");
	EXPECT_EQ(cam.driver, "fakecam, usb-fake-1");
	EXPECT_TRUE(cam.note.empty());
	ASSERT_EQ(cam.modes.size(), 5u);
	EXPECT_EQ(cam.modes[0].pixelFormat, common::kFourccYuyv);
	EXPECT_EQ(cam.modes[0].size, cv::Size(640, 480));
	EXPECT_EQ(cam.modes[0].fps, (std::vector<double>{ 30, 15 }));
	EXPECT_TRUE(cam.modes[0].readable);
	EXPECT_EQ(cam.modes[4].pixelFormat, common::kFourccMjpeg);
	EXPECT_EQ(cam.modes[4].size, cv::Size(1280, 720));
}

TEST(DeviceDiscovery, PermissionDeniedIsListedWithAdvice)
{
	FakeDev dev;
	const std::vector<CameraInfo> cams = listV4l2Cameras(dev.dir.path().string(), dev.factory());
	ASSERT_EQ(cams.size(), 3u);
	EXPECT_TRUE(cams[1].modes.empty());
	EXPECT_TRUE(contains(cams[1].note, "permission denied")) << cams[1].note;
	EXPECT_TRUE(contains(cams[1].note, "group \"video\"")) << cams[1].note;
}

TEST(DeviceDiscovery, RatesHighestFirstAndUnreadableFormatsMarked)
{
	FakeDev dev;
	const std::vector<CameraInfo> cams = listV4l2Cameras(dev.dir.path().string(), dev.factory());
	ASSERT_EQ(cams.size(), 3u);
	const CameraInfo &second = cams[2];
	ASSERT_EQ(second.modes.size(), 2u);
	EXPECT_EQ(second.modes[0].fps, (std::vector<double>{ 60, 30 }));
	EXPECT_FALSE(second.modes[1].readable);

	const std::string table = formatCameraList(cams);
	EXPECT_TRUE(contains(table, "v4l2:" + dev.node("video0") + "  Fake Camera (fakecam, usb-fake-1)\n")) << table;
	EXPECT_TRUE(contains(table, "    YUYV  640x480      30, 15 fps\n")) << table;
	EXPECT_TRUE(contains(table, "    MJPG  1920x1080    60, 30 fps\n")) << table;
	EXPECT_TRUE(contains(table, "GREY  640x480      rate not listed  (facewire cannot read this format)")) << table;
	EXPECT_TRUE(contains(table, "permission denied")) << table;
	EXPECT_EQ(table.back(), '\n');
}

TEST(DeviceDiscovery, RangesAreShownAsRanges)
{
	CameraInfo c;
	c.spec = "v4l2:/dev/video9";
	CameraMode m;
	m.pixelFormat = common::kFourccYuyv;
	m.size = { 1920, 1080 };
	m.minSize = cv::Size(16, 16);
	m.fps = { 60, 5 };
	m.fpsRange = true;
	m.readable = true;
	c.modes.push_back(m);
	const std::string table = formatCameraList({ c });
	EXPECT_TRUE(contains(table, "YUYV  16x16..1920x1080  5-60 fps")) << table;
}

TEST(DeviceDiscovery, NoCamerasSaysSo)
{
	test::TempDir empty;
	EXPECT_TRUE(listV4l2Cameras(empty.path().string()).empty());
	EXPECT_TRUE(listV4l2Cameras("/nonexistent-facewire-dir").empty());
	EXPECT_EQ(formatCameraList({}), "no cameras found (looked in /dev/video* and libcamera)\n");
}

TEST(DeviceDiscovery, ThisMachineListsWithoutCrashing)
{
	/* Whatever is there (nothing in CI): real devices, real libcamera. */
	const std::vector<CameraInfo> v4l2 = listV4l2Cameras();
	for (const CameraInfo &c : v4l2)
		EXPECT_EQ(c.spec.rfind("v4l2:/dev/video", 0), 0u) << c.spec;
	const std::vector<CameraInfo> lc = listLibcameraCameras();
	for (const CameraInfo &c : lc)
		EXPECT_EQ(c.backend, "libcamera");
	EXPECT_FALSE(formatCameraList(v4l2).empty());
}
