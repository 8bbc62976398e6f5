/* SPDX-License-Identifier: MIT */
/* The point distribution model: learning, fitting, the fixed-point model and its bit-exact synthesis. */
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "facewire/common/shape_model.h"

using namespace facewire::common;

namespace {

double dot(const ShapeVector &u, const ShapeVector &v)
{
	double s = 0;
	for (std::size_t j = 0; j < kShapeDims; ++j)
		s += static_cast<double>(u[j]) * v[j];
	return s;
}

/* Removes from v its components along each of `basis` (assumed orthonormal), then normalises it. */
void orthonormalise(ShapeVector &v, const std::vector<ShapeVector> &basis)
{
	for (int pass = 0; pass < 2; ++pass)
		for (const ShapeVector &b : basis) {
			const double d = dot(v, b);
			for (std::size_t j = 0; j < kShapeDims; ++j)
				v[j] = static_cast<float>(v[j] - d * b[j]);
		}
	const double n = std::sqrt(dot(v, v));
	for (float &x : v)
		x = static_cast<float>(x / n);
}

/*
 * A known model: a face-like mean in the model frame (centred, unit norm, eyes
 * level) and `k` random modes orthonormal to each other and to the four pose
 * directions, sd 0.05, 0.04, ... (a real face's first modes are 0.02-0.06).
 */
ShapeModel knownModel(std::size_t k, unsigned seed = 11)
{
	std::mt19937 rng(seed);
	std::uniform_real_distribution<float> u(-1.0f, 1.0f);
	ShapeModel m;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		m.mean[2 * i] = u(rng);
		m.mean[2 * i + 1] = u(rng);
	}
	/* Eyes at (-0.4, -0.3) and (0.4, -0.3). */
	for (std::size_t i = lm::kEyeLeftFirst; i <= lm::kEyeRightLast; ++i) {
		const float cx = i <= lm::kEyeLeftLast ? -0.4f : 0.4f;
		m.mean[2 * i] = cx + 0.1f * u(rng);
		m.mean[2 * i + 1] = -0.3f + 0.05f * u(rng);
	}
	/* Level the eye centres exactly, centre, unit norm. */
	double ly = 0, ry = 0;
	for (std::size_t i = lm::kEyeLeftFirst; i <= lm::kEyeLeftLast; ++i)
		ly += m.mean[2 * i + 1];
	for (std::size_t i = lm::kEyeRightFirst; i <= lm::kEyeRightLast; ++i)
		ry += m.mean[2 * i + 1];
	const float shift = static_cast<float>((ry - ly) / 12.0);
	for (std::size_t i = lm::kEyeLeftFirst; i <= lm::kEyeLeftLast; ++i)
		m.mean[2 * i + 1] += shift;
	for (std::size_t i = lm::kEyeRightFirst; i <= lm::kEyeRightLast; ++i)
		m.mean[2 * i + 1] -= shift;
	ShapeVector ones_x{}, ones_y{};
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		ones_x[2 * i] = 1.0f;
		ones_y[2 * i + 1] = 1.0f;
	}
	orthonormalise(ones_x, {});
	orthonormalise(ones_y, {});
	orthonormalise(m.mean, { ones_x, ones_y });
	ShapeVector turned;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		turned[2 * i] = -m.mean[2 * i + 1];
		turned[2 * i + 1] = m.mean[2 * i];
	}
	std::vector<ShapeVector> basis{ ones_x, ones_y, m.mean, turned };
	for (std::size_t c = 0; c < k; ++c) {
		ShapeVector v;
		for (float &x : v)
			x = u(rng);
		orthonormalise(v, basis);
		basis.push_back(v);
		m.modes.push_back(v);
		m.sd.push_back(0.05f - 0.005f * static_cast<float>(c));
	}
	m.referenceScale = 600.0f;
	return m;
}

struct Sample {
	ShapeFit truth;
	FeatureVector points;
};

