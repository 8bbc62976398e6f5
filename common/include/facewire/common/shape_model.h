/* SPDX-License-Identifier: MIT */
/* A point distribution model of the feature vector: a similarity pose plus K linear modes, learned from a session's first seconds. */
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "facewire/common/landmarks.h"
#include "facewire/common/result.h"
#include "facewire/common/similarity_transform.h"

namespace facewire::common {

/*
 * Shape vectors are laid out x0, y0, x1, y1, ... in feature-vector order
 * (2 * kFeaturePointCount values), as quantise() lays out coordinates.
 *
 * The model frame: a shape is centred (centroid at 0) and of unit norm (the
 * 140 values, as one vector, have length 1), turned so that the two eye
 * centres of the mean lie on a horizontal line, image-left eye at smaller x.
 * A frame's points are
 *
 *     points = pose(mean + sum_k c_k * mode_k)
 *
 * with pose a SimilarityTransform (x' = a x - b y + tx, y' = b x + a y + ty):
 * s = sqrt(a^2 + b^2) is px per unit of the model frame (about 7.5 x the
 * inter-ocular distance: ~900 for the clips' 110-130 px), atan2(b, a) the
 * head's roll in the image.
 * Coefficients c_k are in model-frame units; a step of c_k by d moves the
 * points by s * d * |mode_k| = s * d px in total (the mode has unit norm), so
 * by s * d / sqrt(70) px RMS per point.
 *
 * Modes are orthonormal and orthogonal to the four pose directions (the two
 * translations, the mean itself and the mean turned by 90 degrees): the
 * training shapes are aligned into the tangent space of the mean (generalised
 * Procrustes), so pose and coefficients do not trade against each other.
 */
inline constexpr std::size_t kShapeDims = 2 * kFeaturePointCount;
/* Upper bound on K: the integer synthesis below sums at most this many products without overflow. */
inline constexpr std::size_t kMaxShapeModes = 32;

using ShapeVector = std::array<float, kShapeDims>;

enum class ShapeModelError {
	TooFewFrames,     /* fewer training frames than modes + 1 (or than 2) */
	NonFinite,        /* a NaN or infinite value in the input */
	DegenerateShape,  /* all points of a frame (or of the mean) coincide */
	NoVariation,      /* the training frames do not differ once aligned: no mode to learn */
	BadOptions,       /* an option out of its documented range */
	BadModel,         /* a model whose sizes disagree, or a mode/step out of range */
	OutOfRange,       /* a value does not fit its fixed-point field */
};

const char *shapeModelErrorName(ShapeModelError e);

/* The model as learned, in float (what the sender keeps; see QuantisedShapeModel for what is sent). */
struct ShapeModel {
	ShapeVector mean{};
	/* K orthonormal modes, largest variance first; each one's largest-magnitude component is positive. */
	std::vector<ShapeVector> modes;
	/* Standard deviation of each mode's coefficient over the training frames (model-frame units). */
	std::vector<float> sd;
	/* Mean pose scale s over the training frames (px per model-frame unit). */
	float referenceScale = 0.0f;
	/* Share of the aligned training frames' variance the K modes explain (0..1). */
	float explainedVariance = 0.0f;
	int trainingFrames = 0;
};

struct ShapeLearnOptions {
	/* Fixed K; 0: the fewest modes that explain varianceFraction of the variance. */
	std::size_t modes = 10;
	/* With modes == 0 only, in (0, 1]. */
	double varianceFraction = 0.98;
	/* With modes == 0 only: K is at most this (1..kMaxShapeModes). */
	std::size_t maxModes = 20;
	/* Generalised Procrustes: at most this many re-estimates of the mean (1..100); stops earlier once it moves < 1e-9. */
	int procrustesIterations = 20;
};

/*
 * Generalised Procrustes alignment of the frames to their mean, then PCA of
 * the aligned shapes (covariance eigenvectors, in double). Deterministic: the
 * same frames give the same model, bit for bit. Modes whose standard deviation
 * is below 1e-6 model-frame units (numerical noise; e.g. more modes asked for
 * than the frames span) are not kept, so K may come out smaller than asked;
 * none left is NoVariation. Errors: TooFewFrames (fewer than 2 frames, or than
 * a fixed K + 1), NonFinite, DegenerateShape, BadOptions.
 */
Result<ShapeModel, ShapeModelError> learnShapeModel(std::span<const FeatureVector> frames,
						    const ShapeLearnOptions &options = {});

struct ShapeFit {
	SimilarityTransform pose;
	std::vector<float> coefficients; /* one per mode */
};

/*
 * Least squares |points - pose(mean + modes * c)|^2 by alternation: the
 * pose by closed-form similarity from the current model shape to the points,
 * then c by projection of the points brought back into the model frame
 * (exact for an orthonormal model; the model as transmitted is orthonormal to
 * ~1e-4, close enough). `iterations` (1..20) rounds; for a shape inside the
 * model one round is already exact, since the modes are orthogonal to the
 * pose directions. Errors: NonFinite, DegenerateShape, BadModel, BadOptions.
 */
Result<ShapeFit, ShapeModelError> fitShapeModel(const ShapeModel &model, const FeatureVector &points,
						int iterations = 2);

/* pose(mean + modes * c), in float. BadModel when c does not have one value per mode. */
Result<FeatureVector, ShapeModelError> synthesiseShape(const ShapeModel &model, const ShapeFit &fit);

/* measured - shown, point by point. */
struct PointResidual {
	std::array<Point, kFeaturePointCount> delta{};
	float maxPx = 0.0f;  /* the largest |delta| */
	float meanPx = 0.0f; /* the mean |delta| */
	std::size_t worstPoint = 0;
};

/* Residual of what the receiver shows against what was measured; NonFinite if either holds a NaN. */
Result<PointResidual, ShapeModelError> pointResidual(const FeatureVector &measured, const FeatureVector &shown);

/* Points whose |delta| exceeds bound, in index order: what a residual record would carry. */
std::vector<std::size_t> pointsOverBound(const PointResidual &residual, float bound);

/*
 * The model as transmitted: every value the receiver needs, in fixed point.
 * The receiver synthesises from exactly these integers (synthesiseQuantised,
 * integer arithmetic only), and so must the sender for anything that depends
 * on what the receiver shows (the residual decision, prediction of the next
 * keyframe); the sender fits with dequantiseShapeModel() of it (float: the
 * fit need not be bit-exact, only the synthesis is).
 *
 * Mode values may be rounded to fewer bits (ShapeQuantisation::modeBits:
 * multiples of 2^(16 - bits), so that b bits per value carry them); the mean
 * always keeps 16 (it is scaled by the whole face, ~900 px per unit, so 2^-15
 * is already ~0.03 px).
 *
 * Wire size for K modes of b bits: 140 * 2 (mean) + K * ceil(140 * b / 8)
 * (modes) + K * 2 (coefficient steps) + K * 2 (sd) + 2 + 2 (pose steps) + 1
 * (K) bytes = 285 + K * (4 + ceil(17.5 b)): 285 + 284 K at 16 bits, 285 +
 * 179 K at 10. Serialising it is protocol/'s business.
 */
inline constexpr int kModelFracBits = 15;       /* mean and modes: int16 in units of 2^-15 */
inline constexpr int kCoefficientStepFracBits = 20; /* coefficient step: u16 in units of 2^-20 model-frame units */
inline constexpr int kSdFracBits = 16;          /* sd: u16 in units of 2^-16 model-frame units (informative) */
inline constexpr int kPoseScaleStepFracBits = 8; /* a, b step: u16 in units of 2^-8 px per model-frame unit */
inline constexpr int kTranslationStepFracBits = 10; /* tx, ty step: u16 in 1/1024 px, as SESSION's quant step */
inline constexpr int kOutputFracBits = 10;      /* synthesised coordinates: units of 1/1024 px */
/* |code * step| of a coefficient at most 1 model-frame unit (the norm of the whole shape). */
inline constexpr int64_t kMaxCoefficientValue = int64_t{ 1 } << kCoefficientStepFracBits;
/* |a|, |b| at most 2^16 px per unit: a face ~100x the size of a 4K frame. */
inline constexpr int64_t kMaxPoseScaleValue = int64_t{ 1 } << (16 + kPoseScaleStepFracBits);
/* |tx|, |ty| codes: the wire's coordinate range. */
inline constexpr int32_t kMaxTranslationCode = (1 << 28) - 1;

struct QuantisedShapeModel {
	std::array<int16_t, kShapeDims> mean{};
	std::vector<std::array<int16_t, kShapeDims>> modes;
	/* Per mode, > 0: dequantised c_k = code_k * coefficientSteps[k] * 2^-20. */
	std::vector<uint16_t> coefficientSteps;
	/* Per mode: the sd, 2^-16 units, for a receiver's plausibility checks only. */
	std::vector<uint16_t> sd;
	/* > 0: a = code_a * poseScaleStep * 2^-8 px per unit (b alike). */
	uint16_t poseScaleStep = 256;
	/* > 0: tx = code_tx * translationStep / 1024 px (ty alike). */
	uint16_t translationStep = 1024;
};

/* Wire size in bytes of a model with K modes of modeBits bits (formula above). */
constexpr std::size_t quantisedShapeModelBytes(std::size_t k, int modeBits = 16)
{
	return 285 + k * (4 + (kFeaturePointCount * 2 * static_cast<std::size_t>(modeBits) + 7) / 8);
}

/* How the sender chooses the steps (the results are what the model carries). */
struct ShapeQuantisation {
	enum class CoefficientStep {
		Pixels,     /* one step moves the points by coefficientStep px RMS per point at the reference scale */
		SdFraction, /* step_k = coefficientStep * sd_k */
	};
	CoefficientStep mode = CoefficientStep::Pixels;
	float coefficientStep = 0.5f;
	/* px per model-frame unit; rounded to 2^-8. */
	float poseScaleStep = 2.0f;
	/* px; rounded to 1/1024 (the session's quant step). */
	float translationStep = 1.0f;
	/* Bits per mode value (8..16): mode values rounded to multiples of 2^(16 - modeBits). 10 costs < 0.01 px (docs/shape-model.md). */
	int modeBits = 16;
};

/*
 * Rounds a learned model to the transmitted values; a step that rounds to
 * 0 or past u16 is clamped to 1..65535. Errors: BadModel (inconsistent sizes,
 * K > kMaxShapeModes, a non-finite value, Pixels steps without a reference
 * scale), BadOptions (a non-positive or non-finite step, modeBits outside 8..16).
 */
Result<QuantisedShapeModel, ShapeModelError> quantiseShapeModel(const ShapeModel &model, const ShapeQuantisation &q);

/* The float model made of the transmitted values (exact: every int16 / 2^15 is a float). referenceScale unknown: 0. */
Result<ShapeModel, ShapeModelError> dequantiseShapeModel(const QuantisedShapeModel &model);

/* A keyframe as coded: integers only. */
struct QuantisedShape {
	int32_t a = 0, b = 0;   /* units of poseScaleStep * 2^-8 px per model-frame unit */
	int32_t tx = 0, ty = 0; /* units of translationStep / 1024 px */
	std::vector<int32_t> coefficients;
};

/*
 * Rounds a fit (half away from zero) to the model's steps. Errors:
 * NonFinite (a NaN in the fit), BadModel (wrong coefficient count),
 * OutOfRange (a value past the limits above).
 */
Result<QuantisedShape, ShapeModelError> quantiseShapeFit(const QuantisedShapeModel &model, const ShapeFit &fit);

/* The real values the codes stand for (float; the pose and coefficients a decoder would report). */
Result<ShapeFit, ShapeModelError> dequantiseShapeFit(const QuantisedShapeModel &model, const QuantisedShape &shape);

/*
 * What the receiver shows for a coded keyframe, in integer arithmetic only
 * (int64, each rounding an explicit round-half-up shift), so that every
 * platform and compiler computes the same bits:
 *
 *   shape_j = mean_j << 20 + sum_k (code_k * step_k) * mode_kj      (units 2^-35)
 *   u_j     = round(shape_j / 2^11)                                  (units 2^-24)
 *   A = code_a * poseScaleStep, B = code_b * poseScaleStep           (units 2^-8 px)
 *   x_i = round((A u_2i - B u_2i+1) / 2^22) + code_tx * translationStep  (1/1024 px)
 *   y_i = round((B u_2i + A u_2i+1) / 2^22) + code_ty * translationStep
 *
 * Coordinates in 1/1024 px, x0, y0, x1, y1, ... Errors: BadModel, OutOfRange
 * (a code past the limits above, or a coordinate past +-2^30).
 */
Result<std::array<int32_t, kShapeDims>, ShapeModelError> synthesiseQuantisedCoords(const QuantisedShapeModel &model,
										   const QuantisedShape &shape);

/*
 * Synthesised coordinates (1/1024 px) in the session's coordinate steps of
 * quantStep/1024 px, as quantise() lays keyframes out: round(c / quantStep),
 * half away from zero, in integers, so that the sender and the receiver get
 * the same codes. BadOptions for a quantStep of 0.
 */
Result<std::vector<int32_t>, ShapeModelError> toCoordinateCodes(const std::array<int32_t, kShapeDims> &coords,
								uint16_t quantStep);

/* The same as points: coords / 1024 (exact in float for frames up to 16384 px). */
Result<FeatureVector, ShapeModelError> synthesiseQuantised(const QuantisedShapeModel &model, const QuantisedShape &shape);

} /* namespace facewire::common */
