/* SPDX-License-Identifier: MIT */
/* Built-in mesh topology, rasteriser fill rule, warper and adaptation. */
#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "facewire/common/builtin_face_mesh.h"
#include "facewire/common/mesh_adaptation.h"
#include "facewire/common/mesh_rasteriser.h"
#include "facewire/common/mesh_warper.h"

using namespace facewire::common;

namespace {

/* dlib 68 points of skimage's astronaut.png (512x512), irises at the eye centres. */
FeatureVector astronaut()
{
	static const int kPts[68][2] = {
		{ 180, 104 }, { 180, 116 }, { 181, 127 }, { 182, 139 }, { 185, 150 }, { 191, 161 },
		{ 200, 169 }, { 210, 176 }, { 221, 178 }, { 233, 177 }, { 244, 171 }, { 254, 163 },
		{ 261, 154 }, { 265, 143 }, { 268, 131 }, { 270, 120 }, { 272, 108 }, { 187, 93 },
		{ 192, 88 }, { 200, 87 }, { 208, 89 }, { 216, 92 }, { 236, 93 }, { 244, 90 },
		{ 252, 90 }, { 260, 92 }, { 265, 98 }, { 226, 102 }, { 225, 111 }, { 225, 119 },
		{ 225, 127 }, { 214, 131 }, { 219, 133 }, { 224, 134 }, { 229, 133 }, { 234, 132 },
		{ 195, 101 }, { 200, 98 }, { 207, 98 }, { 212, 104 }, { 206, 104 }, { 200, 104 },
		{ 238, 105 }, { 243, 101 }, { 250, 101 }, { 255, 104 }, { 250, 106 }, { 244, 106 },
		{ 201, 139 }, { 209, 139 }, { 218, 139 }, { 224, 141 }, { 230, 140 }, { 237, 140 },
		{ 245, 141 }, { 237, 151 }, { 229, 155 }, { 222, 156 }, { 216, 155 }, { 208, 150 },
		{ 204, 141 }, { 218, 143 }, { 223, 144 }, { 229, 143 }, { 242, 142 }, { 229, 150 },
		{ 223, 151 }, { 217, 150 },
	};
	FeatureVector fv;
	for (int i = 0; i < 68; ++i)
		fv[i] = Point(kPts[i][0], kPts[i][1]);
	fv[kIrisLeft] = eyeCentre(fv, true);
	fv[kIrisRight] = eyeCentre(fv, false);
	return fv;
}

/* The canonical face placed in a frame: IOD iod pixels, eye midpoint at centre. */
FeatureVector canonicalIn(Point centre, float iod)
{
	FeatureVector fv = BuiltinFaceMesh::canonicalLayout();
	for (Point &p : fv)
		p = centre + p * iod;
	return fv;
}

void expectCoversOnce(const FaceMesh &mesh, cv::Size size)
{
	const cv::Mat count = coverageCount(size, mesh.vertices, mesh.triangles);
	double lo, hi;
	cv::minMaxLoc(count, &lo, &hi);
	EXPECT_EQ(lo, 1.0) << cv::countNonZero(count == 0) << " pixels uncovered";
	EXPECT_EQ(hi, 1.0) << cv::countNonZero(count > 1) << " pixels covered twice";
}

} /* namespace */

TEST(BuiltinMesh, CanonicalTrianglesProperAndAllVerticesUsed)
{
	const FeatureVector canon = BuiltinFaceMesh::canonicalLayout();
	const auto forehead = BuiltinFaceMesh::foreheadVertices(canon, 1.0f);
	std::vector<Point> v(canon.begin(), canon.end());
	v.insert(v.end(), forehead.begin(), forehead.end());
	std::set<int> used;
	for (const Triangle &t : BuiltinFaceMesh::faceTriangles()) {
		for (int k = 0; k < 3; ++k) {
			ASSERT_LT(t[k], BuiltinFaceMesh::kFaceVertexCount);
			used.insert(t[k]);
		}
		/* Units are IODs: 0.001 is a triangle of about 3 px^2 at 100 px IOD. */
		EXPECT_GT(signedArea(v[t[0]], v[t[1]], v[t[2]]) / 2, 1e-3f)
			<< t[0] << " " << t[1] << " " << t[2];
	}
	EXPECT_EQ(used.size(), BuiltinFaceMesh::kFaceVertexCount);
}

TEST(BuiltinMesh, EyeAndMouthOpeningsAreTriangulated)
{
	/* Some triangle must lie inside each eye contour and the inner mouth. */
	const auto inside = [](int first, int last, int extra) {
		for (const Triangle &t : BuiltinFaceMesh::faceTriangles()) {
			bool all = true;
			for (int k = 0; k < 3; ++k)
				all = all && ((t[k] >= first && t[k] <= last) || t[k] == extra);
			if (all)
				return true;
		}
		return false;
	};
	EXPECT_TRUE(inside(36, 41, kIrisLeft));
	EXPECT_TRUE(inside(42, 47, kIrisRight));
	EXPECT_TRUE(inside(60, 67, -1));
}

