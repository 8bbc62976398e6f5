/* SPDX-License-Identifier: MIT */
/* PngSink: numbered lossless files; a directory that cannot be made is an open error; re-opens overwrite nothing. */
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "facewire/receiver/png_sink.h"
#include "file_fingerprint.h"

using namespace facewire::receiver;
using facewire::receiver::test_support::FileFingerprint;
using facewire::receiver::test_support::fingerprint;

TEST(PngSink, WritesNumberedLosslessFiles)
{
	const auto dir = std::filesystem::temp_directory_path() / ("facewire_png_" + std::to_string(getpid())) / "a" / "b";
	std::filesystem::remove_all(dir);
	PngSink sink(dir.string());
	ASSERT_EQ(sink.open({ 40, 30 }, 25), "");
	cv::Mat f(30, 40, CV_8UC3);
	cv::randu(f, 0, 255);
	ASSERT_TRUE(sink.write(f, 7));
	ASSERT_TRUE(sink.write(f * 0.5, 12));
	EXPECT_FALSE(sink.write(cv::Mat(10, 10, CV_8UC3), 13));
	sink.close();
	EXPECT_EQ(sink.pathOf(7), dir.string() + "/000007.png");
	const cv::Mat back = cv::imread(sink.pathOf(7), cv::IMREAD_COLOR);
	ASSERT_FALSE(back.empty());
	EXPECT_EQ(cv::norm(back, f, cv::NORM_INF), 0);
	EXPECT_TRUE(std::filesystem::exists(dir / "000012.png"));
	EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 2);
	std::filesystem::remove_all(dir.parent_path().parent_path());
}

TEST(PngSink, DirectoryThatCannotBeCreatedIsAnError)
{
	const auto file = std::filesystem::temp_directory_path() / ("facewire_png_file_" + std::to_string(getpid()));
	std::ofstream(file) << "x";
	PngSink sink((file / "sub").string());
	const std::string err = sink.open({ 8, 8 }, 25);
	EXPECT_NE(err, "");
	EXPECT_NE(err.find("png:"), std::string::npos) << err;
	EXPECT_FALSE(sink.write(cv::Mat(8, 8, CV_8UC3), 0));
	std::filesystem::remove(file);
}

TEST(PngSink, AReopenOverwritesNothingWrittenBefore)
{
	const auto dir = std::filesystem::temp_directory_path() / ("facewire_png_reopen_" + std::to_string(getpid()));
	std::filesystem::remove_all(dir);
	PngSink sink(dir.string());
	ASSERT_EQ(sink.open({ 40, 30 }, 25), "");
	cv::Mat f(30, 40, CV_8UC3);
	cv::randu(f, 0, 255);
	for (int k = 0; k < 3; ++k)
		ASSERT_TRUE(sink.write(f, k));
	std::vector<FileFingerprint> before;
	for (int k = 0; k < 3; ++k)
		before.push_back(fingerprint(sink.pathOf(k)));

	/* A later session of another size; the daemon's numbers go on increasing. */
	ASSERT_EQ(sink.open({ 20, 16 }, 30), "");
	const cv::Mat g(16, 20, CV_8UC3, cv::Scalar(9, 99, 199));
	EXPECT_FALSE(sink.write(g, 2)) << "a number already written would overwrite its file";
	EXPECT_FALSE(sink.write(g, 0));
	ASSERT_TRUE(sink.write(g, 3));
	ASSERT_TRUE(sink.write(g, 4));
	sink.close();

	for (int k = 0; k < 3; ++k)
		EXPECT_EQ(fingerprint(sink.pathOf(k)), before[k]) << "frame " << k;
	EXPECT_EQ(cv::imread(sink.pathOf(4)).size(), cv::Size(20, 16));
	EXPECT_EQ(cv::norm(cv::imread(sink.pathOf(1)), f, cv::NORM_INF), 0);
	EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 5);
	std::filesystem::remove_all(dir);
}
