/* SPDX-License-Identifier: MIT */
/* The affine-camera pose with a CANDIDE-3 depth column (docs/shape-model.md 3b). */
#include "affine_pose_study.h"

#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <numeric>
#include <optional>

#include <opencv2/core.hpp>

#include "facewire/common/candide3_fit.h"

namespace facewire::tools {

using common::FeatureVector;
using common::kFeaturePointCount;
using common::ShapeVector;

namespace {

/* Contours along which unnamed points take their neighbours' depth (loop: the last joins the first). */
struct Contour {
	std::size_t first, last;
	bool loop;
};
constexpr Contour kContours[] = {
	{ 0, 16, false },  { 17, 21, false }, { 22, 26, false }, { 27, 30, false }, { 31, 35, false },
	{ 36, 41, true },  { 42, 47, true },  { 48, 59, true },	 { 60, 67, true },
};

/* The 8 pose directions at the identity pose, orthonormalised (Gram-Schmidt). */
std::vector<std::array<double, common::kShapeDims>> poseBasis(const ShapeVector &mean, const PointDepth &depth)
{
	std::vector<std::array<double, common::kShapeDims>> dirs(8);
	for (auto &d : dirs)
		d.fill(0);
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		const double x = mean[2 * i], y = mean[2 * i + 1], z = depth[i];
		dirs[0][2 * i] = x;
		dirs[1][2 * i] = y;
		dirs[2][2 * i + 1] = x;
		dirs[3][2 * i + 1] = y;
		dirs[4][2 * i] = z;
		dirs[5][2 * i + 1] = z;
		dirs[6][2 * i] = 1;
		dirs[7][2 * i + 1] = 1;
	}
	std::vector<std::array<double, common::kShapeDims>> basis;
	for (auto d : dirs) {
		for (const auto &b : basis) {
			const double p = std::inner_product(d.begin(), d.end(), b.begin(), 0.0);
			for (std::size_t k = 0; k < d.size(); ++k)
				d[k] -= p * b[k];
		}
		const double n = std::sqrt(std::inner_product(d.begin(), d.end(), d.begin(), 0.0));
		if (n < 1e-9)
			continue;
		for (double &v : d)
			v /= n;
		basis.push_back(d);
	}
	return basis;
}

/* The pose given the shape in the mean's frame: two independent 4-unknown least squares (x and y rows). */
std::optional<AffinePoseFit> fitPose(const ShapeVector &shape, const PointDepth &depth, const FeatureVector &p)
{
	cv::Matx44d n = cv::Matx44d::zeros();
	cv::Vec4d bx(0, 0, 0, 0), by(0, 0, 0, 0);
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		const cv::Vec4d r(shape[2 * i], shape[2 * i + 1], depth[i], 1.0);
		n += r * r.t();
		bx += r * double(p[i].x);
		by += r * double(p[i].y);
	}
	cv::Vec4d sx, sy;
	if (!cv::solve(n, bx, sx, cv::DECOMP_SVD) || !cv::solve(n, by, sy, cv::DECOMP_SVD))
		return std::nullopt;
	AffinePoseFit f;
	f.a11 = float(sx[0]);
	f.a12 = float(sx[1]);
	f.dx = float(sx[2]);
	f.tx = float(sx[3]);
	f.a21 = float(sy[0]);
	f.a22 = float(sy[1]);
	f.dy = float(sy[2]);
	f.ty = float(sy[3]);
	if (!std::isfinite(f.a11 * f.a22 - f.a12 * f.a21) || std::abs(f.a11 * f.a22 - f.a12 * f.a21) < 1e-9f)
		return std::nullopt;
	return f;
}

/* What the pose leaves, brought back into the mean's frame: A^-1 (p - z d - t) - mean. */
ShapeVector backProject(const AffinePoseModel &m, const AffinePoseFit &f, const FeatureVector &p)
{
	const double det = double(f.a11) * f.a22 - double(f.a12) * f.a21;
	ShapeVector q{};
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		const double ux = p[i].x - m.depth[i] * f.dx - f.tx;
		const double uy = p[i].y - m.depth[i] * f.dy - f.ty;
		q[2 * i] = float((f.a22 * ux - f.a12 * uy) / det - m.mean[2 * i]);
		q[2 * i + 1] = float((-f.a21 * ux + f.a11 * uy) / det - m.mean[2 * i + 1]);
	}
	return q;
}

} /* namespace */