TEST(BuiltinMesh, CoversEveryPixelOnceOnBaseLayouts)
{
	const cv::Size size(512, 512);
	for (const FeatureVector &fv : { canonicalIn({ 256, 230 }, 100), canonicalIn({ 180, 300 }, 60), astronaut() }) {
		auto mesh = BuiltinFaceMesh::create(fv, size);
		ASSERT_TRUE(mesh) << mesh.error();
		const FaceMesh &m = (*mesh)->baseMesh();
		std::vector<int> use(m.vertices.size(), 0);
		for (const Triangle &t : m.triangles) {
			for (int k = 0; k < 3; ++k)
				++use[t[k]];
			EXPECT_GT(signedArea(m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]), 0.0f)
				<< t[0] << " " << t[1] << " " << t[2];
		}
		EXPECT_EQ(std::count(use.begin(), use.end(), 0), 0);
		expectCoversOnce(m, size);
	}
}

TEST(BuiltinMesh, IdentityAdaptationKeepsBase)
{
	const FeatureVector fv = astronaut();
	auto mesh = BuiltinFaceMesh::create(fv, { 512, 512 });
	ASSERT_TRUE(mesh);
	std::vector<Point> v;
	(*mesh)->adapt(fv, v);
	const auto &base = (*mesh)->baseMesh().vertices;
	ASSERT_EQ(v.size(), base.size());
	for (std::size_t i = 0; i < v.size(); ++i) {
		EXPECT_NEAR(v[i].x, base[i].x, 1e-3f) << i;
		EXPECT_NEAR(v[i].y, base[i].y, 1e-3f) << i;
	}
}

TEST(BuiltinMesh, ForeheadFollowsHeadMotion)
{
	const FeatureVector fv = astronaut();
	BuiltinMeshConfig config;
	config.ringFollow = 0.5f;
	auto mesh = BuiltinFaceMesh::create(fv, { 512, 512 }, config);
	ASSERT_TRUE(mesh);
	const SimilarityTransform move = SimilarityTransform::fromParams(1.0f, 0.0f, { 10.0f, 5.0f });
	FeatureVector moved;
	for (std::size_t i = 0; i < fv.size(); ++i)
		moved[i] = move.apply(fv[i]);
	std::vector<Point> v;
	(*mesh)->adapt(moved, v);
	const auto &base = (*mesh)->baseMesh().vertices;
	for (std::size_t i = BuiltinFaceMesh::kForeheadFirst; i < BuiltinFaceMesh::kFaceVertexCount; ++i) {
		EXPECT_NEAR(v[i].x - base[i].x, 10.0f, 1e-2f);
		EXPECT_NEAR(v[i].y - base[i].y, 5.0f, 1e-2f);
	}
	/* The ring moves part of the way; the border not at all. */
	const FrameBand &band = (*mesh)->band();
	const float dx = v[band.ringFirst + 3].x - base[band.ringFirst + 3].x;
	EXPECT_GT(dx, 1.0f);
	EXPECT_LT(dx, 10.0f);
	EXPECT_EQ(v[band.borderFirst].x, base[band.borderFirst].x);
}

TEST(BuiltinMesh, RejectsBadBase)
{
	FeatureVector tiny{};
	EXPECT_FALSE(BuiltinFaceMesh::create(tiny, { 512, 512 }));
	FeatureVector nan = astronaut();
	nan[5].x = std::nanf("");
	EXPECT_FALSE(BuiltinFaceMesh::create(nan, { 512, 512 }));
}

TEST(Rasteriser, SharedEdgesCoverEachPixelOnce)
{
	/* A fan of triangles around an off-grid centre, with vertices on and off pixel centres. */
	std::mt19937 rng(11);
	std::uniform_real_distribution<float> jitter(-0.5f, 0.5f);
	for (int trial = 0; trial < 20; ++trial) {
		const cv::Size size(64, 48);
		std::vector<Point> v{ { 31.3f + jitter(rng), 22.0f + (trial % 2 ? 0.0f : jitter(rng)) } };
		/* A rectangle boundary on pixel edges, so the fan must cover every pixel. */
		const std::vector<Point> ring{ { -0.5f, -0.5f }, { 20.0f, -0.5f }, { 63.5f, -0.5f }, { 63.5f, 30.0f },
					       { 63.5f, 47.5f }, { 31.0f, 47.5f }, { -0.5f, 47.5f }, { -0.5f, 12.0f } };
		v.insert(v.end(), ring.begin(), ring.end());
		if (trial % 3 == 0)
			v[2] = Point(20.0f + jitter(rng), -0.5f);
		std::vector<Triangle> tris;
		for (std::uint16_t k = 0; k < ring.size(); ++k)
			tris.push_back({ 0, static_cast<std::uint16_t>(1 + k),
					 static_cast<std::uint16_t>(1 + (k + 1) % ring.size()) });
		const cv::Mat count = coverageCount(size, v, tris);
		EXPECT_EQ(cv::countNonZero(count != 1), 0) << "trial " << trial;
	}
}