/* A frame of the known model at a random pose (scale 400-800 px/unit, roll +-0.4 rad) and coefficients ~ N(0, sd). */
Sample sample(const ShapeModel &m, std::mt19937 &rng)
{
	std::uniform_real_distribution<float> scale(400.0f, 800.0f), angle(-0.4f, 0.4f), t(100.0f, 400.0f);
	std::normal_distribution<float> n(0.0f, 1.0f);
	Sample s;
	s.truth.pose = SimilarityTransform::fromParams(scale(rng), angle(rng), { t(rng), t(rng) });
	for (float sd : m.sd)
		s.truth.coefficients.push_back(sd * n(rng));
	s.points = synthesiseShape(m, s.truth).value();
	return s;
}

std::vector<FeatureVector> frames(const ShapeModel &m, std::size_t count, unsigned seed)
{
	std::mt19937 rng(seed);
	std::vector<FeatureVector> out;
	for (std::size_t i = 0; i < count; ++i)
		out.push_back(sample(m, rng).points);
	return out;
}

} /* namespace */

TEST(ShapeModel, FitRecoversPoseAndCoefficientsOfAKnownModel)
{
	const ShapeModel m = knownModel(8);
	std::mt19937 rng(5);
	for (int i = 0; i < 50; ++i) {
		const Sample s = sample(m, rng);
		const auto fit = fitShapeModel(m, s.points, 1);
		ASSERT_TRUE(fit) << shapeModelErrorName(fit.error());
		EXPECT_NEAR(fit->pose.a, s.truth.pose.a, 1e-2f);
		EXPECT_NEAR(fit->pose.b, s.truth.pose.b, 1e-2f);
		EXPECT_NEAR(fit->pose.tx, s.truth.pose.tx, 1e-2f);
		EXPECT_NEAR(fit->pose.ty, s.truth.pose.ty, 1e-2f);
		ASSERT_EQ(fit->coefficients.size(), 8u);
		for (std::size_t k = 0; k < 8; ++k)
			EXPECT_NEAR(fit->coefficients[k], s.truth.coefficients[k], 1e-5f) << "mode " << k;
		const auto shown = synthesiseShape(m, *fit);
		ASSERT_TRUE(shown);
		EXPECT_LT(pointResidual(s.points, *shown)->maxPx, 1e-2f);
	}
}

TEST(ShapeModel, LearnedModelSpansTheKnownOne)
{
	const ShapeModel truth = knownModel(6);
	ShapeLearnOptions opt;
	opt.modes = 6;
	const auto learned = learnShapeModel(frames(truth, 300, 1), opt);
	ASSERT_TRUE(learned) << shapeModelErrorName(learned.error());
	ASSERT_EQ(learned->modes.size(), 6u);
	EXPECT_GT(learned->explainedVariance, 0.99f);
	EXPECT_NEAR(learned->referenceScale, 600.0f, 30.0f);
	/* Orthonormal modes, each orthogonal to the mean. */
	for (std::size_t a = 0; a < 6; ++a) {
		EXPECT_NEAR(dot(learned->modes[a], learned->mean), 0.0, 1e-4);
		for (std::size_t b = 0; b < 6; ++b)
			EXPECT_NEAR(dot(learned->modes[a], learned->modes[b]), a == b ? 1.0 : 0.0, 1e-5);
	}
	/* Unseen frames of the known model at new poses fit to well under a pixel. */
	std::mt19937 rng(99);
	float worst = 0;
	for (int i = 0; i < 50; ++i) {
		const Sample s = sample(truth, rng);
		const auto fit = fitShapeModel(*learned, s.points);
		ASSERT_TRUE(fit);
		worst = std::max(worst, pointResidual(s.points, *synthesiseShape(*learned, *fit))->maxPx);
	}
	EXPECT_LT(worst, 0.3f);
	/* Five modes cannot hold six. */
	opt.modes = 5;
	const auto fewer = learnShapeModel(frames(truth, 300, 1), opt);
	ASSERT_TRUE(fewer);
	float worstFewer = 0;
	for (int i = 0; i < 50; ++i) {
		const Sample s = sample(truth, rng);
		worstFewer = std::max(worstFewer,
				      pointResidual(s.points, *synthesiseShape(*fewer, *fitShapeModel(*fewer, s.points)))->maxPx);
	}
	EXPECT_GT(worstFewer, 5.0f * worst);
}