common::Result<PointDepth, std::string> candide3PointDepth(const common::Candide3Model &model)
{
	const std::vector<cv::Point3f> v = model.deformedVertices();
	PointDepth depth{};
	std::array<bool, kFeaturePointCount> named{};
	for (const common::Candide3Correspondence &c : common::candide3Correspondences()) {
		double z = 0;
		for (int k = 0; k < c.vertexCount; ++k) {
			if (c.vertices[k] >= v.size())
				return common::unexpected(std::string("CANDIDE-3 model has too few vertices"));
			z += -double(v[c.vertices[k]].z);	/* image-oriented: away from the camera */
		}
		z /= c.vertexCount;
		for (int k = 0; k < c.landmarkCount; ++k) {
			depth[c.landmarks[k]] = float(z);
			named[c.landmarks[k]] = true;
		}
	}
	for (const Contour &c : kContours) {
		const std::size_t n = c.last - c.first + 1;
		for (std::size_t j = 0; j < n; ++j) {
			const std::size_t i = c.first + j;
			if (named[i])
				continue;
			/* The nearest named points before and after along the contour. */
			std::optional<std::size_t> before, after;
			std::size_t db = 0, da = 0;
			for (std::size_t s = 1; s < n && !before; ++s) {
				if (!c.loop && s > j)
					break;
				const std::size_t k = c.first + (j + n - s) % n;
				if (named[k])
					before = k, db = s;
			}
			for (std::size_t s = 1; s < n && !after; ++s) {
				if (!c.loop && j + s >= n)
					break;
				const std::size_t k = c.first + (j + s) % n;
				if (named[k])
					after = k, da = s;
			}
			if (before && after)
				depth[i] = float((depth[*before] * da + depth[*after] * db) / double(da + db));
			else if (before || after)
				depth[i] = depth[before ? *before : *after];
			else
				return common::unexpected("no named point on the contour of point " + std::to_string(i));
		}
	}
	depth[common::kIrisLeft] = 0.5f * (depth[36] + depth[39]);
	depth[common::kIrisRight] = 0.5f * (depth[42] + depth[45]);
	return depth;
}

common::Result<AffinePoseModel, std::string> learnAffinePoseModel(std::span<const FeatureVector> frames,
								  const PointDepth &depth, std::size_t modes)
{
	common::ShapeLearnOptions lo;
	lo.modes = 1;
	const auto base = common::learnShapeModel(frames, lo);
	if (!base)
		return common::unexpected(std::string("mean: ") + common::shapeModelErrorName(base.error()));
	AffinePoseModel m;
	m.mean = base->mean;
	m.referenceScale = base->referenceScale;
	/* Depth centred and scaled to the mean's RMS: d then reads like A's entries. */
	double zMean = 0, meanRms = 0, zRms = 0;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i)
		zMean += depth[i] / double(kFeaturePointCount);
	double cx = 0, cy = 0;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i)
		cx += m.mean[2 * i] / double(kFeaturePointCount), cy += m.mean[2 * i + 1] / double(kFeaturePointCount);
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		meanRms += (m.mean[2 * i] - cx) * (m.mean[2 * i] - cx) + (m.mean[2 * i + 1] - cy) * (m.mean[2 * i + 1] - cy);
		zRms += (depth[i] - zMean) * (depth[i] - zMean);
	}
	meanRms = std::sqrt(meanRms / (2.0 * kFeaturePointCount));
	zRms = std::sqrt(zRms / kFeaturePointCount);
	/* All-zero depth: the plain affine camera (the study's control). */
	for (std::size_t i = 0; i < kFeaturePointCount; ++i)
		m.depth[i] = zRms > 0 ? float((depth[i] - zMean) * meanRms / zRms) : 0.0f;

	const auto basis = poseBasis(m.mean, m.depth);
	cv::Mat cov = cv::Mat::zeros(common::kShapeDims, common::kShapeDims, CV_64F);
	int used = 0;
	for (const FeatureVector &p : frames) {
		const auto f = fitPose(m.mean, m.depth, p);
		if (!f)
			continue;
		ShapeVector q = backProject(m, *f, p);
		std::array<double, common::kShapeDims> r;
		for (std::size_t k = 0; k < r.size(); ++k)
			r[k] = q[k];
		for (const auto &b : basis) {
			const double proj = std::inner_product(r.begin(), r.end(), b.begin(), 0.0);
			for (std::size_t k = 0; k < r.size(); ++k)
				r[k] -= proj * b[k];
		}
		for (int a = 0; a < int(common::kShapeDims); ++a)
			for (int b = 0; b < int(common::kShapeDims); ++b)
				cov.at<double>(a, b) += r[a] * r[b];
		++used;
	}
	if (used < 2)
		return common::unexpected(std::string("fewer than 2 frames fit"));
	cov /= double(used);
	cv::Mat values, vectors;
	cv::eigen(cov, values, vectors);
	for (std::size_t k = 0; k < modes && int(k) < vectors.rows; ++k) {
		if (values.at<double>(int(k)) < 1e-12)
			break;
		ShapeVector e{};
		for (std::size_t d = 0; d < common::kShapeDims; ++d)
			e[d] = float(vectors.at<double>(int(k), int(d)));
		m.modes.push_back(e);
	}
	return m;
}

