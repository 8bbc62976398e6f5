/* SPDX-License-Identifier: MIT */
/* Tests of the dlib analyzer: detection, rejection, tracking agreement, loss and recovery. */
#include "facewire/sender/dlib_face_analyzer.h"

#include <cmath>
#include <fstream>
#include <memory>
#include <vector>

#include <dlib/image_processing.h>
#include <dlib/opencv/cv_image.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/sender/file_frame_source.h"
#include "test_helpers.h"

namespace facewire::sender {
namespace {

using common::FeatureVector;
using common::Point;

bool haveModel()
{
	return std::filesystem::exists(DlibAnalyzerConfig{}.modelPath);
}

/* Mean landmark distance over the 68 dlib points, in inter-ocular distances of b. */
double meanErrorIod(const FeatureVector &a, const FeatureVector &b)
{
	double sum = 0;
	for (std::size_t i = 0; i < common::kDlibPointCount; ++i)
		sum += std::hypot(a[i].x - b[i].x, a[i].y - b[i].y);
	return sum / common::kDlibPointCount / common::interOcularDistance(b);
}

/* Loading the model takes ~1 s: one tracking and one detect-every-frame analyzer for all tests. */
class DlibFaceAnalyzerTest : public ::testing::Test
{
protected:
	static void SetUpTestSuite()
	{
		if (!haveModel())
			return;
		auto t = createDlibAnalyzer();
		ASSERT_TRUE(t.ok()) << t.error();
		tracker_ = std::move(t.value());
		DlibAnalyzerConfig c;
		c.track = false;
		auto d = createDlibAnalyzer(c);
		ASSERT_TRUE(d.ok()) << d.error();
		detector_ = std::move(d.value());
	}
	static void TearDownTestSuite()
	{
		tracker_.reset();
		detector_.reset();
	}
	void SetUp() override
	{
		if (!tracker_)
			GTEST_SKIP() << "no dlib shape model";
		tracker_->reset();
		detector_->reset();
	}

