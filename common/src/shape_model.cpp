/* SPDX-License-Identifier: MIT */
/* The point distribution model: Procrustes + PCA, fitting, fixed-point model and bit-exact synthesis. */
#include "facewire/common/shape_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/core.hpp>

namespace facewire::common {

namespace {

using Vec = std::array<double, kShapeDims>;

/* Below this a mode's sd (model-frame units) is numerical noise, not variation. */
constexpr double kMinModeSd = 1e-6;
/* A frame whose points span less than this (px, as a vector norm) has no shape. */
constexpr double kMinShapeNorm = 1e-6;
/* GPA stops once the mean moves less than this (model-frame units). */
constexpr double kProcrustesTolerance = 1e-9;

struct Pose {
	double a = 1, b = 0, tx = 0, ty = 0;
};

bool finite(const FeatureVector &fv)
{
	return std::all_of(fv.begin(), fv.end(), [](const Point &p) { return std::isfinite(p.x) && std::isfinite(p.y); });
}

Vec toVec(const FeatureVector &fv)
{
	Vec v;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		v[2 * i] = fv[i].x;
		v[2 * i + 1] = fv[i].y;
	}
	return v;
}

Vec toVec(const ShapeVector &s)
{
	Vec v;
	std::copy(s.begin(), s.end(), v.begin());
	return v;
}

double dot(const Vec &u, const Vec &v)
{
	double s = 0;
	for (std::size_t j = 0; j < kShapeDims; ++j)
		s += u[j] * v[j];
	return s;
}

void centre(Vec &v)
{
	double cx = 0, cy = 0;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		cx += v[2 * i];
		cy += v[2 * i + 1];
	}
	cx /= kFeaturePointCount;
	cy /= kFeaturePointCount;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		v[2 * i] -= cx;
		v[2 * i + 1] -= cy;
	}
}

/* Least-squares similarity taking src to dst (closed form; src need not be centred). False if src has no extent. */
bool similarity(const Vec &src, const Vec &dst, Pose &out)
{
	double sx = 0, sy = 0, dx = 0, dy = 0;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		sx += src[2 * i];
		sy += src[2 * i + 1];
		dx += dst[2 * i];
		dy += dst[2 * i + 1];
	}
	sx /= kFeaturePointCount;
	sy /= kFeaturePointCount;
	dx /= kFeaturePointCount;
	dy /= kFeaturePointCount;
	double norm = 0, pa = 0, pb = 0;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		const double ux = src[2 * i] - sx, uy = src[2 * i + 1] - sy;
		const double vx = dst[2 * i] - dx, vy = dst[2 * i + 1] - dy;
		norm += ux * ux + uy * uy;
		pa += ux * vx + uy * vy;
		pb += ux * vy - uy * vx;
	}
	if (!(norm > 0))
		return false;
	out.a = pa / norm;
	out.b = pb / norm;
	out.tx = dx - (out.a * sx - out.b * sy);
	out.ty = dy - (out.b * sx + out.a * sy);
	return true;
}

/* pose^-1(v): false if the pose has no scale. */
bool inverseApply(const Pose &p, const Vec &v, Vec &out)
{
	const double s2 = p.a * p.a + p.b * p.b;
	if (!(s2 > 0))
		return false;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		const double x = v[2 * i] - p.tx, y = v[2 * i + 1] - p.ty;
		out[2 * i] = (p.a * x + p.b * y) / s2;
		out[2 * i + 1] = (-p.b * x + p.a * y) / s2;
	}
	return true;
}