TEST(ShapeModel, VarianceFractionChoosesK)
{
	const ShapeModel truth = knownModel(6);
	ShapeLearnOptions opt;
	opt.modes = 0;
	opt.varianceFraction = 0.999;
	opt.maxModes = 20;
	const auto learned = learnShapeModel(frames(truth, 300, 2), opt);
	ASSERT_TRUE(learned);
	/* Six modes carry the variance (up to second-order Procrustes terms). */
	EXPECT_GE(learned->modes.size(), 6u);
	EXPECT_LE(learned->modes.size(), 8u);
	opt.varianceFraction = 0.5;
	EXPECT_LT(learnShapeModel(frames(truth, 300, 2), opt)->modes.size(), 6u);
}

TEST(ShapeModel, OutOfModelPointShowsInTheResidual)
{
	const ShapeModel m = knownModel(8);
	std::mt19937 rng(8);
	Sample s = sample(m, rng);
	s.points[lm::kMouthCornerLeft] += Point(6.0f, -3.0f);
	const auto fit = fitShapeModel(m, s.points);
	ASSERT_TRUE(fit);
	const auto r = pointResidual(s.points, *synthesiseShape(m, *fit));
	ASSERT_TRUE(r);
	EXPECT_EQ(r->worstPoint, lm::kMouthCornerLeft);
	EXPECT_GT(r->maxPx, 3.0f);
	const auto over = pointsOverBound(*r, 2.0f);
	ASSERT_FALSE(over.empty());
	EXPECT_NE(std::find(over.begin(), over.end(), lm::kMouthCornerLeft), over.end());
	EXPECT_LT(over.size(), 5u);
}

TEST(ShapeModel, LearningIsDeterministic)
{
	const ShapeModel truth = knownModel(10);
	const auto f = frames(truth, 120, 3);
	ShapeLearnOptions opt;
	opt.modes = 10;
	const auto a = learnShapeModel(f, opt), b = learnShapeModel(f, opt);
	ASSERT_TRUE(a && b);
	EXPECT_EQ(std::memcmp(a->mean.data(), b->mean.data(), sizeof(ShapeVector)), 0);
	ASSERT_EQ(a->modes.size(), b->modes.size());
	for (std::size_t k = 0; k < a->modes.size(); ++k) {
		EXPECT_EQ(std::memcmp(a->modes[k].data(), b->modes[k].data(), sizeof(ShapeVector)), 0);
		/* The sign convention: the largest-magnitude component is positive. */
		float big = 0;
		for (float v : a->modes[k])
			if (std::abs(v) > std::abs(big))
				big = v;
		EXPECT_GT(big, 0.0f);
	}
	EXPECT_EQ(a->sd, b->sd);
	const auto qa = quantiseShapeModel(*a, {}), qb = quantiseShapeModel(*b, {});
	ASSERT_TRUE(qa && qb);
	EXPECT_EQ(qa->mean, qb->mean);
	EXPECT_EQ(qa->modes, qb->modes);
	EXPECT_EQ(qa->coefficientSteps, qb->coefficientSteps);
}

TEST(ShapeModel, TheMeanIsCanonical)
{
	const ShapeModel truth = knownModel(4);
	const auto learned = learnShapeModel(frames(truth, 60, 4), { .modes = 4 });
	ASSERT_TRUE(learned);
	double cx = 0, cy = 0, ly = 0, ry = 0, lx = 0, rx = 0;
	for (std::size_t i = 0; i < kFeaturePointCount; ++i) {
		cx += learned->mean[2 * i];
		cy += learned->mean[2 * i + 1];
	}
	for (std::size_t i = lm::kEyeLeftFirst; i <= lm::kEyeLeftLast; ++i) {
		lx += learned->mean[2 * i];
		ly += learned->mean[2 * i + 1];
	}
	for (std::size_t i = lm::kEyeRightFirst; i <= lm::kEyeRightLast; ++i) {
		rx += learned->mean[2 * i];
		ry += learned->mean[2 * i + 1];
	}
	EXPECT_NEAR(cx, 0.0, 1e-5);
	EXPECT_NEAR(cy, 0.0, 1e-5);
	EXPECT_NEAR(ly, ry, 1e-5);
	EXPECT_LT(lx, rx);
	EXPECT_NEAR(dot(learned->mean, learned->mean), 1.0, 1e-5);
}