common::Result<AffinePoseFit, std::string> fitAffinePose(const AffinePoseModel &model, const FeatureVector &points,
							 int iterations)
{
	std::vector<float> c(model.modes.size(), 0.0f);
	AffinePoseFit fit;
	for (int it = 0; it < iterations; ++it) {
		ShapeVector shape = model.mean;
		for (std::size_t k = 0; k < c.size(); ++k)
			for (std::size_t d = 0; d < common::kShapeDims; ++d)
				shape[d] += c[k] * model.modes[k][d];
		const auto f = fitPose(shape, model.depth, points);
		if (!f)
			return common::unexpected(std::string("degenerate pose"));
		fit = *f;
		const ShapeVector q = backProject(model, fit, points);
		for (std::size_t k = 0; k < c.size(); ++k)
			c[k] = std::inner_product(q.begin(), q.end(), model.modes[k].begin(), 0.0f);
	}
	fit.coefficients = c;
	return fit;
}

FeatureVector synthesiseAffinePose(const AffinePoseModel &model, const AffinePoseFit &fit)
{
	ShapeVector shape = model.mean;
	for (std::size_t k = 0; k < fit.coefficients.size() && k < model.modes.size(); ++k)
		for (std::size_t d = 0; d < common::kShapeDims; ++d)
			shape[d] += fit.coefficients[k] * model.modes[k][d];
	FeatureVector out;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		const float x = shape[2 * i], y = shape[2 * i + 1], z = model.depth[i];
		out[i] = common::Point(fit.a11 * x + fit.a12 * y + fit.dx * z + fit.tx, fit.a21 * x + fit.a22 * y + fit.dy * z + fit.ty);
	}
	return out;
}

} /* namespace facewire::tools */

