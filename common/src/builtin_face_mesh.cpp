/* SPDX-License-Identifier: MIT */
/* The built-in face mesh: stored face triangulation, forehead rule and frame band. */
#include "facewire/common/builtin_face_mesh.h"

#include <cmath>

namespace facewire::common {

namespace {

/*
 * The canonical mean face: dlib landmarks of frame 0 of the six project clips,
 * each normalised to unit inter-ocular distance with the eye midpoint at the
 * origin, averaged, mirrored to symmetry, with the inner lips parted by 0.1
 * so the mouth opening has proper triangles. Irises at the eye centres.
 */
const FeatureVector kCanonical = {
	Point{ -1.0804f, 0.0325f },
	Point{ -1.0642f, 0.3140f },
	Point{ -1.0195f, 0.5914f },
	Point{ -0.9641f, 0.8644f },
	Point{ -0.8706f, 1.1199f },
	Point{ -0.7182f, 1.3486f },
	Point{ -0.5139f, 1.5375f },
	Point{ -0.2719f, 1.6839f },
	Point{ 0.0000f, 1.7266f },
	Point{ 0.2719f, 1.6839f },
	Point{ 0.5139f, 1.5375f },
	Point{ 0.7182f, 1.3486f },
	Point{ 0.8706f, 1.1199f },
	Point{ 0.9641f, 0.8644f },
	Point{ 1.0195f, 0.5914f },
	Point{ 1.0642f, 0.3140f },
	Point{ 1.0804f, 0.0325f },
	Point{ -0.9105f, -0.2511f },
	Point{ -0.7797f, -0.3886f },
	Point{ -0.5879f, -0.4398f },
	Point{ -0.3899f, -0.4158f },
	Point{ -0.2045f, -0.3291f },
	Point{ 0.2045f, -0.3291f },
	Point{ 0.3899f, -0.4158f },
	Point{ 0.5879f, -0.4398f },
	Point{ 0.7797f, -0.3886f },
	Point{ 0.9105f, -0.2511f },
	Point{ 0.0000f, -0.0506f },
	Point{ 0.0000f, 0.1503f },
	Point{ 0.0000f, 0.3468f },
	Point{ 0.0000f, 0.5460f },
	Point{ -0.2013f, 0.7015f },
	Point{ -0.1037f, 0.7391f },
	Point{ 0.0000f, 0.7690f },
	Point{ 0.1037f, 0.7391f },
	Point{ 0.2013f, 0.7015f },
	Point{ -0.6949f, -0.0010f },
	Point{ -0.5726f, -0.0814f },
	Point{ -0.4221f, -0.0750f },
	Point{ -0.2938f, 0.0332f },
	Point{ -0.4317f, 0.0635f },
	Point{ -0.5848f, 0.0607f },
	Point{ 0.2938f, 0.0332f },
	Point{ 0.4221f, -0.0750f },
	Point{ 0.5726f, -0.0814f },
	Point{ 0.6949f, -0.0010f },
	Point{ 0.5848f, 0.0607f },
	Point{ 0.4317f, 0.0635f },
	Point{ -0.3927f, 1.0908f },
	Point{ -0.2487f, 1.0102f },
	Point{ -0.1073f, 0.9613f },
	Point{ 0.0000f, 0.9954f },
	Point{ 0.1073f, 0.9613f },
	Point{ 0.2487f, 1.0102f },
	Point{ 0.3927f, 1.0908f },
	Point{ 0.2531f, 1.2068f },
	Point{ 0.1161f, 1.2585f },
	Point{ 0.0000f, 1.2694f },
	Point{ -0.1161f, 1.2585f },
	Point{ -0.2531f, 1.2068f },
	Point{ -0.3276f, 1.0936f },
	Point{ -0.1110f, 1.0356f },
	Point{ 0.0000f, 1.0451f },
	Point{ 0.1110f, 1.0356f },
	Point{ 0.3276f, 1.0936f },
	Point{ 0.1102f, 1.1458f },
	Point{ 0.0000f, 1.1574f },
	Point{ -0.1102f, 1.1458f },
	Point{ -0.5000f, -0.0000f },
	Point{ 0.5000f, -0.0000f },
};

/* Brows the forehead vertices stand above, in forehead vertex order. */
constexpr std::array<std::uint8_t, BuiltinFaceMesh::kForeheadCount> kForeheadBrows = { 17, 19, 21, 22, 24, 26 };

/*
 * Delaunay triangulation of kCanonical plus its forehead vertices (lift 1), with the
 * eye, outer mouth and inner mouth contours forced in as edges by flipping;
 * every triangle has positive signedArea() on the canonical layout.
 */
constexpr Triangle kFaceTriangles[] = {
	{ 0, 17, 36 },
	{ 0, 36, 1 },
	{ 0, 70, 17 },
	{ 1, 36, 41 },
	{ 1, 41, 2 },
	{ 2, 31, 3 },
	{ 2, 41, 31 },
	{ 3, 31, 48 },
	{ 3, 48, 4 },
	{ 4, 48, 5 },
	{ 5, 48, 6 },
	{ 6, 48, 59 },
	{ 6, 59, 7 },
	{ 7, 58, 8 },
	{ 7, 59, 58 },
	{ 8, 56, 9 },
	{ 8, 57, 56 },
	{ 8, 58, 57 },
	{ 9, 55, 10 },
	{ 9, 56, 55 },
	{ 10, 54, 11 },
	{ 10, 55, 54 },
	{ 11, 54, 12 },
	{ 12, 54, 13 },
	{ 13, 35, 14 },
	{ 13, 54, 35 },
	{ 14, 35, 46 },
	{ 14, 46, 15 },
	{ 15, 45, 16 },
	{ 15, 46, 45 },
	{ 16, 26, 75 },
	{ 16, 45, 26 },
	{ 17, 18, 37 },
	{ 17, 37, 36 },
	{ 17, 70, 18 },
	{ 18, 19, 37 },
	{ 18, 70, 19 },
	{ 19, 20, 37 },
	{ 19, 70, 71 },
	{ 19, 71, 20 },
	{ 20, 21, 38 },
	{ 20, 38, 37 },
	{ 20, 71, 72 },
	{ 20, 72, 21 },
	{ 21, 22, 27 },
	{ 21, 27, 39 },
	{ 21, 39, 38 },
	{ 21, 72, 73 },
	{ 21, 73, 22 },
	{ 22, 23, 43 },
	{ 22, 42, 27 },
	{ 22, 43, 42 },
	{ 22, 73, 23 },
	{ 23, 24, 44 },
	{ 23, 44, 43 },
	{ 23, 73, 74 },
	{ 23, 74, 24 },
	{ 24, 25, 44 },
	{ 24, 74, 75 },
	{ 24, 75, 25 },
	{ 25, 26, 44 },
	{ 25, 75, 26 },
	{ 26, 45, 44 },
	{ 27, 28, 39 },
	{ 27, 42, 28 },
	{ 28, 29, 39 },
	{ 28, 42, 29 },
	{ 29, 30, 31 },
	{ 29, 31, 40 },
	{ 29, 35, 30 },
	{ 29, 40, 39 },
	{ 29, 42, 47 },
	{ 29, 47, 35 },
	{ 30, 32, 31 },
	{ 30, 33, 32 },
	{ 30, 34, 33 },
	{ 30, 35, 34 },
	{ 31, 32, 50 },
	{ 31, 41, 40 },
	{ 31, 49, 48 },
	{ 31, 50, 49 },
	{ 32, 33, 50 },
	{ 33, 34, 52 },
	{ 33, 51, 50 },
	{ 33, 52, 51 },
	{ 34, 35, 52 },
	{ 35, 47, 46 },
	{ 35, 53, 52 },
	{ 35, 54, 53 },
	{ 36, 37, 41 },
	{ 37, 38, 68 },
	{ 37, 68, 41 },
	{ 38, 39, 40 },
	{ 38, 40, 68 },
	{ 40, 41, 68 },
	{ 42, 43, 47 },
	{ 43, 44, 69 },
	{ 43, 69, 47 },
	{ 44, 45, 46 },
	{ 44, 46, 69 },
	{ 46, 47, 69 },
	{ 48, 49, 60 },
	{ 48, 60, 59 },
	{ 49, 50, 61 },
	{ 49, 61, 60 },
	{ 50, 51, 61 },
	{ 51, 52, 63 },
	{ 51, 62, 61 },
	{ 51, 63, 62 },
	{ 52, 53, 63 },
	{ 53, 54, 64 },
	{ 53, 64, 63 },
	{ 54, 55, 64 },
	{ 55, 56, 65 },
	{ 55, 65, 64 },
	{ 56, 57, 66 },
	{ 56, 66, 65 },
	{ 57, 58, 66 },
	{ 58, 59, 67 },
	{ 58, 67, 66 },
	{ 59, 60, 67 },
	{ 60, 61, 67 },
	{ 61, 62, 67 },
	{ 62, 63, 65 },
	{ 62, 65, 66 },
	{ 62, 66, 67 },
	{ 63, 64, 65 },
};

/* Jaw from image left to right, then the forehead back from right to left. */
constexpr std::uint16_t kOutline[] = {
	0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16,
	75, 74, 73, 72, 71, 70,
};

bool finite(const FeatureVector &fv)
{
	for (const Point &p : fv) {
		if (!std::isfinite(p.x) || !std::isfinite(p.y))
			return false;
	}
	return true;
}

/* How much the forehead row drops towards the temples, per squared face unit. */
constexpr float kForeheadArch = 0.25f;

/* Below this inter-ocular distance there is no face to mesh. */
constexpr float kMinInterOcular = 4.0f;

} /* namespace */

std::span<const Triangle> BuiltinFaceMesh::faceTriangles()
{
	return kFaceTriangles;
}

const FeatureVector &BuiltinFaceMesh::canonicalLayout()
{
	return kCanonical;
}

std::span<const std::uint16_t> BuiltinFaceMesh::outline()
{
	return kOutline;
}

std::array<Point, BuiltinFaceMesh::kForeheadCount> BuiltinFaceMesh::foreheadVertices(const FeatureVector &fv,
										     float lift)
{
	const SimilarityTransform frame = faceFrameOf(fv);
	const SimilarityTransform toFace = frame.inverse();
	/* Eye line to nose base, in face units: a face height that mouth and brows do not change. */
	float h = toFace.apply(fv[33]).y;
	if (!(h > 0.2f))
		h = 0.77f;
	float browHeight = 0.0f;
	for (std::size_t i = lm::kBrowLeftFirst; i <= lm::kBrowRightLast; ++i)
		browHeight -= toFace.apply(fv[i]).y;
	browHeight /= static_cast<float>(lm::kBrowRightLast - lm::kBrowLeftFirst + 1);

	/*
	 * One arch above the brows (a parabola across the face) rather than each
	 * brow point lifted: the row stays convex, so the stored triangles never
	 * fold whatever the brows' own shape.
	 */
	const float top = browHeight + lift * h;
	std::array<Point, kForeheadCount> out;
	for (std::size_t i = 0; i < kForeheadCount; ++i) {
		const float x = toFace.apply(fv[kForeheadBrows[i]]).x;
		out[i] = frame.apply({ x, -(top - kForeheadArch * x * x) });
	}
	return out;
}

Result<std::unique_ptr<BuiltinFaceMesh>, std::string>
BuiltinFaceMesh::create(const FeatureVector &baseFv, cv::Size frame, const BuiltinMeshConfig &config)
{
	if (frame.width < 8 || frame.height < 8 || frame.width > 16384 || frame.height > 16384)
		return unexpected(std::string("frame size out of range"));
	if (!finite(baseFv))
		return unexpected(std::string("base feature vector is not finite"));
	const float iod = interOcularDistance(baseFv);
	if (!(iod >= kMinInterOcular))
		return unexpected(std::string("base face too small (inter-ocular distance < 4 px)"));

	std::unique_ptr<BuiltinFaceMesh> mesh(new BuiltinFaceMesh());
	mesh->config_ = config;
	mesh->baseFv_ = baseFv;
	FaceMesh &m = mesh->base_;
	m.vertices.assign(baseFv.begin(), baseFv.end());
	const auto forehead = foreheadVertices(baseFv, config.foreheadLift);
	m.vertices.insert(m.vertices.end(), forehead.begin(), forehead.end());
	m.triangles.assign(std::begin(kFaceTriangles), std::end(kFaceTriangles));
	mesh->band_ = appendFrameBand(m, kOutline, faceFrameOf(baseFv), frame, config.band);
	mesh->forehead_ = ResidualInterpolator(std::span<const Point>(baseFv), forehead,
					       config.foreheadFalloff * iod);
	return mesh;
}

void BuiltinFaceMesh::adapt(const FeatureVector &fv, std::vector<Point> &vertices) const
{
	vertices.resize(base_.vertices.size());
	const SimilarityTransform global = globalAdaptation(baseFv_, fv).value_or(SimilarityTransform{});

	std::array<Point, kFeaturePointCount> residuals;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		vertices[i] = fv[i];
		residuals[i] = fv[i] - global.apply(baseFv_[i]);
	}
	for (std::size_t i = 0; i < kForeheadCount; ++i) {
		const std::size_t v = kForeheadFirst + i;
		vertices[v] = global.apply(base_.vertices[v]) + forehead_.residual(i, residuals);
	}
	adaptFrameBand(band_, base_.vertices, global, config_.ringFollow, vertices);
}

} /* namespace facewire::common */