TEST(ShapeModel, QuantisedSynthesisIsBitIdenticalAndClose)
{
	const ShapeModel truth = knownModel(10);
	const auto learned = learnShapeModel(frames(truth, 200, 6), { .modes = 10 });
	ASSERT_TRUE(learned);
	ShapeQuantisation q;
	q.coefficientStep = 0.25f;
	q.poseScaleStep = 1.0f;
	q.translationStep = 0.5f;
	const auto qm = quantiseShapeModel(*learned, q);
	ASSERT_TRUE(qm);
	EXPECT_EQ(qm->translationStep, 512);
	EXPECT_EQ(qm->poseScaleStep, 256);
	/* The sender fits with the model as the receiver has it. */
	const auto sent = dequantiseShapeModel(*qm);
	ASSERT_TRUE(sent);
	std::mt19937 rng(12);
	for (int i = 0; i < 30; ++i) {
		const Sample s = sample(truth, rng);
		const auto fit = fitShapeModel(*sent, s.points);
		ASSERT_TRUE(fit);
		const auto code = quantiseShapeFit(*qm, *fit);
		ASSERT_TRUE(code) << shapeModelErrorName(code.error());
		const auto first = synthesiseQuantisedCoords(*qm, *code);
		const auto second = synthesiseQuantisedCoords(*qm, *code);
		ASSERT_TRUE(first && second);
		EXPECT_EQ(*first, *second);
		/* A copy of the model (what the receiver decoded) gives the same bits. */
		const QuantisedShapeModel copy = *qm;
		EXPECT_EQ(*synthesiseQuantisedCoords(copy, *code), *first);
		/* Within the quantisation error of the float fit: steps of 0.25 px RMS x 10 modes, 0.25 px, ~0.2 px. */
		const auto shown = synthesiseQuantised(*qm, *code);
		ASSERT_TRUE(shown);
		EXPECT_LT(pointResidual(*synthesiseShape(*sent, *fit), *shown)->maxPx, 1.5f);
		/* The dequantised fit through the float path agrees to float rounding. */
		const auto back = dequantiseShapeFit(*qm, *code);
		ASSERT_TRUE(back);
		EXPECT_LT(pointResidual(*synthesiseShape(*sent, *back), *shown)->maxPx, 2e-3f);
	}
}

TEST(ShapeModel, FewerModeBitsAreMultiplesAndStayClose)
{
	const ShapeModel truth = knownModel(8);
	const auto learned = learnShapeModel(frames(truth, 200, 9), { .modes = 8 });
	ASSERT_TRUE(learned);
	ShapeQuantisation q;
	q.coefficientStep = 0.25f;
	const auto full = quantiseShapeModel(*learned, q);
	q.modeBits = 10;
	const auto ten = quantiseShapeModel(*learned, q);
	ASSERT_TRUE(full && ten);
	EXPECT_EQ(ten->mean, full->mean);
	for (const auto &mode : ten->modes)
		for (int16_t v : mode)
			EXPECT_EQ(v % 64, 0);
	std::mt19937 rng(21);
	for (int i = 0; i < 20; ++i) {
		const Sample s = sample(truth, rng);
		const auto a = quantiseShapeFit(*full, *fitShapeModel(*dequantiseShapeModel(*full), s.points));
		const auto b = quantiseShapeFit(*ten, *fitShapeModel(*dequantiseShapeModel(*ten), s.points));
		ASSERT_TRUE(a && b);
		EXPECT_LT(pointResidual(*synthesiseQuantised(*full, *a), *synthesiseQuantised(*ten, *b))->maxPx, 0.5f);
	}
	q.modeBits = 7;
	EXPECT_EQ(quantiseShapeModel(*learned, q).error(), ShapeModelError::BadOptions);
}