/* Turns a centred shape so that its eye centres are level (image-left eye first) and scales it to unit norm. */
bool canonicalise(Vec &v)
{
	double lx = 0, ly = 0, rx = 0, ry = 0;
	for (std::size_t i = lm::kEyeLeftFirst; i <= lm::kEyeLeftLast; ++i) {
		lx += v[2 * i];
		ly += v[2 * i + 1];
	}
	for (std::size_t i = lm::kEyeRightFirst; i <= lm::kEyeRightLast; ++i) {
		rx += v[2 * i];
		ry += v[2 * i + 1];
	}
	const double ex = rx - lx, ey = ry - ly;
	const double el = std::hypot(ex, ey);
	const double norm = std::sqrt(dot(v, v));
	if (!(el > 0) || !(norm > 0))
		return false;
	/* Rotation by -angle(e), then 1 / norm. */
	const double c = ex / el / norm, s = -ey / el / norm;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		const double x = v[2 * i], y = v[2 * i + 1];
		v[2 * i] = c * x - s * y;
		v[2 * i + 1] = s * x + c * y;
	}
	return true;
}

bool finiteModel(const ShapeModel &m)
{
	auto fin = [](const ShapeVector &s) { return std::all_of(s.begin(), s.end(), [](float v) { return std::isfinite(v); }); };
	return fin(m.mean) && std::all_of(m.modes.begin(), m.modes.end(), fin) &&
	       std::all_of(m.sd.begin(), m.sd.end(), [](float v) { return std::isfinite(v); });
}

bool consistent(const ShapeModel &m)
{
	return m.modes.size() == m.sd.size() && m.modes.size() <= kMaxShapeModes && finiteModel(m);
}

bool consistent(const QuantisedShapeModel &m)
{
	const std::size_t k = m.modes.size();
	return k <= kMaxShapeModes && m.coefficientSteps.size() == k && m.sd.size() == k &&
	       std::all_of(m.coefficientSteps.begin(), m.coefficientSteps.end(), [](uint16_t s) { return s > 0; }) &&
	       m.poseScaleStep > 0 && m.translationStep > 0;
}

/* Model shape mean + sum c_k mode_k, in double. */
Vec modelShape(const ShapeModel &m, std::span<const double> c)
{
	Vec v = toVec(m.mean);
	for (std::size_t k = 0; k < m.modes.size(); ++k)
		for (std::size_t j = 0; j < kShapeDims; ++j)
			v[j] += c[k] * m.modes[k][j];
	return v;
}

/* round(v / 2^s), halves up: an arithmetic shift (defined for negative values since C++20). */
int64_t roundShift(int64_t v, int s)
{
	return (v + (int64_t{ 1 } << (s - 1))) >> s;
}

template<typename T>
T clampRound(double v, double lo, double hi)
{
	return static_cast<T>(std::clamp(std::round(v), lo, hi));
}

} /* namespace */

const char *shapeModelErrorName(ShapeModelError e)
{
	switch (e) {
	case ShapeModelError::TooFewFrames:
		return "too few frames";
	case ShapeModelError::NonFinite:
		return "non-finite value";
	case ShapeModelError::DegenerateShape:
		return "degenerate shape";
	case ShapeModelError::NoVariation:
		return "no variation";
	case ShapeModelError::BadOptions:
		return "bad options";
	case ShapeModelError::BadModel:
		return "bad model";
	case ShapeModelError::OutOfRange:
		return "out of range";
	}
	return "unknown";
}

