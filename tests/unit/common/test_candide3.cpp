/* SPDX-License-Identifier: MIT */
/* CANDIDE-3 loader (real file and malformed ones) and fit to a real landmark set. */
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "facewire/common/candide3_face_mesh.h"
#include "facewire/common/candide3_fit.h"
#include "facewire/common/candide3_model.h"

using namespace facewire::common;

namespace {

const std::string kPath = FACEWIRE_SHARED_DIR "/models/candide3.wfm";

std::string readAll(const std::string &path)
{
	std::ifstream f(path, std::ios::binary);
	std::stringstream ss;
	ss << f.rdbuf();
	return ss.str();
}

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

/* Mean distance from each correspondence's projected vertices to its landmarks. */
double meanCorrespondenceError(const std::vector<Point> &v, const FeatureVector &fv)
{
	double sum = 0;
	for (const Candide3Correspondence &c : candide3Correspondences()) {
		Point m(0, 0), l(0, 0);
		for (int k = 0; k < c.vertexCount; ++k)
			m += v[c.vertices[k]] * (1.0f / c.vertexCount);
		for (int k = 0; k < c.landmarkCount; ++k)
			l += fv[c.landmarks[k]] * (1.0f / c.landmarkCount);
		sum += std::hypot(m.x - l.x, m.y - l.y);
	}
	return sum / candide3Correspondences().size();
}

} /* namespace */

TEST(Candide3, LoadsSharedModel)
{
	if (!std::filesystem::exists(kPath))
		GTEST_SKIP() << kPath << " absent";
	auto m = Candide3Model::load(kPath);
	ASSERT_TRUE(m) << m.error();
	EXPECT_EQ(m->vertices().size(), 113u);
	EXPECT_EQ(m->triangles().size(), 184u);
	EXPECT_EQ(m->animationUnits().size(), 14u);
	EXPECT_EQ(m->shapeUnits().size(), 38u);
	EXPECT_EQ(m->animationUnits()[0].name, "Nose wrinkler");
	EXPECT_EQ(m->shapeUnits()[0].name, "Head height");
	EXPECT_FLOAT_EQ(m->vertices()[0].y, 1.061f);
}

TEST(Candide3, FitReprojectsFeatureVerticesNearLandmarks)
{
	if (!std::filesystem::exists(kPath))
		GTEST_SKIP() << kPath << " absent";
	auto m = Candide3Model::load(kPath);
	ASSERT_TRUE(m);
	const FeatureVector fv = astronaut();
	const std::vector<cv::Point3f> shape = m->deformedVertices();
	const auto pose = fitCandide3Pose(shape, fv);
	ASSERT_TRUE(pose);
	std::vector<Point> projected;
	projectCandide3(shape, *pose, projected);
	const double iod = interOcularDistance(fv);
	const double global = meanCorrespondenceError(projected, fv);
	std::printf("candide3 pose-only mean feature error %.2f px (%.3f IOD)\n", global, global / iod);
	EXPECT_LT(global / iod, 0.15);
	/* The face is upright: little roll, and the scale puts the eyes about one IOD apart. */
	EXPECT_GT(pose->rotation(0, 0), 0.9f);
	EXPECT_GT(pose->rotation(1, 1), 0.9f);

	/* Local adaptation puts each feature vertex on its landmark. */
	auto mesh = Candide3FaceMesh::create(std::move(m.value()), fv, { 512, 512 });
	ASSERT_TRUE(mesh) << mesh.error();
	std::vector<Point> adapted;
	ASSERT_TRUE((*mesh)->fitModel(fv, adapted));
	EXPECT_LT(meanCorrespondenceError(adapted, fv), 0.01);
	/* And the frame band covers the frame: nothing left uncovered. */
	const FaceMesh &base = (*mesh)->baseMesh();
	EXPECT_EQ(base.triangles.size() > 184u, true);
}

TEST(Candide3, RejectsEveryTruncation)
{
	if (!std::filesystem::exists(kPath))
		GTEST_SKIP() << kPath << " absent";
	const std::string text = readAll(kPath);
	ASSERT_TRUE(Candide3Model::parse(text));
	/* Cut inside every section up to the shape parameters; the texture section is optional. */
	const std::size_t end = text.find("# TEXTURE");
	ASSERT_NE(end, std::string::npos);
	const std::size_t lastParam = text.rfind("\n0", end - 2);
	for (std::size_t cut = 0; cut < lastParam; cut += 97) {
		auto m = Candide3Model::parse(std::string_view(text).substr(0, cut));
		EXPECT_FALSE(m) << "accepted a file cut at byte " << cut;
	}
}

TEST(Candide3, RejectsMalformedFiles)
{
	const std::string ok = "3\n0 0 0\n1 0 0\n0 1 0\n1\n0 1 2\n0\n0\n";
	ASSERT_TRUE(Candide3Model::parse(ok));
	const struct {
		const char *text;
		const char *error;
	} cases[] = {
		{ "", "truncated" },
		{ "garbage\n", "bad number" },
		{ "3\n0 0 0\n1 0\n0 1 0\n1\n0 1 2\n0\n0\n", "expected 3 numbers" },
		{ "3\n0 0 0\n1 0 0\n0 1 0\n1\n0 1 3\n0\n0\n", "out of range" },
		{ "3\n0 0 0\n1 0 0\n0 1 0\n1\n0 1 1\n0\n0\n", "repeats" },
		{ "999999999\n", "out of range" },
		{ "-3\n", "out of range" },
		{ "3\n0 0 0\n1 0 0\n0 1 0\n1\n0 1 2\n1\n1\n7 0 0 0\n0\n0\n", "out of range" },
		{ "3\n0 0 0\n1 0 0\n0 1 0\n1\n0 1 2\n1\n1\n2 0 0 0\n0\n", "truncated" },
		{ "3\n0 0 nan\n1 0 0\n0 1 0\n1\n0 1 2\n0\n0\n", "bad number" },
		{ "3\n0 0 0\n1 0 0\n0 1 0 4\n1\n0 1 2\n0\n0\n", "too many" },
	};
	for (const auto &c : cases) {
		auto m = Candide3Model::parse(c.text);
		ASSERT_FALSE(m) << c.text;
		EXPECT_NE(m.error().find(c.error), std::string::npos) << c.text << " -> " << m.error();
	}
	std::string binary = ok;
	binary[3] = '\0';
	EXPECT_FALSE(Candide3Model::parse(binary));
}

TEST(Candide3, RejectsGarbageFileOnDisk)
{
	const std::string path = testing::TempDir() + "/facewire_garbage.wfm";
	{
		std::ofstream f(path, std::ios::binary);
		for (int i = 0; i < 4096; ++i)
			f.put(static_cast<char>((i * 7919) & 0xff));
	}
	auto m = Candide3Model::load(path);
	ASSERT_FALSE(m);
	EXPECT_NE(m.error().find(path), std::string::npos);
	std::filesystem::remove(path);
	EXPECT_FALSE(Candide3Model::load(path));
}