TEST(ShapeModel, QuantisedSynthesisGoldenValue)
{
	/* One mode; hand-computed: shape_0 = 0.5 + 512 * 2^-10 * 0.5 = 0.75; x_0 = 400 * 0.75 + 10 * 0.5 = 305 px. */
	QuantisedShapeModel m;
	m.mean[0] = 16384;
	m.mean[3] = -8192; /* y_1 = -0.25 */
	std::array<int16_t, kShapeDims> mode{};
	mode[0] = 16384;
	m.modes.push_back(mode);
	m.coefficientSteps = { 1024 };
	m.sd = { 0 };
	m.poseScaleStep = 256;
	m.translationStep = 512;
	QuantisedShape s;
	s.a = 400;
	s.b = 0;
	s.tx = 10;
	s.ty = -4;
	s.coefficients = { 512 };
	const auto coords = synthesiseQuantisedCoords(m, s);
	ASSERT_TRUE(coords);
	EXPECT_EQ((*coords)[0], 305 * 1024);
	EXPECT_EQ((*coords)[1], -2 * 1024);
	EXPECT_EQ((*coords)[2], 5 * 1024);
	EXPECT_EQ((*coords)[3], -100 * 1024 - 2 * 1024);
	/* Rotation by 90 degrees: x' = -b y, y' = b x. */
	s.a = 0;
	s.b = 400;
	const auto turned = synthesiseQuantisedCoords(m, s);
	ASSERT_TRUE(turned);
	EXPECT_EQ((*turned)[0], 5 * 1024);
	EXPECT_EQ((*turned)[1], 300 * 1024 - 2 * 1024);
	EXPECT_EQ((*turned)[2], 100 * 1024 + 5 * 1024);
	const auto points = synthesiseQuantised(m, s);
	ASSERT_TRUE(points);
	EXPECT_EQ((*points)[1], Point(105.0f, -2.0f));
	EXPECT_EQ(quantisedShapeModelBytes(1), 569u);
	EXPECT_EQ(quantisedShapeModelBytes(10), 285u + 2840u);
	EXPECT_EQ(quantisedShapeModelBytes(16, 10), 285u + 16u * 179u);
}