Result<ShapeModel, ShapeModelError> learnShapeModel(std::span<const FeatureVector> frames, const ShapeLearnOptions &options)
{
	if (options.modes > kMaxShapeModes || options.procrustesIterations < 1 || options.procrustesIterations > 100)
		return unexpected(ShapeModelError::BadOptions);
	if (options.modes == 0 &&
	    (!(options.varianceFraction > 0.0 && options.varianceFraction <= 1.0) || options.maxModes < 1 ||
	     options.maxModes > kMaxShapeModes))
		return unexpected(ShapeModelError::BadOptions);
	const std::size_t n = frames.size();
	if (n < 2 || (options.modes > 0 && n < options.modes + 1))
		return unexpected(ShapeModelError::TooFewFrames);

	std::vector<Vec> shapes;
	shapes.reserve(n);
	for (const FeatureVector &fv : frames) {
		if (!finite(fv))
			return unexpected(ShapeModelError::NonFinite);
		Vec v = toVec(fv);
		Vec c = v;
		centre(c);
		if (!(std::sqrt(dot(c, c)) > kMinShapeNorm))
			return unexpected(ShapeModelError::DegenerateShape);
		shapes.push_back(v);
	}

	/* Generalised Procrustes: each frame into the tangent space of the mean, the mean re-estimated. */
	Vec mean = shapes[0];
	centre(mean);
	if (!canonicalise(mean))
		return unexpected(ShapeModelError::DegenerateShape);
	std::vector<Vec> aligned(n);
	std::vector<double> scales(n);
	auto align = [&]() {
		for (std::size_t i = 0; i < n; ++i) {
			Pose p;
			if (!similarity(mean, shapes[i], p) || !inverseApply(p, shapes[i], aligned[i]))
				return false;
			scales[i] = std::hypot(p.a, p.b);
		}
		return true;
	};
	for (int it = 0; it < options.procrustesIterations; ++it) {
		if (!align())
			return unexpected(ShapeModelError::DegenerateShape);
		Vec next{};
		for (const Vec &x : aligned)
			for (std::size_t j = 0; j < kShapeDims; ++j)
				next[j] += x[j];
		for (double &v : next)
			v /= static_cast<double>(n);
		centre(next);
		if (!canonicalise(next))
			return unexpected(ShapeModelError::DegenerateShape);
		double moved = 0;
		for (std::size_t j = 0; j < kShapeDims; ++j)
			moved = std::max(moved, std::abs(next[j] - mean[j]));
		mean = next;
		if (moved < kProcrustesTolerance)
			break;
	}
	if (!align())
		return unexpected(ShapeModelError::DegenerateShape);

	/* PCA: the covariance of the deviations from the mean, summed in a fixed order. */
	cv::Mat cov(kShapeDims, kShapeDims, CV_64F, cv::Scalar(0));
	Vec d;
	for (const Vec &x : aligned) {
		for (std::size_t j = 0; j < kShapeDims; ++j)
			d[j] = x[j] - mean[j];
		for (std::size_t r = 0; r < kShapeDims; ++r) {
			double *row = cov.ptr<double>(static_cast<int>(r));
			for (std::size_t c = r; c < kShapeDims; ++c)
				row[c] += d[r] * d[c];
		}
	}
	for (std::size_t r = 0; r < kShapeDims; ++r)
		for (std::size_t c = r; c < kShapeDims; ++c) {
			const double v = cov.at<double>(static_cast<int>(r), static_cast<int>(c)) / static_cast<double>(n);
			cov.at<double>(static_cast<int>(r), static_cast<int>(c)) = v;
			cov.at<double>(static_cast<int>(c), static_cast<int>(r)) = v;
		}
	cv::Mat values, vectors;
	if (!cv::eigen(cov, values, vectors))
		return unexpected(ShapeModelError::NoVariation);
	double total = 0;
	for (int r = 0; r < values.rows; ++r)
		total += std::max(0.0, values.at<double>(r));
	std::size_t rank = 0;
	while (rank < static_cast<std::size_t>(values.rows) && rank < n - 1 &&
	       std::sqrt(std::max(0.0, values.at<double>(static_cast<int>(rank)))) >= kMinModeSd)
		++rank;
	if (rank == 0 || !(total > 0))
		return unexpected(ShapeModelError::NoVariation);

	std::size_t k = options.modes;
	if (k == 0) {
		const std::size_t cap = std::min(options.maxModes, rank);
		double sum = 0;
		k = 0;
		while (k < cap) {
			sum += values.at<double>(static_cast<int>(k));
			++k;
			if (sum >= options.varianceFraction * total)
				break;
		}
	}
	k = std::min(k, rank);

	ShapeModel model;
	for (std::size_t j = 0; j < kShapeDims; ++j)
		model.mean[j] = static_cast<float>(mean[j]);
	double explained = 0;
	for (std::size_t m = 0; m < k; ++m) {
		const double *row = vectors.ptr<double>(static_cast<int>(m));
		/* The sign: the largest-magnitude component (the first of equals) positive. */
		std::size_t big = 0;
		for (std::size_t j = 1; j < kShapeDims; ++j)
			if (std::abs(row[j]) > std::abs(row[big]))
				big = j;
		const double sign = row[big] < 0 ? -1.0 : 1.0;
		ShapeVector mode;
		for (std::size_t j = 0; j < kShapeDims; ++j)
			mode[j] = static_cast<float>(sign * row[j]);
		model.modes.push_back(mode);
		const double lambda = std::max(0.0, values.at<double>(static_cast<int>(m)));
		model.sd.push_back(static_cast<float>(std::sqrt(lambda)));
		explained += lambda;
	}
	double scaleSum = 0;
	for (double s : scales)
		scaleSum += s;
	model.referenceScale = static_cast<float>(scaleSum / static_cast<double>(n));
	model.explainedVariance = static_cast<float>(explained / total);
	model.trainingFrames = static_cast<int>(n);
	return model;
}

