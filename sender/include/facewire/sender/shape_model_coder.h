/* SPDX-License-Identifier: MIT */
/* The sender's shape model stage: learns the session's model from its keyframes, and codes keyframes with it. */
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "facewire/common/landmarks.h"
#include "facewire/common/shape_model.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/model_record_coding.h"

namespace facewire::sender {

struct ShapeModelCoderConfig {
	/* Keyframes measured before the first model is learned. */
	std::size_t learnAfter = 32;
	/* The newest this many keyframes are what a model is (re)learned from. */
	std::size_t maxTraining = 1500;
	/* docs/shape-model.md's recommendation: K 16, 10-bit modes, 0.25 px coefficient steps, 0.5 px translation, 2 px/unit scale. */
	std::size_t modes = 16;
	int modeBits = 10;
	float coefficientStepPx = 0.25f;
	float translationStepPx = 0.5f;
	float poseScaleStep = 2.0f;
	/* A point the model misses by more than this (px, on either axis) goes as a residual. */
	float residualBoundPx = 1.5f;
	/*
	 * Re-learn when more than this share of the last relearnWindow coded
	 * keyframes needed a residual, and relearnMinNew keyframes came since
	 * the last model: a model of the first seconds misses the motions a call
	 * makes later (docs/shape-model.md).
	 */
	double relearnShare = 0.3;
	std::size_t relearnWindow = 24;
	std::size_t relearnMinNew = 48;
};

/* A model ready to go on the wire. */
struct LearnedShapeModel {
	uint8_t id = 0;			/* 1..255, +1 per model (wrapping to 1) */
	std::vector<uint8_t> object;	/* encodeShapeModelObject's bytes */
	protocol::ModelRecordPriors priors;
	std::size_t trainingFrames = 0;
};

struct ShapeModelCoderStats {
	uint64_t modelsLearned = 0;
	uint64_t learnFailures = 0;
	uint64_t modelRecords = 0;	/* keyframes coded with a model */
	uint64_t residualRecords = 0;	/* ... of which with a residual */
	uint64_t residualPoints = 0;
	uint64_t fitFailures = 0;	/* keyframes that went as POINTS: the fit or its codes failed */
};

/*
 * Pure over plain data: keyframes' measured points in, models and coded
 * records out. What a record's coordinates are is what the receiver will
 * show (the integer synthesis plus the residual), so the sender's next
 * prediction agrees with the receiver's bit for bit.
 */
class ShapeModelCoder
{
public:
	/* quantStep: the SESSION's coordinate step, 1/1024 px. */
	ShapeModelCoder(const ShapeModelCoderConfig &config, uint16_t quantStep);

	/* A keyframe was measured: it joins the training set; a new model comes back when one is due. */
	std::optional<LearnedShapeModel> observe(const common::FeatureVector &points);

	/*
	 * The keyframe coded with model `id` (one observe() returned, still
	 * held: the current or the one before): its codes, the residual, and the
	 * coordinates they give. Without that model, or when the fit fails, the
	 * plain record of the measured points (counted).
	 */
	protocol::KeyframeRecord code(uint32_t frame, const common::FeatureVector &points, uint8_t id);

	const ShapeModelCoderStats &stats() const { return stats_; }
	/* The newest model's id; 0 before the first. */
	uint8_t currentId() const { return models_.empty() ? 0 : models_.back().id; }

private:
	struct Held {
		uint8_t id;
		common::QuantisedShapeModel quantised;
		common::ShapeModel fitting;	/* dequantised: what the fit runs on */
	};
	std::optional<LearnedShapeModel> learn();
	bool fitCodes(const Held &m, const common::FeatureVector &points, std::vector<int32_t> &codes,
		      std::vector<int32_t> &coords) const;

	ShapeModelCoderConfig config_;
	uint16_t quantStep_;
	std::deque<common::FeatureVector> training_;
	std::size_t sinceLearn_ = 0;
	std::deque<bool> recentResidual_;
	std::deque<Held> models_;	/* the current one last; at most two */
	uint8_t nextId_ = 1;
	ShapeModelCoderStats stats_;
};

} /* namespace facewire::sender */