namespace facewire::tools {

namespace {

int ueBitsOf(uint32_t v)
{
	int n = 0;
	while ((v + 1) >> (n + 1))
		++n;
	return 2 * n + 1;
}

struct Scored {
	ErrorStats later;
	int64_t keyframes = 0;
	double overShare = 0, overPoints = 0, payloadBytes = 0;
};

/* One variant's shown keyframes and the values it codes (pose first, then the coefficients), quantised. */
struct Coded {
	FeatureVector shown;
	std::vector<int32_t> codes;
};

Scored score(const ShapeTrack &track, std::size_t from, const std::vector<int64_t> &keyframes,
	     const std::function<std::optional<Coded>(const FeatureVector &)> &code)
{
	Scored s;
	ErrorAccumulator later;
	for (std::size_t f = from; f < track.points.size(); ++f) {
		if (!track.faceFound[f])
			continue;
		if (auto c = code(track.points[f]))
			later.add(track.points[f], c->shown);
	}
	s.later = later.stats();
	std::vector<std::vector<int32_t>> deltas;
	std::vector<int32_t> prev;
	double residualBits = 0;
	int64_t over = 0, overPoints = 0;
	for (int64_t kf : keyframes) {
		const std::size_t f = static_cast<std::size_t>(kf);
		if (f < from || f >= track.points.size() || !track.faceFound[f])
			continue;
		const auto c = code(track.points[f]);
		if (!c)
			continue;
		++s.keyframes;
		if (!prev.empty()) {
			deltas.resize(c->codes.size());
			for (std::size_t k = 0; k < c->codes.size(); ++k)
				deltas[k].push_back(c->codes[k] - prev[k]);
		}
		prev = c->codes;
		const auto r = common::pointResidual(track.points[f], c->shown);
		if (!r)
			continue;
		const auto points = common::pointsOverBound(*r, kResidualBounds[1]);
		residualBits += 1;
		if (!points.empty()) {
			++over;
			overPoints += static_cast<int64_t>(points.size());
			residualBits += ueBitsOf(static_cast<uint32_t>(points.size() - 1));
			for (std::size_t p : points)
				residualBits += 7 + expGolombBits(static_cast<int32_t>(std::lround(r->delta[p].x / 0.5f))) +
						expGolombBits(static_cast<int32_t>(std::lround(r->delta[p].y / 0.5f)));
		}
	}
	if (s.keyframes == 0)
		return s;
	double valueBits = 0;
	for (const auto &d : deltas)
		valueBits += d.empty() ? 0 : adaptiveRiceBits(d) / static_cast<double>(d.size());
	s.overShare = double(over) / double(s.keyframes);
	s.overPoints = double(overPoints) / double(s.keyframes);
	s.payloadBytes = (valueBits + residualBits / double(s.keyframes)) / 8.0;
	return s;
}

double meanRms(const ShapeVector &mean)
{
	double cx = 0, cy = 0, r = 0;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i)
		cx += mean[2 * i], cy += mean[2 * i + 1];
	cx /= kFeaturePointCount;
	cy /= kFeaturePointCount;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i)
		r += (mean[2 * i] - cx) * (mean[2 * i] - cx) + (mean[2 * i + 1] - cy) * (mean[2 * i + 1] - cy);
	return std::sqrt(r / (2.0 * kFeaturePointCount));
}

int32_t q(double v, double step)
{
	return static_cast<int32_t>(std::lround(v / step));
}

} /* namespace */