Result<ShapeFit, ShapeModelError> fitShapeModel(const ShapeModel &model, const FeatureVector &points, int iterations)
{
	if (iterations < 1 || iterations > 20)
		return unexpected(ShapeModelError::BadOptions);
	if (!consistent(model))
		return unexpected(ShapeModelError::BadModel);
	if (!finite(points))
		return unexpected(ShapeModelError::NonFinite);
	const Vec y = toVec(points);
	const Vec mean = toVec(model.mean);
	const std::size_t k = model.modes.size();
	std::vector<double> c(k, 0.0);
	Pose pose;
	Vec x;
	for (int it = 0; it < iterations; ++it) {
		const Vec shape = modelShape(model, c);
		if (!similarity(shape, y, pose) || !inverseApply(pose, y, x) || !(std::hypot(pose.a, pose.b) > 0))
			return unexpected(ShapeModelError::DegenerateShape);
		for (std::size_t m = 0; m < k; ++m) {
			double s = 0;
			for (std::size_t j = 0; j < kShapeDims; ++j)
				s += (x[j] - mean[j]) * model.modes[m][j];
			c[m] = s;
		}
	}
	ShapeFit fit;
	fit.pose = { static_cast<float>(pose.a), static_cast<float>(pose.b), static_cast<float>(pose.tx),
		     static_cast<float>(pose.ty) };
	fit.coefficients.resize(k);
	for (std::size_t m = 0; m < k; ++m)
		fit.coefficients[m] = static_cast<float>(c[m]);
	if (!std::isfinite(fit.pose.a) || !std::isfinite(fit.pose.b) || !std::isfinite(fit.pose.tx) ||
	    !std::isfinite(fit.pose.ty))
		return unexpected(ShapeModelError::OutOfRange);
	return fit;
}

Result<FeatureVector, ShapeModelError> synthesiseShape(const ShapeModel &model, const ShapeFit &fit)
{
	if (!consistent(model) || fit.coefficients.size() != model.modes.size())
		return unexpected(ShapeModelError::BadModel);
	std::vector<double> c(fit.coefficients.begin(), fit.coefficients.end());
	const Vec s = modelShape(model, c);
	const double a = fit.pose.a, b = fit.pose.b;
	FeatureVector out;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		const double x = s[2 * i], y = s[2 * i + 1];
		out[i] = Point(static_cast<float>(a * x - b * y + fit.pose.tx), static_cast<float>(b * x + a * y + fit.pose.ty));
	}
	if (!finite(out))
		return unexpected(ShapeModelError::NonFinite);
	return out;
}

Result<PointResidual, ShapeModelError> pointResidual(const FeatureVector &measured, const FeatureVector &shown)
{
	if (!finite(measured) || !finite(shown))
		return unexpected(ShapeModelError::NonFinite);
	PointResidual r;
	double sum = 0;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		r.delta[i] = measured[i] - shown[i];
		const float e = std::hypot(r.delta[i].x, r.delta[i].y);
		sum += e;
		if (e > r.maxPx) {
			r.maxPx = e;
			r.worstPoint = i;
		}
	}
	r.meanPx = static_cast<float>(sum / kFeaturePointCount);
	return r;
}

