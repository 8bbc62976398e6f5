/* SPDX-License-Identifier: MIT */
/* dlib <-> CANDIDE-3 correspondences and the weak-perspective least-squares pose fit. */
#include "facewire/common/candide3_fit.h"

#include <cmath>

#include <opencv2/core.hpp>

namespace facewire::common {

namespace {

constexpr Candide3Correspondence one(std::uint8_t landmark, std::uint8_t vertex)
{
	return { 1, { landmark, 0 }, 1, { vertex, 0, 0, 0 } };
}

/*
 * CANDIDE-3 "left" is the subject's left: +x in the model, image right when
 * the face looks at the camera. dlib's image-left features (the subject's
 * right) therefore map to the model's "right" vertices. FP numbers are from
 * Appendix B of the report; where the report's description and the file's
 * coordinates disagree (lip vertices 79-86), the coordinates decide and the
 * entry says so.
 */
constexpr Candide3Correspondence kTable[] = {
	/* Jaw. */
	one(0, 62),	/* FP 10.10 upper contact point between right ear and face */
	one(2, 61),	/* FP 10.7 lower contact point between right ear and face */
	one(5, 63),	/* FP 2.14 right corner of jaw bone */
	one(7, 65),	/* FP 2.12 chin right corner */
	one(8, 10),	/* FP 2.1 bottom of the chin */
	one(9, 32),	/* FP 2.11 chin left corner */
	one(11, 30),	/* FP 2.13 left corner of jaw bone */
	one(14, 28),	/* FP 10.8 inner contact point between left ear and face */
	one(16, 29),	/* FP 10.9 upper contact point between left ear and face */
	/* Brows. */
	one(17, 48),	/* FP 4.6 outer corner of right eyebrow */
	one(19, 49),	/* FP 4.4 uppermost point of the right eyebrow */
	one(21, 50),	/* FP 4.2 inner corner of right eyebrow */
	one(22, 17),	/* FP 4.1 inner corner of left eyebrow */
	one(24, 16),	/* FP 4.3 uppermost point of the left eyebrow */
	one(26, 15),	/* FP 4.5 outer corner of left eyebrow */
	/* Nose. */
	{ 1, { 27, 0 }, 2, { 77, 78, 0, 0 } },	/* FP 9.7 / 9.6 upper edges of nose bone */
	one(28, 94),	/* FP 9.12 middle lower edge of nose bone */
	one(30, 5),	/* FP 9.3 nose tip */
	one(31, 59),	/* FP 9.2 right nostril border */
	one(32, 112),	/* FP 9.4 bottom right edge of nose */
	one(33, 6),	/* FP 9.15 bottom middle edge of nose */
	one(34, 111),	/* FP 9.5 bottom left edge of nose */
	one(35, 26),	/* FP 9.1 left nostril outer border */
	/* Image-left eye (the subject's right). */
	one(36, 53),	/* FP 3.12 outer corner of right eye */
	{ 2, { 37, 38 }, 1, { 54, 0, 0, 0 } },	/* FP 3.2 centre of upper inner right eyelid */
	one(39, 56),	/* FP 3.8 inner corner of right eye */
	{ 2, { 40, 41 }, 1, { 55, 0, 0, 0 } },	/* FP 3.4 centre of lower inner right eyelid */
	/* Image-right eye (the subject's left). */
	one(42, 23),	/* FP 3.11 inner corner of left eye */
	{ 2, { 43, 44 }, 1, { 21, 0, 0, 0 } },	/* FP 3.1 centre of upper inner left eyelid */
	one(45, 20),	/* FP 3.7 outer corner of left eye */
	{ 2, { 46, 47 }, 1, { 22, 0, 0, 0 } },	/* FP 3.3 centre of lower inner left eyelid */
	/* Outer lips. */
	one(48, 64),	/* FP 8.4 right corner of outer lip contour */
	one(49, 80),	/* FP 8.6 (vertex 80 lies at -x: between 8.4 and 8.1 by coordinates) */
	one(50, 66),	/* FP 8.9 uppermost point of right outer lip contour */
	one(51, 7),	/* FP 8.1 middle point of outer upper lip contour */
	one(52, 33),	/* FP 8.10 uppermost point of left outer lip contour */
	one(53, 79),	/* FP 8.5 (vertex 79 lies at +x: between 8.3 and 8.1 by coordinates) */
	one(54, 31),	/* FP 8.3 left corner of outer lip contour */
	one(56, 85),	/* FP 8.7 (vertex 85 lies at +x) */
	one(57, 8),	/* FP 8.2 middle point of outer lower lip contour */
	one(58, 86),	/* FP 8.8 (vertex 86 lies at -x) */
	/* Inner lips. */
	one(60, 89),	/* FP 2.5 right corner of inner lip contour */
	one(61, 82),	/* FP 2.7 (vertex 82 lies at -x) */
	one(62, 87),	/* FP 2.2 middle point of inner upper lip contour */
	one(63, 81),	/* FP 2.6 (vertex 81 lies at +x) */
	one(64, 88),	/* FP 2.4 left corner of inner lip contour */
	one(65, 83),	/* FP 2.8 (vertex 83 lies at +x) */
	one(66, 40),	/* FP 2.3 middle point of inner lower lip contour */
	one(67, 84),	/* FP 2.9 (vertex 84 lies at -x) */
	/* Irises: the pupil is the centre of the four iris box vertices. */
	{ 1, { kIrisLeft, 0 }, 4, { 69, 70, 73, 74 } },	/* FP 3.6 centre of the pupil of right eye */
	{ 1, { kIrisRight, 0 }, 4, { 67, 68, 71, 72 } },	/* FP 3.5 centre of the pupil of left eye */
};

/* The table's largest vertex index plus one. */
constexpr std::size_t kVerticesNeeded = 113;

cv::Point3d imageOriented(const cv::Point3f &p)
{
	return { p.x, -static_cast<double>(p.y), -static_cast<double>(p.z) };
}

} /* namespace */

std::span<const Candide3Correspondence> candide3Correspondences()
{
	return kTable;
}

std::optional<Candide3Pose> fitCandide3Pose(std::span<const cv::Point3f> model, const FeatureVector &fv)
{
	if (model.size() < kVerticesNeeded)
		return std::nullopt;

	constexpr int n = static_cast<int>(std::size(kTable));
	cv::Mat A(n, 4, CV_64F), bx(n, 1, CV_64F), by(n, 1, CV_64F);
	for (int i = 0; i < n; ++i) {
		const Candide3Correspondence &c = kTable[i];
		cv::Point3d X(0, 0, 0);
		for (int k = 0; k < c.vertexCount; ++k)
			X += imageOriented(model[c.vertices[k]]);
		X *= 1.0 / c.vertexCount;
		cv::Point2d p(0, 0);
		for (int k = 0; k < c.landmarkCount; ++k)
			p += cv::Point2d(fv[c.landmarks[k]]);
		p *= 1.0 / c.landmarkCount;
		A.at<double>(i, 0) = X.x;
		A.at<double>(i, 1) = X.y;
		A.at<double>(i, 2) = X.z;
		A.at<double>(i, 3) = 1.0;
		bx.at<double>(i) = p.x;
		by.at<double>(i) = p.y;
	}

	/* Affine camera first: linear, no local minima. */
	cv::Mat rx, ry;
	if (!cv::solve(A, bx, rx, cv::DECOMP_SVD) || !cv::solve(A, by, ry, cv::DECOMP_SVD))
		return std::nullopt;
	cv::Matx23d P(rx.at<double>(0), rx.at<double>(1), rx.at<double>(2),
		      ry.at<double>(0), ry.at<double>(1), ry.at<double>(2));

	/* Nearest scaled orthographic camera: equal singular values, orthonormal rows. */
	cv::Mat w, u, vt;
	cv::SVD::compute(cv::Mat(P), w, u, vt, cv::SVD::FULL_UV);
	const double s = 0.5 * (w.at<double>(0) + w.at<double>(1));
	if (!(s > 1e-9) || !std::isfinite(s))
		return std::nullopt;
	cv::Mat R2 = u * vt.rowRange(0, 2);
	cv::Matx33d R;
	for (int c = 0; c < 3; ++c) {
		R(0, c) = R2.at<double>(0, c);
		R(1, c) = R2.at<double>(1, c);
	}
	const cv::Vec3d r0(R(0, 0), R(0, 1), R(0, 2)), r1(R(1, 0), R(1, 1), R(1, 2));
	const cv::Vec3d r2 = r0.cross(r1);
	for (int c = 0; c < 3; ++c)
		R(2, c) = r2[c];

	/* Translation refitted for the constrained camera: the mean residual. */
	cv::Point2d t(0, 0);
	for (int i = 0; i < n; ++i) {
		const cv::Vec3d X(A.at<double>(i, 0), A.at<double>(i, 1), A.at<double>(i, 2));
		t.x += bx.at<double>(i) - s * r0.dot(X);
		t.y += by.at<double>(i) - s * r1.dot(X);
	}
	t *= 1.0 / n;

	Candide3Pose pose;
	pose.rotation = cv::Matx33f(R);
	pose.scale = static_cast<float>(s);
	pose.translation = cv::Point2f(t);
	return pose;
}

void projectCandide3(std::span<const cv::Point3f> model, const Candide3Pose &pose, std::vector<Point> &out)
{
	out.resize(model.size());
	const cv::Matx33f &R = pose.rotation;
	for (std::size_t i = 0; i < model.size(); ++i) {
		const cv::Point3f X(model[i].x, -model[i].y, -model[i].z);
		out[i] = { pose.scale * (R(0, 0) * X.x + R(0, 1) * X.y + R(0, 2) * X.z) + pose.translation.x,
			   pose.scale * (R(1, 0) * X.x + R(1, 1) * X.y + R(1, 2) * X.z) + pose.translation.y };
	}
}

} /* namespace facewire::common */