nlohmann::json affinePoseReport(const std::vector<ShapeTrack> &tracks, const PointDepth &depth)
{
	using nlohmann::json;
	const double windows[] = { 1, 2, 4 };
	const char *variants[] = { "A similarity K16", "B affine+depth K12", "C affine+depth K16", "D affine, no depth, K16",
				   "E similarity K0", "F affine+depth K0" };
	constexpr int kVariants = 6;
	const PointDepth flat{};
	json out = json::array();
	std::printf("| clip | window | variant | later frames p99 px | later keyframes | with a point over 1.5 px | such points a keyframe | payload B (estimate) |\n");
	std::printf("|---|---|---|---|---|---|---|---|\n");
	struct Sum {
		double p99 = 0, share = 0, points = 0, bytes = 0;
		std::vector<double> groups;
		int n = 0;
	};
	std::map<std::pair<double, int>, Sum> sums;
	for (const ShapeTrack &track : tracks) {
		const std::vector<int64_t> keys = paperKeyframes(track);
		for (double w : windows) {
			const std::size_t from = static_cast<std::size_t>(std::llround(w * track.fps));
			if (from + track.fps >= track.points.size())
				continue;	/* less than a second after the window */
			const std::vector<FeatureVector> train = trainingFrames(track, w);
			for (int v = 0; v < kVariants; ++v) {
				std::function<std::optional<Coded>(const FeatureVector &)> code;
				common::ShapeModel sim;
				AffinePoseModel aff;
				if (v == 0 || v == 4) {
					common::ShapeLearnOptions lo;
					lo.modes = 16;
					auto m = common::learnShapeModel(train, lo);
					if (m && v == 4) {
						m->modes.clear();
						m->sd.clear();
					}
					if (!m)
						continue;
					sim = std::move(*m);
					const double cstep = 0.25 * std::sqrt(double(kFeaturePointCount)) / sim.referenceScale;
					const double pstep = 0.5 / meanRms(sim.mean);
					code = [&sim, cstep, pstep](const FeatureVector &p) -> std::optional<Coded> {
						const auto fit = common::fitShapeModel(sim, p);
						if (!fit)
							return std::nullopt;
						const auto shown = common::synthesiseShape(sim, *fit);
						if (!shown)
							return std::nullopt;
						Coded c{ *shown, { q(fit->pose.a, pstep), q(fit->pose.b, pstep), q(fit->pose.tx, 0.5),
								   q(fit->pose.ty, 0.5) } };
						for (float k : fit->coefficients)
							c.codes.push_back(q(k, cstep));
						return c;
					};
				} else {
					auto m = learnAffinePoseModel(train, v == 3 ? flat : depth, v == 1 ? 12 : v == 5 ? 0 : 16);
					if (!m)
						continue;
					aff = std::move(*m);
					const double cstep = 0.25 * std::sqrt(double(kFeaturePointCount)) / aff.referenceScale;
					const double pstep = 0.5 / meanRms(aff.mean);
					code = [&aff, cstep, pstep](const FeatureVector &p) -> std::optional<Coded> {
						const auto fit = fitAffinePose(aff, p);
						if (!fit)
							return std::nullopt;
						Coded c{ synthesiseAffinePose(aff, *fit),
							 { q(fit->a11, pstep), q(fit->a12, pstep), q(fit->a21, pstep), q(fit->a22, pstep),
							   q(fit->dx, pstep), q(fit->dy, pstep), q(fit->tx, 0.5), q(fit->ty, 0.5) } };
						for (float k : fit->coefficients)
							c.codes.push_back(q(k, cstep));
						return c;
					};
				}
				const Scored s = score(track, from, keys, code);
				std::printf("| %s | %g s | %s | %.2f | %lld | %.0f%% | %.1f | %.1f |\n", track.name.c_str(), w, variants[v],
					    s.later.p99Px, static_cast<long long>(s.keyframes), 100.0 * s.overShare, s.overPoints,
					    s.payloadBytes);
				out.push_back({ { "clip", track.name }, { "window_s", w }, { "variant", variants[v] },
						{ "later_p99_px", s.later.p99Px }, { "later_max_px", s.later.maxPx },
						{ "keyframes", s.keyframes }, { "over_1.5px_share", s.overShare },
						{ "over_1.5px_points", s.overPoints }, { "payload_bytes", s.payloadBytes } });
				Sum &sum = sums[{ w, v }];
				if (sum.groups.empty())
					sum.groups.assign(s.later.groupP99Px.size(), 0.0);
				for (std::size_t g = 0; g < sum.groups.size() && g < s.later.groupP99Px.size(); ++g)
					sum.groups[g] += s.later.groupP99Px[g];
				sum.p99 += s.later.p99Px;
				sum.share += s.overShare;
				sum.points += s.overPoints;
				sum.bytes += s.payloadBytes;
				sum.n++;
			}
		}
	}
	std::printf("\n| window | variant | clips | later frames p99 px | with a point over 1.5 px | such points a keyframe | payload B (estimate) |\n");
	std::printf("|---|---|---|---|---|---|---|\n");
	for (const auto &[key, s] : sums)
		std::printf("| %g s | %s | %d | %.2f | %.0f%% | %.1f | %.1f |\n", key.first, variants[key.second], s.n, s.p99 / s.n,
			    100.0 * s.share / s.n, s.points / s.n, s.bytes / s.n);
	std::printf("\nLater frames, p99 px per point group:\n\n| window | variant |");
	for (const PointGroup &g : kPointGroups)
		std::printf(" %s |", g.name);
	std::printf("\n|---|---|");
	for (std::size_t g = 0; g < std::size(kPointGroups); ++g)
		std::printf("---|");
	std::printf("\n");
	for (const auto &[key, s] : sums) {
		std::printf("| %g s | %s |", key.first, variants[key.second]);
		for (double v : s.groups)
			std::printf(" %.2f |", v / s.n);
		std::printf("\n");
	}
	return out;
}

} /* namespace facewire::tools */