std::vector<std::size_t> pointsOverBound(const PointResidual &residual, float bound)
{
	std::vector<std::size_t> out;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i)
		if (std::hypot(residual.delta[i].x, residual.delta[i].y) > bound)
			out.push_back(i);
	return out;
}

Result<QuantisedShapeModel, ShapeModelError> quantiseShapeModel(const ShapeModel &model, const ShapeQuantisation &q)
{
	auto positive = [](float v) { return std::isfinite(v) && v > 0.0f; };
	if (!positive(q.coefficientStep) || !positive(q.poseScaleStep) || !positive(q.translationStep) || q.modeBits < 8 ||
	    q.modeBits > 16)
		return unexpected(ShapeModelError::BadOptions);
	if (!consistent(model))
		return unexpected(ShapeModelError::BadModel);
	if (q.mode == ShapeQuantisation::CoefficientStep::Pixels && !positive(model.referenceScale))
		return unexpected(ShapeModelError::BadModel);

	constexpr double kUnit = 1 << kModelFracBits;
	constexpr double lo16 = std::numeric_limits<int16_t>::min(), hi16 = std::numeric_limits<int16_t>::max();
	constexpr double hiU16 = std::numeric_limits<uint16_t>::max();
	QuantisedShapeModel out;
	for (std::size_t j = 0; j < kShapeDims; ++j)
		out.mean[j] = clampRound<int16_t>(model.mean[j] * kUnit, lo16, hi16);
	for (std::size_t k = 0; k < model.modes.size(); ++k) {
		/* Multiples of 2^(16 - modeBits), within int16 (the largest multiple below 2^15 at the top). */
		const double unit = std::ldexp(1.0, 16 - q.modeBits);
		const double hiMode = std::floor(hi16 / unit) * unit;
		std::array<int16_t, kShapeDims> mode;
		for (std::size_t j = 0; j < kShapeDims; ++j)
			mode[j] = static_cast<int16_t>(std::clamp(std::round(model.modes[k][j] * kUnit / unit) * unit, lo16, hiMode));
		out.modes.push_back(mode);
		const double step = q.mode == ShapeQuantisation::CoefficientStep::Pixels
					    ? q.coefficientStep * std::sqrt(static_cast<double>(kFeaturePointCount)) /
						      model.referenceScale
					    : static_cast<double>(q.coefficientStep) * model.sd[k];
		out.coefficientSteps.push_back(clampRound<uint16_t>(std::ldexp(step, kCoefficientStepFracBits), 1, hiU16));
		out.sd.push_back(clampRound<uint16_t>(std::ldexp(static_cast<double>(model.sd[k]), kSdFracBits), 0, hiU16));
	}
	out.poseScaleStep = clampRound<uint16_t>(std::ldexp(static_cast<double>(q.poseScaleStep), kPoseScaleStepFracBits), 1, hiU16);
	out.translationStep = clampRound<uint16_t>(std::ldexp(static_cast<double>(q.translationStep), kTranslationStepFracBits), 1, hiU16);
	return out;
}

Result<ShapeModel, ShapeModelError> dequantiseShapeModel(const QuantisedShapeModel &model)
{
	if (!consistent(model))
		return unexpected(ShapeModelError::BadModel);
	ShapeModel out;
	for (std::size_t j = 0; j < kShapeDims; ++j)
		out.mean[j] = std::ldexp(static_cast<float>(model.mean[j]), -kModelFracBits);
	for (std::size_t k = 0; k < model.modes.size(); ++k) {
		ShapeVector mode;
		for (std::size_t j = 0; j < kShapeDims; ++j)
			mode[j] = std::ldexp(static_cast<float>(model.modes[k][j]), -kModelFracBits);
		out.modes.push_back(mode);
		out.sd.push_back(std::ldexp(static_cast<float>(model.sd[k]), -kSdFracBits));
	}
	return out;
}