TEST(ShapeModel, DegenerateInputsAreErrors)
{
	const ShapeModel truth = knownModel(6);
	const auto f = frames(truth, 20, 7);

	EXPECT_EQ(learnShapeModel(std::span<const FeatureVector>{}).error(), ShapeModelError::TooFewFrames);
	EXPECT_EQ(learnShapeModel(std::span(f.data(), 1)).error(), ShapeModelError::TooFewFrames);
	EXPECT_EQ(learnShapeModel(std::span(f.data(), 6), { .modes = 6 }).error(), ShapeModelError::TooFewFrames);
	EXPECT_TRUE(learnShapeModel(std::span(f.data(), 7), { .modes = 6 }));

	const std::vector<FeatureVector> same(30, f[0]);
	EXPECT_EQ(learnShapeModel(same, { .modes = 4 }).error(), ShapeModelError::NoVariation);

	std::vector<FeatureVector> nan = f;
	nan[3][10].y = std::numeric_limits<float>::quiet_NaN();
	EXPECT_EQ(learnShapeModel(nan, { .modes = 4 }).error(), ShapeModelError::NonFinite);
	nan[3][10].y = std::numeric_limits<float>::infinity();
	EXPECT_EQ(learnShapeModel(nan, { .modes = 4 }).error(), ShapeModelError::NonFinite);

	std::vector<FeatureVector> collapsed = f;
	collapsed[2].fill(Point(5.0f, 5.0f));
	EXPECT_EQ(learnShapeModel(collapsed, { .modes = 4 }).error(), ShapeModelError::DegenerateShape);

	EXPECT_EQ(learnShapeModel(f, { .modes = kMaxShapeModes + 1 }).error(), ShapeModelError::BadOptions);
	EXPECT_EQ(learnShapeModel(f, { .modes = 0, .varianceFraction = 1.5 }).error(), ShapeModelError::BadOptions);
	EXPECT_EQ(learnShapeModel(f, { .modes = 4, .procrustesIterations = 0 }).error(), ShapeModelError::BadOptions);

	/* Fewer modes than asked when the frames span fewer: 6 true modes, 10 asked, 20 frames. */
	const auto capped = learnShapeModel(f, { .modes = 10 });
	ASSERT_TRUE(capped);
	EXPECT_LE(capped->modes.size(), 10u);

	FeatureVector bad = f[0];
	bad[0].x = std::numeric_limits<float>::quiet_NaN();
	EXPECT_EQ(fitShapeModel(truth, bad).error(), ShapeModelError::NonFinite);
	FeatureVector point{};
	point.fill(Point(3.0f, 4.0f));
	EXPECT_EQ(fitShapeModel(truth, point).error(), ShapeModelError::DegenerateShape);
	EXPECT_EQ(fitShapeModel(truth, f[0], 0).error(), ShapeModelError::BadOptions);
	ShapeModel broken = truth;
	broken.sd.pop_back();
	EXPECT_EQ(fitShapeModel(broken, f[0]).error(), ShapeModelError::BadModel);
	EXPECT_EQ(pointResidual(bad, f[0]).error(), ShapeModelError::NonFinite);

	/* The fixed-point side. */
	ShapeQuantisation q;
	q.translationStep = 0.0f;
	EXPECT_EQ(quantiseShapeModel(truth, q).error(), ShapeModelError::BadOptions);
	q = {};
	ShapeModel noScale = truth;
	noScale.referenceScale = 0.0f;
	EXPECT_EQ(quantiseShapeModel(noScale, q).error(), ShapeModelError::BadModel);
	const auto qm = quantiseShapeModel(truth, q);
	ASSERT_TRUE(qm);
	ShapeFit fit = *fitShapeModel(truth, f[0]);
	ShapeFit nanFit = fit;
	nanFit.pose.tx = std::numeric_limits<float>::quiet_NaN();
	EXPECT_EQ(quantiseShapeFit(*qm, nanFit).error(), ShapeModelError::NonFinite);
	ShapeFit huge = fit;
	huge.coefficients[0] = 1e6f;
	EXPECT_EQ(quantiseShapeFit(*qm, huge).error(), ShapeModelError::OutOfRange);
	huge = fit;
	huge.pose.a = 1e9f;
	EXPECT_EQ(quantiseShapeFit(*qm, huge).error(), ShapeModelError::OutOfRange);
	ShapeFit shortFit = fit;
	shortFit.coefficients.pop_back();
	EXPECT_EQ(quantiseShapeFit(*qm, shortFit).error(), ShapeModelError::BadModel);

	QuantisedShape code = *quantiseShapeFit(*qm, fit);
	QuantisedShape far = code;
	far.coefficients[0] = std::numeric_limits<int32_t>::max();
	EXPECT_EQ(synthesiseQuantisedCoords(*qm, far).error(), ShapeModelError::OutOfRange);
	far = code;
	far.a = std::numeric_limits<int32_t>::min();
	EXPECT_EQ(synthesiseQuantisedCoords(*qm, far).error(), ShapeModelError::OutOfRange);
	far = code;
	far.tx = std::numeric_limits<int32_t>::max();
	EXPECT_EQ(synthesiseQuantisedCoords(*qm, far).error(), ShapeModelError::OutOfRange);
	far = code;
	far.coefficients.push_back(0);
	EXPECT_EQ(synthesiseQuantisedCoords(*qm, far).error(), ShapeModelError::BadModel);
	QuantisedShapeModel zeroStep = *qm;
	zeroStep.coefficientSteps[0] = 0;
	EXPECT_EQ(synthesiseQuantisedCoords(zeroStep, code).error(), ShapeModelError::BadModel);
	EXPECT_EQ(dequantiseShapeModel(zeroStep).error(), ShapeModelError::BadModel);
	EXPECT_TRUE(synthesiseQuantisedCoords(*qm, code));
}
