/* SPDX-License-Identifier: MIT */
/* The affine-pose study's pieces (docs/shape-model.md 3b): CANDIDE-3 depths and the 8-value pose. */
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "affine_pose_study.h"

using namespace facewire;
using common::FeatureVector;
using common::kFeaturePointCount;

namespace {

/* A rigid 3D point set (face-sized, not planar), seen under scaled orthography after yaw then pitch. */
struct RigidHead {
	std::array<double, kFeaturePointCount> x{}, y{}, z{};
	tools::PointDepth depth{};

	RigidHead()
	{
		for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
			x[i] = 50.0 * std::cos(0.7 * double(i)) * (1.0 + double(i % 3) * 0.3);
			y[i] = 60.0 * std::sin(1.3 * double(i)) * (1.0 + double(i % 5) * 0.15);
			z[i] = 0.012 * (x[i] * x[i] + 0.6 * y[i] * y[i]) - 20.0;
			depth[i] = static_cast<float>(z[i] * 0.37 + 5.0);	/* any scale and offset */
		}
	}

	FeatureVector view(double yawDeg, double pitchDeg, double scale = 1.3) const
	{
		const double yaw = yawDeg * M_PI / 180, pitch = pitchDeg * M_PI / 180;
		FeatureVector p;
		for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
			const double x1 = std::cos(yaw) * x[i] + std::sin(yaw) * z[i];
			const double z1 = -std::sin(yaw) * x[i] + std::cos(yaw) * z[i];
			const double y2 = std::cos(pitch) * y[i] - std::sin(pitch) * z1;
			p[i] = common::Point(static_cast<float>(256 + scale * x1), static_cast<float>(240 + scale * y2));
		}
		return p;
	}
};

double worstPx(const FeatureVector &a, const FeatureVector &b)
{
	double w = 0;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i)
		w = std::max(w, double(std::hypot(a[i].x - b[i].x, a[i].y - b[i].y)));
	return w;
}

} /* namespace */

TEST(AffinePoseStudy, ThePoseTurnsARigidHeadExactlyAndWithoutDepthItCannot)
{
	const RigidHead head;
	std::vector<FeatureVector> train = { head.view(0, 0), head.view(-8, 3), head.view(6, -4) };
	const auto model = tools::learnAffinePoseModel(train, head.depth, 0);
	ASSERT_TRUE(model.ok()) << model.error();
	const tools::PointDepth flat{};
	const auto control = tools::learnAffinePoseModel(train, flat, 0);
	ASSERT_TRUE(control.ok()) << control.error();
	for (const auto &[yaw, pitch] : { std::pair{ 25.0, 0.0 }, std::pair{ -20.0, 12.0 }, std::pair{ 0.0, -15.0 } }) {
		const FeatureVector seen = head.view(yaw, pitch, 1.1);
		const auto fit = tools::fitAffinePose(*model, seen);
		ASSERT_TRUE(fit.ok());
		EXPECT_LT(worstPx(tools::synthesiseAffinePose(*model, *fit), seen), 0.05) << yaw << " " << pitch;
		const auto flatFit = tools::fitAffinePose(*control, seen);
		ASSERT_TRUE(flatFit.ok());
		EXPECT_GT(worstPx(tools::synthesiseAffinePose(*control, *flatFit), seen), 1.0) << yaw << " " << pitch;
	}
}

TEST(AffinePoseStudy, LearnedModesAreOrthogonalToThePoseAndExplainAnExpression)
{
	/* One point group that moves on its own (a mouth opening), over a turning head. */
	const RigidHead head;
	std::vector<FeatureVector> train;
	for (int k = 0; k < 12; ++k) {
		FeatureVector p = head.view(-10.0 + 2.0 * k, 0);
		for (std::size_t i = 60; i < 68; ++i)
			p[i].y += static_cast<float>(3.0 * std::sin(0.9 * k) * (i < 64 ? -1 : 1));
		train.push_back(p);
	}
	const auto model = tools::learnAffinePoseModel(train, head.depth, 1);
	ASSERT_TRUE(model.ok()) << model.error();
	ASSERT_EQ(model->modes.size(), 1u);
	/* Orthogonal to the 8 pose directions at the identity pose: what the pose can do, the mode does not. */
	const common::ShapeVector &e = model->modes[0];
	for (int d = 0; d < 8; ++d) {
		double dot = 0, norm = 0;
		for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
			const double mx = model->mean[2 * i], my = model->mean[2 * i + 1], z = model->depth[i];
			const double dir[8][2] = { { mx, 0 }, { my, 0 }, { 0, mx }, { 0, my }, { z, 0 }, { 0, z }, { 1, 0 }, { 0, 1 } };
			dot += dir[d][0] * e[2 * i] + dir[d][1] * e[2 * i + 1];
			norm += dir[d][0] * dir[d][0] + dir[d][1] * dir[d][1];
		}
		EXPECT_LT(std::abs(dot) / std::sqrt(norm), 1e-4) << "direction " << d;
	}
	FeatureVector seen = head.view(14, 5);
	for (std::size_t i = 60; i < 68; ++i)
		seen[i].y += (i < 64 ? -2.0f : 2.0f);
	const auto fit = tools::fitAffinePose(*model, seen, 8);
	ASSERT_TRUE(fit.ok());
	EXPECT_LT(worstPx(tools::synthesiseAffinePose(*model, *fit), seen), 0.3);
	/* Without the mode the mouth is missed by about its opening. */
	const auto rigid = tools::learnAffinePoseModel(train, head.depth, 0);
	ASSERT_TRUE(rigid.ok());
	const auto rigidFit = tools::fitAffinePose(*rigid, seen);
	ASSERT_TRUE(rigidFit.ok());
	EXPECT_GT(worstPx(tools::synthesiseAffinePose(*rigid, *rigidFit), seen), 1.0);
}

TEST(AffinePoseStudy, Candide3DepthsPutTheNoseInFrontOfTheEars)
{
	const std::string path = FACEWIRE_SHARED_DIR "/models/candide3.wfm";
	if (!std::filesystem::exists(path))
		GTEST_SKIP() << path << " is absent";
	const auto m = common::Candide3Model::load(path);
	ASSERT_TRUE(m.ok()) << m.error();
	const auto depth = tools::candide3PointDepth(*m);
	ASSERT_TRUE(depth.ok()) << depth.error();
	for (float z : *depth)
		EXPECT_TRUE(std::isfinite(z));
	/* Image-oriented: larger is further from the camera. */
	EXPECT_LT((*depth)[30], (*depth)[0]);	/* nose tip, jaw at the ear */
	EXPECT_LT((*depth)[30], (*depth)[16]);
	EXPECT_LT((*depth)[30], (*depth)[36]);	/* nose tip, eye corner */
	/* An unnamed jaw point lies between its named neighbours. */
	EXPECT_GE((*depth)[1], std::min((*depth)[0], (*depth)[2]));
	EXPECT_LE((*depth)[1], std::max((*depth)[0], (*depth)[2]));
}
