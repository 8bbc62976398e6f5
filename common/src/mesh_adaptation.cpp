/* SPDX-License-Identifier: MIT */
/* Global similarity adaptation and inverse-distance residual interpolation. */
#include "facewire/common/mesh_adaptation.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace facewire::common {

namespace {

/* Nose (27..35), eye corners, and the jaw near the ears (which an open mouth does not move). */
constexpr std::array<std::uint8_t, 17> kStable = {
	27, 28, 29, 30, 31, 32, 33, 34, 35,
	36, 39, 42, 45,
	0, 1, 15, 16,
};

} /* namespace */

std::span<const std::uint8_t> stableFeatureIndices()
{
	return kStable;
}

std::optional<SimilarityTransform> globalAdaptation(const FeatureVector &base, const FeatureVector &fv)
{
	std::array<Point, kStable.size()> src, dst;
	for (std::size_t i = 0; i < kStable.size(); ++i) {
		src[i] = base[kStable[i]];
		dst[i] = fv[kStable[i]];
	}
	return estimateSimilarity(src, dst);
}

ResidualInterpolator::ResidualInterpolator(std::span<const Point> anchors, std::span<const Point> targets,
					   float falloff, int neighbours)
{
	const std::size_t k = std::min<std::size_t>(std::max(neighbours, 1), anchors.size());
	const double f2 = static_cast<double>(falloff) * falloff;
	offsets_.reserve(targets.size() + 1);
	offsets_.push_back(0);

	std::vector<std::pair<double, std::uint16_t>> dist(anchors.size());
	for (const Point &t : targets) {
		for (std::size_t i = 0; i < anchors.size(); ++i) {
			const double dx = anchors[i].x - t.x, dy = anchors[i].y - t.y;
			dist[i] = { dx * dx + dy * dy, static_cast<std::uint16_t>(i) };
		}
		std::partial_sort(dist.begin(), dist.begin() + k, dist.end());

		/* Inverse squared distance; the epsilon makes a coincident anchor win outright. */
		double sum = 0;
		for (std::size_t j = 0; j < k; ++j)
			sum += 1.0 / (dist[j].first + 1e-6);
		/* Far from every anchor, the residual fades out and the global motion rules. */
		const double fade = f2 > 0 ? f2 / (f2 + dist[0].first) : 0.0;
		for (std::size_t j = 0; j < k; ++j) {
			anchors_.push_back(dist[j].second);
			weights_.push_back(static_cast<float>(fade / (dist[j].first + 1e-6) / sum));
		}
		offsets_.push_back(static_cast<std::uint32_t>(anchors_.size()));
	}
}

Point ResidualInterpolator::residual(std::size_t target, std::span<const Point> anchorResiduals) const
{
	Point r(0.0f, 0.0f);
	if (target + 1 >= offsets_.size())
		return r;
	for (std::uint32_t j = offsets_[target]; j < offsets_[target + 1]; ++j) {
		if (anchors_[j] < anchorResiduals.size())
			r += anchorResiduals[anchors_[j]] * weights_[j];
	}
	return r;
}

} /* namespace facewire::common */
