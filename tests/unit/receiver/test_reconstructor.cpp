/* SPDX-License-Identifier: MIT */
/* Reconstructor: identity render, known similarity, CANDIDE-3 mode, bad input. */
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facewire/common/similarity_transform.h"
#include "facewire/receiver/reconstructor.h"
#include "face_fixtures.h"

using namespace facewire;
using common::FeatureVector;
using common::Point;
using test::clipFace;
using test::syntheticTexture;

namespace {

double psnrIn(const cv::Mat &a, const cv::Mat &b, cv::Rect r)
{
	r &= cv::Rect(0, 0, a.cols, a.rows);
	return cv::PSNR(a(r), b(r));
}

std::string candidePath()
{
	return FACEWIRE_SHARED_DIR "/models/candide3.wfm";
}

struct Moved {
	cv::Mat image;
	FeatureVector fv;
};

Moved applySimilarity(const cv::Mat &img, const FeatureVector &fv, const common::SimilarityTransform &s)
{
	Moved m;
	const cv::Matx23f M(s.a, -s.b, s.tx, s.b, s.a, s.ty);
	cv::warpAffine(img, m.image, M, img.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
	for (std::size_t i = 0; i < fv.size(); ++i)
		m.fv[i] = s.apply(fv[i]);
	return m;
}

/* A small head motion about the face centre: 4 degrees, 5% larger, shifted. */
common::SimilarityTransform headMotion(const FeatureVector &fv)
{
	const cv::Rect2f box = common::landmarkBox(fv);
	const Point c(box.x + box.width / 2, box.y + box.height / 2);
	const auto about = common::SimilarityTransform::fromParams(1.05f, 0.07f, { 0, 0 });
	const Point rc = about.apply(c);
	return { about.a, about.b, c.x - rc.x + 6.0f, c.y - rc.y - 4.0f };
}

} /* namespace */

TEST(Reconstructor, IdentityRendersBase)
{
	const cv::Mat base = syntheticTexture({ 512, 512 });
	const FeatureVector fv = clipFace();
	auto rec = receiver::Reconstructor::create({}, base, fv);
	ASSERT_TRUE(rec) << rec.error();
	cv::Mat out;
	(*rec)->render(fv, out);
	ASSERT_EQ(out.size(), base.size());
	ASSERT_EQ(out.type(), base.type());
	EXPECT_LE(cv::norm(out, base, cv::NORM_INF), 1.0);
}

TEST(Reconstructor, KnownSimilarityMatchesInsideFace)
{
	const cv::Mat base = syntheticTexture({ 512, 512 });
	const FeatureVector fv = clipFace();
	auto rec = receiver::Reconstructor::create({}, base, fv);
	ASSERT_TRUE(rec);
	const Moved moved = applySimilarity(base, fv, headMotion(fv));
	cv::Mat out;
	(*rec)->render(moved.fv, out);
	const cv::Rect box = common::landmarkBox(moved.fv);
	const double psnr = psnrIn(out, moved.image, box);
	const double still = psnrIn(base, moved.image, box);
	RecordProperty("psnr_face_box", std::to_string(psnr));
	std::printf("builtin similarity: face-box PSNR %.2f dB (repeating base: %.2f dB)\n", psnr, still);
	EXPECT_GT(psnr, 30.0);
	EXPECT_LT(still, psnr - 5.0);
	/* The adapted mesh has the base's topology and the new feature points. */
	EXPECT_EQ((*rec)->mesh().triangles.size(), (*rec)->baseMesh().triangles.size());
	EXPECT_NEAR((*rec)->mesh().vertices[30].x, moved.fv[30].x, 1e-3f);
}

TEST(Reconstructor, NonFiniteFeatureVectorRendersBase)
{
	const cv::Mat base = syntheticTexture({ 256, 256 });
	FeatureVector fv = clipFace();
	for (Point &p : fv)
		p *= 0.5f;
	auto rec = receiver::Reconstructor::create({}, base, fv);
	ASSERT_TRUE(rec);
	FeatureVector bad = fv;
	bad[3].y = std::nanf("");
	cv::Mat out;
	(*rec)->render(bad, out);
	EXPECT_LE(cv::norm(out, base, cv::NORM_INF), 1.0);
}

TEST(Reconstructor, RejectsBadInput)
{
	const FeatureVector fv = clipFace();
	EXPECT_FALSE(receiver::Reconstructor::create({}, cv::Mat(), fv));
	EXPECT_FALSE(receiver::Reconstructor::create({}, cv::Mat(512, 512, CV_8UC1, cv::Scalar(0)), fv));
	receiver::ReconstructorConfig config;
	config.mesh = receiver::MeshKind::Candide3;
	config.candidePath = "/nonexistent/candide3.wfm";
	auto rec = receiver::Reconstructor::create(config, syntheticTexture({ 512, 512 }), fv);
	ASSERT_FALSE(rec);
	EXPECT_NE(rec.error().find("cannot open"), std::string::npos) << rec.error();
}

TEST(Reconstructor, Candide3IdentityAndSimilarity)
{
	if (!std::filesystem::exists(candidePath()))
		GTEST_SKIP() << candidePath() << " absent";
	receiver::ReconstructorConfig config;
	config.mesh = receiver::MeshKind::Candide3;
	config.candidePath = candidePath();
	const cv::Mat base = syntheticTexture({ 512, 512 });
	const FeatureVector fv = clipFace();
	auto rec = receiver::Reconstructor::create(config, base, fv);
	ASSERT_TRUE(rec) << rec.error();
	cv::Mat out;
	(*rec)->render(fv, out);
	EXPECT_LE(cv::norm(out, base, cv::NORM_INF), 1.0);

	const Moved moved = applySimilarity(base, fv, headMotion(fv));
	(*rec)->render(moved.fv, out);
	const double psnr = psnrIn(out, moved.image, common::landmarkBox(moved.fv));
	std::printf("candide3 similarity: face-box PSNR %.2f dB\n", psnr);
	EXPECT_GT(psnr, 30.0);
}