Result<QuantisedShape, ShapeModelError> quantiseShapeFit(const QuantisedShapeModel &model, const ShapeFit &fit)
{
	if (!consistent(model) || fit.coefficients.size() != model.modes.size())
		return unexpected(ShapeModelError::BadModel);
	const float pose[] = { fit.pose.a, fit.pose.b, fit.pose.tx, fit.pose.ty };
	if (!std::all_of(std::begin(pose), std::end(pose), [](float v) { return std::isfinite(v); }) ||
	    !std::all_of(fit.coefficients.begin(), fit.coefficients.end(), [](float v) { return std::isfinite(v); }))
		return unexpected(ShapeModelError::NonFinite);

	/* Codes as doubles first, so that nothing is converted to an integer out of its range. */
	const double scaleStep = std::ldexp(static_cast<double>(model.poseScaleStep), -kPoseScaleStepFracBits);
	const double transStep = std::ldexp(static_cast<double>(model.translationStep), -kTranslationStepFracBits);
	const double a = std::round(fit.pose.a / scaleStep), b = std::round(fit.pose.b / scaleStep);
	const double tx = std::round(fit.pose.tx / transStep), ty = std::round(fit.pose.ty / transStep);
	const double maxScaleCode = static_cast<double>(kMaxPoseScaleValue) / model.poseScaleStep;
	if (std::abs(a) > maxScaleCode || std::abs(b) > maxScaleCode || std::abs(tx) > kMaxTranslationCode ||
	    std::abs(ty) > kMaxTranslationCode)
		return unexpected(ShapeModelError::OutOfRange);
	QuantisedShape out;
	out.a = static_cast<int32_t>(a);
	out.b = static_cast<int32_t>(b);
	out.tx = static_cast<int32_t>(tx);
	out.ty = static_cast<int32_t>(ty);
	out.coefficients.resize(fit.coefficients.size());
	for (std::size_t k = 0; k < fit.coefficients.size(); ++k) {
		const double step = std::ldexp(static_cast<double>(model.coefficientSteps[k]), -kCoefficientStepFracBits);
		const double code = std::round(fit.coefficients[k] / step);
		if (std::abs(code) * model.coefficientSteps[k] > static_cast<double>(kMaxCoefficientValue))
			return unexpected(ShapeModelError::OutOfRange);
		out.coefficients[k] = static_cast<int32_t>(code);
	}
	return out;
}

Result<ShapeFit, ShapeModelError> dequantiseShapeFit(const QuantisedShapeModel &model, const QuantisedShape &shape)
{
	if (!consistent(model) || shape.coefficients.size() != model.modes.size())
		return unexpected(ShapeModelError::BadModel);
	const double scaleStep = std::ldexp(static_cast<double>(model.poseScaleStep), -kPoseScaleStepFracBits);
	const double transStep = std::ldexp(static_cast<double>(model.translationStep), -kTranslationStepFracBits);
	ShapeFit fit;
	fit.pose = { static_cast<float>(shape.a * scaleStep), static_cast<float>(shape.b * scaleStep),
		     static_cast<float>(shape.tx * transStep), static_cast<float>(shape.ty * transStep) };
	for (std::size_t k = 0; k < shape.coefficients.size(); ++k)
		fit.coefficients.push_back(static_cast<float>(
			shape.coefficients[k] * std::ldexp(static_cast<double>(model.coefficientSteps[k]), -kCoefficientStepFracBits)));
	return fit;
}

