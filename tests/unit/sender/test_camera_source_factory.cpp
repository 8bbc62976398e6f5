/* SPDX-License-Identifier: MIT */
/* Camera specs: which inputs are cameras, and the errors opening one gives on a machine without any. */
#include <gtest/gtest.h>

#include "facewire/sender/camera_source_factory.h"

using namespace facewire::sender;

namespace {

bool contains(const std::string &s, const std::string &part)
{
	return s.find(part) != std::string::npos;
}

} /* namespace */

TEST(CameraSourceFactory, CameraSpecs)
{
	EXPECT_TRUE(isCameraSpec("v4l2:/dev/video0"));
	EXPECT_TRUE(isCameraSpec("v4l2:"));
	EXPECT_TRUE(isCameraSpec("libcamera:"));
	EXPECT_TRUE(isCameraSpec("libcamera:/base/soc/i2c0mux/i2c@1/imx219@10"));
	EXPECT_FALSE(isCameraSpec("clip.mp4"));
	EXPECT_FALSE(isCameraSpec("/dev/video0"));
	EXPECT_FALSE(isCameraSpec("v4l2"));
	EXPECT_FALSE(isCameraSpec(""));
}

TEST(CameraSourceFactory, BadSpecs)
{
	auto r = openCameraSource("v4l2:", {});
	ASSERT_FALSE(r.ok());
	EXPECT_TRUE(contains(r.error(), "needs a device path")) << r.error();
	r = openCameraSource("clip.mp4", {});
	ASSERT_FALSE(r.ok());
	EXPECT_TRUE(contains(r.error(), "not a camera")) << r.error();
}

TEST(CameraSourceFactory, V4l2DeviceErrors)
{
	auto r = openCameraSource("v4l2:/dev/video-facewire-absent", {});
	ASSERT_FALSE(r.ok());
	EXPECT_EQ(r.error().rfind("/dev/video-facewire-absent: no such device", 0), 0u) << r.error();
	r = openCameraSource("v4l2:/dev/null", {});
	ASSERT_FALSE(r.ok());
	EXPECT_TRUE(contains(r.error(), "/dev/null: not a V4L2 device")) << r.error();
}

TEST(CameraSourceFactory, LibcameraWithoutCamerasIsAClearError)
{
	for (const char *spec : { "libcamera:", "libcamera:no-such-camera" }) {
		auto r = openCameraSource(spec, {});
		if (r.ok())
			GTEST_SKIP() << "this machine has a libcamera camera: " << (*r)->describe();
#ifdef FACEWIRE_HAVE_LIBCAMERA
		EXPECT_TRUE(contains(r.error(), "no libcamera cameras found") ||
			    contains(r.error(), "cannot start the camera manager") ||
			    contains(r.error(), "no camera with id"))
			<< r.error();
#else
		EXPECT_TRUE(contains(r.error(), "built without libcamera")) << r.error();
#endif
	}
}
