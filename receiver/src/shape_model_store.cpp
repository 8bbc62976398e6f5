/* SPDX-License-Identifier: MIT */
/* ShapeModelObject -> QuantisedShapeModel, and synthesis of MODEL record codes through it. */
#include "facewire/receiver/shape_model_store.h"

#include <algorithm>

namespace facewire::receiver {

namespace proto = facewire::protocol;

namespace {

/* a, b, tx, ty before the coefficients. */
constexpr std::size_t kPoseCodes = 4;

} /* namespace */

std::optional<common::QuantisedShapeModel> toQuantisedShapeModel(const proto::ShapeModelObject &object)
{
	/* The synthesis lays shapes out as common's feature vector: any other point count has no meaning here. */
	if (object.pointCount != common::kFeaturePointCount || object.mean.size() != common::kShapeDims)
		return std::nullopt;
	const std::size_t k = object.modes.size();
	if (k == 0 || k > common::kMaxShapeModes || object.coefficientSteps.size() != k || object.sd.size() != k)
		return std::nullopt;
	if (object.poseScaleStep == 0 || object.translationStep == 0)
		return std::nullopt;

	common::QuantisedShapeModel m;
	std::copy(object.mean.begin(), object.mean.end(), m.mean.begin());
	m.modes.resize(k);
	for (std::size_t i = 0; i < k; i++) {
		if (object.modes[i].size() != common::kShapeDims || object.coefficientSteps[i] == 0)
			return std::nullopt;
		std::copy(object.modes[i].begin(), object.modes[i].end(), m.modes[i].begin());
	}
	m.coefficientSteps = object.coefficientSteps;
	m.sd = object.sd;
	m.poseScaleStep = object.poseScaleStep;
	m.translationStep = object.translationStep;
	return m;
}

bool ShapeModelStore::load(uint8_t tag, const proto::ShapeModelObject &object, uint16_t quantStep)
{
	if (tag >= byTag_.size())
		return false;
	/* Whatever held the tag goes, even when the new object is refused: the caller replaced it. */
	byTag_[tag].reset();
	if (quantStep == 0)
		return false;
	auto model = toQuantisedShapeModel(object);
	if (!model)
		return false;
	byTag_[tag] = Entry{ std::move(*model), quantStep };
	return true;
}

void ShapeModelStore::clear()
{
	for (auto &e : byTag_)
		e.reset();
}

proto::Result<std::vector<int32_t>, proto::DecodeError> ShapeModelStore::synthesise(
	uint8_t tag, std::span<const int32_t> codes) const
{
	if (!holds(tag))
		return proto::unexpected(proto::DecodeError::UnknownModel);
	const Entry &e = *byTag_[tag];
	if (codes.size() != kPoseCodes + e.model.modes.size())
		return proto::unexpected(proto::DecodeError::BadValue);

	common::QuantisedShape shape;
	shape.a = codes[0];
	shape.b = codes[1];
	shape.tx = codes[2];
	shape.ty = codes[3];
	shape.coefficients.assign(codes.begin() + kPoseCodes, codes.end());
	/* Out of common's ranges (a code, or a coordinate past 2^30) is a record no sender can have meant. */
	auto coords = common::synthesiseQuantisedCoords(e.model, shape);
	if (!coords)
		return proto::unexpected(proto::DecodeError::BadValue);
	auto out = common::toCoordinateCodes(*coords, e.quantStep);
	if (!out)
		return proto::unexpected(proto::DecodeError::BadValue);
	return std::move(*out);
}

} /* namespace facewire::receiver */