TEST(Rasteriser, TopLeftRuleOnIntegerEdges)
{
	/* Square 0..4 split on its diagonal; the square's own right and bottom edges are exclusive. */
	const std::vector<Point> v{ { 0, 0 }, { 4, 0 }, { 4, 4 }, { 0, 4 } };
	const std::vector<Triangle> tris{ { 0, 1, 2 }, { 0, 2, 3 } };
	const cv::Mat count = coverageCount({ 8, 8 }, v, tris);
	EXPECT_EQ(cv::countNonZero(count), 16);
	EXPECT_EQ(cv::countNonZero(count > 1), 0);
	EXPECT_EQ(count.at<std::uint16_t>(0, 0), 1);
	EXPECT_EQ(count.at<std::uint16_t>(3, 3), 1);
	EXPECT_EQ(count.at<std::uint16_t>(4, 4), 0);
	EXPECT_EQ(count.at<std::uint16_t>(0, 4), 0);
}

TEST(Rasteriser, DegenerateTriangleCoversNothing)
{
	int rows = 0;
	rasteriseTriangle({ 1, 1 }, { 5, 5 }, { 9, 9 }, { 16, 16 }, [&](int, int, int) { ++rows; });
	EXPECT_EQ(rows, 0);
}

TEST(MeshWarper, IdentityMapCopiesExactly)
{
	const FeatureVector fv = astronaut();
	auto mesh = BuiltinFaceMesh::create(fv, { 512, 512 });
	ASSERT_TRUE(mesh);
	cv::Mat tex(512, 512, CV_8UC3);
	cv::randu(tex, 0, 255);
	MeshWarper warper({ 512, 512 });
	const FaceMesh &m = (*mesh)->baseMesh();
	warper.buildMap(m.vertices, m.vertices, m.triangles);
	cv::Mat out;
	warper.remap(tex, out);
	EXPECT_EQ(cv::norm(out, tex, cv::NORM_INF), 0.0);
}

TEST(MeshWarper, AffineTriangleMatchesAnalyticMap)
{
	/* Two triangles covering the frame; the texture layout is the output shifted by (2.25, -1.5). */
	const cv::Size size(32, 32);
	const std::vector<Point> out{ { -0.5f, -0.5f }, { 31.5f, -0.5f }, { 31.5f, 31.5f }, { -0.5f, 31.5f } };
	std::vector<Point> tex = out;
	for (Point &p : tex)
		p += Point(2.25f, -1.5f);
	const std::vector<Triangle> tris{ { 0, 1, 2 }, { 0, 2, 3 } };
	MeshWarper warper(size);
	warper.buildMap(out, tex, tris);
	const cv::Vec2s m = warper.mapIntegers().at<cv::Vec2s>(10, 10);
	const std::uint16_t f = warper.mapFractions().at<std::uint16_t>(10, 10);
	EXPECT_EQ(m[0], 12);
	EXPECT_EQ(m[1], 8);
	EXPECT_EQ(f & 31, 8);		/* 0.25 * 32 */
	EXPECT_EQ(f >> 5, 16);		/* 0.5 * 32 */
}

TEST(ResidualInterpolator, CoincidentAnchorWinsAndFarFades)
{
	const std::vector<Point> anchors{ { 0, 0 }, { 100, 0 } };
	const std::vector<Point> targets{ { 0, 0 }, { 50, 0 }, { 1000, 0 } };
	const ResidualInterpolator interp(anchors, targets, 20.0f, 2);
	const std::vector<Point> residuals{ { 4, 0 }, { 0, 8 } };
	const Point a = interp.residual(0, residuals);
	EXPECT_NEAR(a.x, 4.0f, 1e-3f);
	EXPECT_NEAR(a.y, 0.0f, 1e-3f);
	const Point mid = interp.residual(1, residuals);
	EXPECT_NEAR(mid.x / mid.y, 0.5f, 1e-3f);
	EXPECT_LT(std::hypot(interp.residual(2, residuals).x, interp.residual(2, residuals).y), 0.01f);
}