	static std::unique_ptr<FaceAnalyzer> tracker_;
	static std::unique_ptr<FaceAnalyzer> detector_;
};

std::unique_ptr<FaceAnalyzer> DlibFaceAnalyzerTest::tracker_;
std::unique_ptr<FaceAnalyzer> DlibFaceAnalyzerTest::detector_;

TEST(DlibFaceAnalyzerCreate, MissingOrCorruptModelIsAnError)
{
	DlibAnalyzerConfig c;
	c.modelPath = "/nonexistent/facewire/model.dat";
	auto missing = createDlibAnalyzer(c);
	ASSERT_FALSE(missing.ok());
	EXPECT_NE(missing.error().find("model.dat"), std::string::npos) << missing.error();

	test::TempDir dir;
	c.modelPath = dir.file("corrupt.dat");
	{
		std::ofstream out(c.modelPath, std::ios::binary);
		/* A valid version word followed by garbage. */
		const char bytes[] = { 0x01, 0x7f, 0x7f, 0x7f, 0x7f, 0x7f, 0x7f, 0x7f, 0x13, 0x37 };
		out.write(bytes, sizeof(bytes));
	}
	auto corrupt = createDlibAnalyzer(c);
	ASSERT_FALSE(corrupt.ok());
	EXPECT_FALSE(corrupt.error().empty());

	DlibAnalyzerConfig badScale;
	badScale.detectScale = 0;
	EXPECT_FALSE(createDlibAnalyzer(badScale).ok());
}

TEST_F(DlibFaceAnalyzerTest, FindsAstronautFace)
{
	const cv::Mat img = cv::imread(test::kAstronautPath, cv::IMREAD_COLOR);
	if (img.empty())
		GTEST_SKIP() << "no astronaut image";

	const AnalysisResult r = tracker_->analyze(img);
	ASSERT_TRUE(r.faceFound);
	EXPECT_TRUE(r.detectorRan);
	const cv::Rect face(test::kAstronautFace[0], test::kAstronautFace[1], test::kAstronautFace[2],
			    test::kAstronautFace[3]);
	/* The known box is brows to chin; jaw points may sit on its edge. */
	const cv::Rect2f loose(face.x - 8.0f, face.y - 8.0f, face.width + 16.0f, face.height + 16.0f);
	for (std::size_t i = 0; i < common::kFeaturePointCount; ++i)
		EXPECT_TRUE(loose.contains(r.points[i])) << "point " << i << " at " << r.points[i];
	/* Eyes in the upper half, mouth in the lower half, image-left eye left. */
	const Point eyeL = common::eyeCentre(r.points, true), eyeR = common::eyeCentre(r.points, false);
	EXPECT_LT(eyeL.x, eyeR.x);
	EXPECT_LT(eyeL.y, face.y + face.height * 0.55f);
	EXPECT_GT(r.points[common::lm::kMouthInnerTop].y, face.y + face.height * 0.55f);
	const float iod = common::interOcularDistance(r.points);
	EXPECT_GT(iod, 0.3f * face.width);
	EXPECT_LT(iod, 0.6f * face.width);
	/* Sub-pixel landmarks: dlib's own output would be all integers. */
	int fractional = 0;
	for (std::size_t i = 0; i < common::kDlibPointCount; ++i)
		fractional += r.points[i].x != std::round(r.points[i].x);
	EXPECT_GT(fractional, 30);
	/* Iris points lie inside their eye's box. */
	for (int eye = 0; eye < 2; ++eye) {
		const std::size_t first = eye == 0 ? 36 : 42;
		std::vector<cv::Point2f> contour(r.points.begin() + first, r.points.begin() + first + 6);
		const cv::Rect2f box = cv::boundingRect(contour);
		const Point iris = r.points[eye == 0 ? common::kIrisLeft : common::kIrisRight];
		EXPECT_TRUE(cv::Rect2f(box.x - 1, box.y - 1, box.width + 2, box.height + 2).contains(iris))
			<< "eye " << eye << " iris " << iris;
	}
	/* The predictor's box overlaps the known face. */
	EXPECT_GT((r.faceBox & face).area(), 0.5 * face.area());

	/* Same frame again: tracked, no detector, nearly the same landmarks. */
	const AnalysisResult again = tracker_->analyze(img);
	ASSERT_TRUE(again.faceFound);
	EXPECT_FALSE(again.detectorRan);
	EXPECT_LT(meanErrorIod(again.points, r.points), 0.03);
}

/* The float cascade must be dlib's own predictor before its rounding to integers. */
TEST_F(DlibFaceAnalyzerTest, SubPixelLandmarksRoundToDlibs)
{
	const cv::Mat img = cv::imread(test::kAstronautPath, cv::IMREAD_COLOR);
	if (img.empty())
		GTEST_SKIP() << "no astronaut image";
	const AnalysisResult r = tracker_->analyze(img);
	ASSERT_TRUE(r.faceFound);

	dlib::shape_predictor sp;
	dlib::deserialize(DlibAnalyzerConfig{}.modelPath) >> sp;
	cv::Mat grey;
	cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
	const dlib::rectangle rect(r.faceBox.x, r.faceBox.y, r.faceBox.x + r.faceBox.width - 1,
				   r.faceBox.y + r.faceBox.height - 1);
	const dlib::full_object_detection shape = sp(dlib::cv_image<unsigned char>(grey), rect);
	ASSERT_EQ(shape.num_parts(), common::kDlibPointCount);
	for (std::size_t i = 0; i < common::kDlibPointCount; ++i) {
		EXPECT_LE(std::abs(r.points[i].x - shape.part(i).x()), 0.5f + 1e-3f) << i;
		EXPECT_LE(std::abs(r.points[i].y - shape.part(i).y()), 0.5f + 1e-3f) << i;
	}
}

TEST_F(DlibFaceAnalyzerTest, NoFaceInBlankOrNoise)
{
	cv::Mat blank(480, 512, CV_8UC3, cv::Scalar(128, 128, 128));
	AnalysisResult r = tracker_->analyze(blank);
	EXPECT_FALSE(r.faceFound);
	EXPECT_TRUE(r.detectorRan);

	cv::Mat noise(512, 512, CV_8UC3);
	cv::RNG rng(7);
	rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
	r = tracker_->analyze(noise);
	EXPECT_FALSE(r.faceFound);

	EXPECT_FALSE(tracker_->analyze(cv::Mat()).faceFound);
	EXPECT_FALSE(tracker_->analyze(cv::Mat(64, 64, CV_32FC1, cv::Scalar(0))).faceFound);
}

TEST_F(DlibFaceAnalyzerTest, TrackingAgreesWithDetection)
{
	const auto clip = test::sharedClip("talk_d0.mp4");
	if (!std::filesystem::exists(clip))
		GTEST_SKIP() << "no shared clip " << clip;
	auto src = openFileSource(clip.string());
	ASSERT_TRUE(src.ok()) << src.error();

	Frame f;
	int frames = 0, detections = 0;
	double sum = 0, worst = 0;
	while ((*src)->read(f) == ReadStatus::Ok) {
		const AnalysisResult tracked = tracker_->analyze(f.bgr);
		const AnalysisResult detected = detector_->analyze(f.bgr);
		ASSERT_TRUE(detected.faceFound) << "frame " << f.index;
		ASSERT_TRUE(tracked.faceFound) << "frame " << f.index;
		ASSERT_TRUE(detected.detectorRan);
		detections += tracked.detectorRan;
		const double e = meanErrorIod(tracked.points, detected.points);
		sum += e;
		worst = std::max(worst, e);
		++frames;
	}
	ASSERT_EQ(frames, 78);
	const double mean = sum / frames;
	RecordProperty("mean_error_iod", std::to_string(mean));
	EXPECT_LT(mean, 0.03) << "mean tracked-vs-detected error " << mean << " IOD";
	EXPECT_LT(worst, 0.08) << "worst " << worst << " IOD";
	/* Tracking means the detector runs at the start and not on every frame. */
	EXPECT_LE(detections, frames / 5);
	std::printf("tracking vs detection on talk_d0: mean %.4f IOD, worst %.4f IOD, %d detections in %d frames\n",
		    mean, worst, detections, frames);
}

/* The astronaut's face scaled up to clip size (~180 px) with its centre at (256 + dx, 230 + dy). */
cv::Mat astronautFrame(const cv::Mat &img, float dx, float dy = 0)
{
	constexpr float kScale = 2.0f;
	const cv::Matx23f m(kScale, 0, 256 + dx - kScale * 223, 0, kScale, 230 + dy - kScale * 127);
	cv::Mat out;
	cv::warpAffine(img, out, m, cv::Size(512, 512), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(90, 90, 90));
	return out;
}

/* A face that vanishes between two frames (a cut, a hand) gives no ghost shape at once. */
TEST_F(DlibFaceAnalyzerTest, VanishedFaceIsLostAtOnce)
{
	const cv::Mat img = cv::imread(test::kAstronautPath, cv::IMREAD_COLOR);
	if (img.empty())
		GTEST_SKIP() << "no astronaut image";
	const cv::Mat face = astronautFrame(img, 0);
	ASSERT_TRUE(tracker_->analyze(face).faceFound);
	ASSERT_TRUE(tracker_->analyze(face).faceFound);

	cv::Mat wall(512, 512, CV_8UC3, cv::Scalar(150, 160, 170));
	cv::GaussianBlur(astronautFrame(img, 0), wall, cv::Size(0, 0), 40);
	EXPECT_FALSE(tracker_->analyze(wall).faceFound);
	EXPECT_FALSE(tracker_->analyze(wall).faceFound);
	const AnalysisResult back = tracker_->analyze(face);
	EXPECT_TRUE(back.faceFound);
	EXPECT_TRUE(back.detectorRan);
}

/* A face that jumps across the frame is found where it went, not fitted where it was. */
TEST_F(DlibFaceAnalyzerTest, JumpedFaceIsReDetected)
{
	const cv::Mat img = cv::imread(test::kAstronautPath, cv::IMREAD_COLOR);
	if (img.empty())
		GTEST_SKIP() << "no astronaut image";
	const AnalysisResult before = tracker_->analyze(astronautFrame(img, -90, -40));
	ASSERT_TRUE(before.faceFound);
	ASSERT_TRUE(tracker_->analyze(astronautFrame(img, -90, -40)).faceFound);

	const AnalysisResult after = tracker_->analyze(astronautFrame(img, 100, 60));
	ASSERT_TRUE(after.faceFound);
	EXPECT_TRUE(after.detectorRan);
	const float iod = common::interOcularDistance(before.points);
	const Point moved = common::eyeCentre(after.points, true) - common::eyeCentre(before.points, true);
	EXPECT_NEAR(moved.x, 190.0f, 0.1f * iod);
	EXPECT_NEAR(moved.y, 100.0f, 0.1f * iod);
}

/*
 * The astronaut's face scaled up to clip size (~180 px), then slid off the
 * left edge of a 512x512 frame and back. The face must be reported lost
 * while it is out (no ghost shape) and found again where it really is.
 */
TEST_F(DlibFaceAnalyzerTest, FaceLeavingFrameIsLostThenFound)
{
	const cv::Mat img = cv::imread(test::kAstronautPath, cv::IMREAD_COLOR);
	if (img.empty())
		GTEST_SKIP() << "no astronaut image";

	constexpr float kScale = 2.0f;
	/* Puts the face centre (223, 127) of the photo at (256 + dx, 230). */
	const auto frameAt = [&](float dx, cv::Mat &out, cv::Matx23f &m) {
		m = cv::Matx23f(kScale, 0, 256 + dx - kScale * 223, 0, kScale, 230 - kScale * 127);
		cv::warpAffine(img, out, m, cv::Size(512, 512), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
			       cv::Scalar(90, 90, 90));
	};

	std::vector<float> shifts;
	for (float dx = 0; dx >= -450; dx -= 18)
		shifts.push_back(dx);
	for (int i = 0; i < 3; ++i)
		shifts.push_back(-450);
	for (float dx = -450; dx <= 0; dx += 18)
		shifts.push_back(dx);

	cv::Mat frame;
	cv::Matx23f m;
	frameAt(0, frame, m);
	const AnalysisResult reference = tracker_->analyze(frame);
	ASSERT_TRUE(reference.faceFound);
	const float iod = common::interOcularDistance(reference.points);
	tracker_->reset();

	bool lost = false, refound = false;
	for (std::size_t k = 0; k < shifts.size(); ++k) {
		const float dx = shifts[k];
		frameAt(dx, frame, m);
		const AnalysisResult r = tracker_->analyze(frame);
		/* The face centre is at 256 + dx; it is ~180 px wide. */
		const bool mostlyIn = 256 + dx - 40 > 0;
		const bool fullyOut = 256 + dx + 90 < 0;
		if (fullyOut) {
			EXPECT_FALSE(r.faceFound) << "ghost face at dx " << dx;
		}
		if (mostlyIn && k + 1 < shifts.size() / 2) {
			EXPECT_TRUE(r.faceFound) << "face missed at dx " << dx;
		}
		if (r.faceFound) {
			/* Where it is found, it is the real face: eyes where the shift put them. */
			const Point expected = common::eyeCentre(reference.points, true) + Point(dx, 0);
			EXPECT_LT(std::hypot(common::eyeCentre(r.points, true).x - expected.x,
					     common::eyeCentre(r.points, true).y - expected.y),
				  0.25f * iod)
				<< "dx " << dx;
		}
		if (!r.faceFound && fullyOut)
			lost = true;
		if (lost && r.faceFound && dx == 0)
			refound = true;
	}
	EXPECT_TRUE(lost);
	EXPECT_TRUE(refound);
}

} /* namespace */
} /* namespace facewire::sender */
