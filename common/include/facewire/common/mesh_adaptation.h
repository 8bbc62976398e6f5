/* SPDX-License-Identifier: MIT */
/* Global (similarity) and local (interpolated residual) adaptation of mesh vertices. */
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "facewire/common/landmarks.h"
#include "facewire/common/similarity_transform.h"

namespace facewire::common {

/*
 * The feature points the global fit trusts: nose, eye corners and the upper
 * jaw. They move with the head but hardly with expression, so a smile or an
 * open mouth does not tilt or scale the whole mesh.
 */
std::span<const std::uint8_t> stableFeatureIndices();

/* Global adaptation: the similarity taking base's stable points to fv's. */
std::optional<SimilarityTransform> globalAdaptation(const FeatureVector &base, const FeatureVector &fv);

/*
 * Local adaptation of vertices that are not feature points: each target gets
 * a weighted blend of the residuals (what the global fit left over) of its
 * nearest anchors, inverse-distance weighted, scaled down with the distance
 * to the nearest anchor so that far vertices follow the global motion only.
 * The weights depend on the base layout only and are computed once.
 */
class ResidualInterpolator
{
public:
	ResidualInterpolator() = default;

	/*
	 * anchors: base positions of the points whose residuals are known;
	 * targets: base positions of the vertices to interpolate for;
	 * falloff: the distance (pixels) at which a residual counts half.
	 */
	ResidualInterpolator(std::span<const Point> anchors, std::span<const Point> targets,
			     float falloff, int neighbours = 4);

	std::size_t targetCount() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }

	/* Interpolated residual of target i, from the anchors' residuals. */
	Point residual(std::size_t target, std::span<const Point> anchorResiduals) const;

private:
	std::vector<std::uint32_t> offsets_;
	std::vector<std::uint16_t> anchors_;
	std::vector<float> weights_;
};

} /* namespace facewire::common */