Result<std::array<int32_t, kShapeDims>, ShapeModelError> synthesiseQuantisedCoords(const QuantisedShapeModel &model,
										   const QuantisedShape &shape)
{
	if (!consistent(model) || shape.coefficients.size() != model.modes.size())
		return unexpected(ShapeModelError::BadModel);
	const std::size_t k = model.modes.size();
	/* Every bound checked before a product is formed: no signed overflow can happen below. */
	std::array<int64_t, kMaxShapeModes> value{};
	for (std::size_t m = 0; m < k; ++m) {
		value[m] = int64_t{ shape.coefficients[m] } * model.coefficientSteps[m];
		if (value[m] > kMaxCoefficientValue || value[m] < -kMaxCoefficientValue)
			return unexpected(ShapeModelError::OutOfRange);
	}
	const int64_t scaleA = int64_t{ shape.a } * model.poseScaleStep;
	const int64_t scaleB = int64_t{ shape.b } * model.poseScaleStep;
	if (std::abs(scaleA) > kMaxPoseScaleValue || std::abs(scaleB) > kMaxPoseScaleValue ||
	    std::abs(int64_t{ shape.tx }) > kMaxTranslationCode || std::abs(int64_t{ shape.ty }) > kMaxTranslationCode)
		return unexpected(ShapeModelError::OutOfRange);
	const int64_t tx = int64_t{ shape.tx } * model.translationStep;
	const int64_t ty = int64_t{ shape.ty } * model.translationStep;

	/* |shape_j| < 2^35 + 32 * 2^20 * 2^15 = 2^35 + 2^40; u < 2^30; A u < 2^54. */
	constexpr int kShapeFrac = kModelFracBits + kCoefficientStepFracBits; /* 35 */
	constexpr int kUFrac = 24;
	constexpr int kShapeShift = kShapeFrac - kUFrac;                              /* 11 */
	constexpr int kPointShift = kUFrac + kPoseScaleStepFracBits - kOutputFracBits; /* 22 */
	static_assert(kTranslationStepFracBits == kOutputFracBits, "translation codes are added in output units");
	constexpr int64_t kMaxOutput = int64_t{ 1 } << 30;
	std::array<int64_t, kShapeDims> u;
	for (std::size_t j = 0; j < kShapeDims; ++j) {
		int64_t s = int64_t{ model.mean[j] } * (int64_t{ 1 } << kCoefficientStepFracBits);
		for (std::size_t m = 0; m < k; ++m)
			s += value[m] * model.modes[m][j];
		u[j] = roundShift(s, kShapeShift);
	}
	std::array<int32_t, kShapeDims> out;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		const int64_t x = roundShift(scaleA * u[2 * i] - scaleB * u[2 * i + 1], kPointShift) + tx;
		const int64_t y = roundShift(scaleB * u[2 * i] + scaleA * u[2 * i + 1], kPointShift) + ty;
		if (std::abs(x) > kMaxOutput || std::abs(y) > kMaxOutput)
			return unexpected(ShapeModelError::OutOfRange);
		out[2 * i] = static_cast<int32_t>(x);
		out[2 * i + 1] = static_cast<int32_t>(y);
	}
	return out;
}

Result<FeatureVector, ShapeModelError> synthesiseQuantised(const QuantisedShapeModel &model, const QuantisedShape &shape)
{
	auto coords = synthesiseQuantisedCoords(model, shape);
	if (!coords)
		return unexpected(coords.error());
	FeatureVector out;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i)
		out[i] = Point(std::ldexp(static_cast<float>((*coords)[2 * i]), -kOutputFracBits),
			       std::ldexp(static_cast<float>((*coords)[2 * i + 1]), -kOutputFracBits));
	return out;
}

Result<std::vector<int32_t>, ShapeModelError> toCoordinateCodes(const std::array<int32_t, kShapeDims> &coords,
								uint16_t quantStep)
{
	if (quantStep == 0)
		return unexpected(ShapeModelError::BadOptions);
	std::vector<int32_t> out(coords.size());
	const int64_t q = quantStep;
	for (std::size_t i = 0; i < coords.size(); i++) {
		const int64_t c = coords[i];
		/* |c| <= 2^30 and q >= 1: the quotient fits 32 bits. */
		const int64_t m = ((c < 0 ? -c : c) * 2 + q) / (2 * q);
		out[i] = static_cast<int32_t>(c < 0 ? -m : m);
	}
	return out;
}

} /* namespace facewire::common */
