/* SPDX-License-Identifier: MIT */
/* The sender's shape model stage. */
#include "facewire/sender/shape_model_coder.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "facewire/common/quantization.h"
#include "facewire/protocol/int_prior.h"
#include "facewire/protocol/shape_model_object.h"

namespace facewire::sender {

namespace proto = facewire::protocol;

namespace {

proto::ShapeModelObject toObject(const common::QuantisedShapeModel &q, int modeBits, const proto::ModelRecordPriors &priors)
{
	proto::ShapeModelObject o;
	o.pointCount = static_cast<uint8_t>(common::kFeaturePointCount);
	o.modeBits = static_cast<uint8_t>(modeBits);
	o.mean.assign(q.mean.begin(), q.mean.end());
	for (const auto &m : q.modes)
		o.modes.emplace_back(m.begin(), m.end());
	o.coefficientSteps = q.coefficientSteps;
	o.sd = q.sd;
	o.poseScaleStep = q.poseScaleStep;
	o.translationStep = q.translationStep;
	o.priors = priors;
	return o;
}

/* The residual's share of zero decisions as a prior byte (int_prior.h's rule for one context). */
uint8_t flagPrior(uint64_t zeros, uint64_t n)
{
	const uint64_t v = (256 * (2 * zeros + 1) + (n + 1)) / (2 * (n + 1));
	return static_cast<uint8_t>(std::clamp<uint64_t>(v, 1, 255));
}

} /* namespace */

ShapeModelCoder::ShapeModelCoder(const ShapeModelCoderConfig &config, uint16_t quantStep)
	: config_(config), quantStep_(quantStep)
{
}

std::optional<LearnedShapeModel> ShapeModelCoder::observe(const common::FeatureVector &points)
{
	for (const common::Point &p : points)
		if (!std::isfinite(p.x) || !std::isfinite(p.y))
			return std::nullopt;
	training_.push_back(points);
	while (training_.size() > config_.maxTraining)
		training_.pop_front();
	sinceLearn_++;

	bool due = false;
	if (models_.empty()) {
		due = training_.size() >= std::max<std::size_t>(config_.learnAfter, config_.modes + 1);
	} else if (sinceLearn_ >= config_.relearnMinNew && recentResidual_.size() >= config_.relearnWindow) {
		const auto withResidual = std::count(recentResidual_.begin(), recentResidual_.end(), true);
		due = static_cast<double>(withResidual) > config_.relearnShare * static_cast<double>(recentResidual_.size());
	}
	if (!due)
		return std::nullopt;
	sinceLearn_ = 0;
	return learn();
}

std::optional<LearnedShapeModel> ShapeModelCoder::learn()
{
	const std::vector<common::FeatureVector> frames(training_.begin(), training_.end());
	common::ShapeLearnOptions lo;
	lo.modes = config_.modes;
	auto model = common::learnShapeModel(frames, lo);
	common::ShapeQuantisation q;
	q.mode = common::ShapeQuantisation::CoefficientStep::Pixels;
	q.coefficientStep = config_.coefficientStepPx;
	q.translationStep = config_.translationStepPx;
	q.poseScaleStep = config_.poseScaleStep;
	q.modeBits = config_.modeBits;
	auto quantised = model ? common::quantiseShapeModel(*model, q) : unexpected(model.error());
	auto fitting = quantised ? common::dequantiseShapeModel(*quantised) : unexpected(quantised.error());
	if (!fitting) {
		stats_.learnFailures++;
		return std::nullopt;
	}
	Held held{ nextId_, std::move(*quantised), std::move(*fitting) };

	/*
	 * The priors are the training keyframes coded with this model, each
	 * predicted from the one before: what the records will look like.
	 */
	const std::size_t fields = 4 + held.quantised.modes.size();
	std::vector<std::vector<int32_t>> samples(fields);
	std::vector<int32_t> counts, gaps, deltas;
	uint64_t noResidual = 0, coded = 0;
	std::vector<int32_t> previous;
	for (const common::FeatureVector &f : frames) {
		std::vector<int32_t> codes, coords;
		if (!fitCodes(held, f, codes, coords)) {
			previous.clear();
			continue;
		}
		if (previous.size() == codes.size())
			for (std::size_t i = 0; i < fields; i++)
				samples[i].push_back(codes[i] - previous[i]);
		previous = codes;
		const std::vector<int32_t> measured = common::quantise(f, static_cast<float>(quantStep_) / 1024.0f);
		const float step = static_cast<float>(quantStep_) / 1024.0f;
		int last = -1, count = 0;
		for (std::size_t p = 0; p < common::kFeaturePointCount; p++) {
			const int32_t dx = measured[2 * p] - coords[2 * p], dy = measured[2 * p + 1] - coords[2 * p + 1];
			if (static_cast<float>(std::max(std::abs(dx), std::abs(dy))) * step <= config_.residualBoundPx)
				continue;
			gaps.push_back(static_cast<int32_t>(p) - last - 1);
			deltas.push_back(dx);
			deltas.push_back(dy);
			last = static_cast<int>(p);
			count++;
		}
		coded++;
		if (count == 0)
			noResidual++;
		else
			counts.push_back(count - 1);
	}
	proto::ModelRecordPriors priors;
	for (std::size_t i = 0; i < 4; i++)
		priors.pose[i] = proto::learnPrior(samples[i]);
	for (std::size_t i = 4; i < fields; i++)
		priors.coefficients.push_back(proto::learnPrior(samples[i]));
	priors.residualFlag = flagPrior(noResidual, coded);
	priors.residualCount = proto::learnPrior(counts);
	priors.residualGap = proto::learnPrior(gaps);
	priors.residualDelta = proto::learnPrior(deltas);

	auto object = proto::encodeShapeModelObject(toObject(held.quantised, config_.modeBits, priors));
	if (!object) {
		stats_.learnFailures++;
		return std::nullopt;
	}
	LearnedShapeModel out{ held.id, std::move(*object), std::move(priors), frames.size() };
	models_.push_back(std::move(held));
	while (models_.size() > 2)
		models_.pop_front();
	nextId_ = nextId_ == 255 ? 1 : static_cast<uint8_t>(nextId_ + 1);
	recentResidual_.clear();
	stats_.modelsLearned++;
	return out;
}

bool ShapeModelCoder::fitCodes(const Held &m, const common::FeatureVector &points, std::vector<int32_t> &codes,
			       std::vector<int32_t> &coords) const
{
	auto fit = common::fitShapeModel(m.fitting, points);
	auto shape = fit ? common::quantiseShapeFit(m.quantised, *fit) : unexpected(fit.error());
	auto synth = shape ? common::synthesiseQuantisedCoords(m.quantised, *shape) : unexpected(shape.error());
	auto c = synth ? common::toCoordinateCodes(*synth, quantStep_) : unexpected(synth.error());
	if (!c)
		return false;
	codes = { shape->a, shape->b, shape->tx, shape->ty };
	codes.insert(codes.end(), shape->coefficients.begin(), shape->coefficients.end());
	coords = std::move(*c);
	return true;
}

proto::KeyframeRecord ShapeModelCoder::code(uint32_t frame, const common::FeatureVector &points, uint8_t id)
{
	proto::KeyframeRecord plain{ frame, common::quantise(points, static_cast<float>(quantStep_) / 1024.0f) };
	auto it = std::find_if(models_.begin(), models_.end(), [id](const Held &h) { return h.id == id; });
	if (it == models_.end())
		return plain;
	std::vector<int32_t> codes, coords;
	if (!fitCodes(*it, points, codes, coords)) {
		stats_.fitFailures++;
		return plain;
	}
	const float step = static_cast<float>(quantStep_) / 1024.0f;
	proto::KeyframeModelCodes m;
	m.tag = static_cast<uint8_t>(id % proto::kModelTags);
	m.codes = std::move(codes);
	for (std::size_t p = 0; p < common::kFeaturePointCount; p++) {
		const int32_t dx = plain.coords[2 * p] - coords[2 * p], dy = plain.coords[2 * p + 1] - coords[2 * p + 1];
		if (static_cast<float>(std::max(std::abs(dx), std::abs(dy))) * step <= config_.residualBoundPx)
			continue;
		m.residual.push_back({ static_cast<uint8_t>(p), dx, dy });
		coords[2 * p] = plain.coords[2 * p];
		coords[2 * p + 1] = plain.coords[2 * p + 1];
	}
	stats_.modelRecords++;
	stats_.residualPoints += m.residual.size();
	if (!m.residual.empty())
		stats_.residualRecords++;
	if (id == currentId()) {
		recentResidual_.push_back(!m.residual.empty());
		while (recentResidual_.size() > config_.relearnWindow)
			recentResidual_.pop_front();
	}
	return proto::KeyframeRecord{ frame, std::move(coords), std::move(m) };
}

} /* namespace facewire::sender */
