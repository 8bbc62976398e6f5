/* SPDX-License-Identifier: MIT */
/* CANDIDE-3 as a deformable mesh: per-frame pose fit, local adaptation, frame band. */
#pragma once

#include <memory>
#include <string>

#include "facewire/common/candide3_model.h"
#include "facewire/common/deformable_mesh.h"
#include "facewire/common/mesh_adaptation.h"
#include "facewire/common/mesh_frame_band.h"
#include "facewire/common/result.h"

namespace facewire::common {

struct Candide3MeshConfig {
	/* Residual falloff for vertices without a feature point, in inter-ocular distances. */
	float residualFalloff = 0.5f;
	/* As BuiltinMeshConfig::ringFollow. */
	float ringFollow = 0.0f;
	FrameBandConfig band;
};

/*
 * Vertex layout: the model's vertices in file order (so 0..112 for
 * CANDIDE-3), then the ring and border vertices of the frame band. Per frame:
 * weak-perspective pose fit, projection, then each correspondence's vertices
 * moved by its landmark residual and every other vertex by the residuals of
 * its nearest correspondences (weights from the base projection). Triangles:
 * the model's, then the band zipped to the model's outer boundary loop.
 */
class Candide3FaceMesh : public DeformableMesh
{
public:
	static Result<std::unique_ptr<Candide3FaceMesh>, std::string>
	create(Candide3Model model, const FeatureVector &baseFv, cv::Size frame,
	       const Candide3MeshConfig &config = {});

	const FaceMesh &baseMesh() const override { return base_; }
	void adapt(const FeatureVector &fv, std::vector<Point> &vertices) const override;

	const Candide3Model &model() const { return model_; }
	/* Fits and projects only the model vertices (no frame band); false if the fit failed. */
	bool fitModel(const FeatureVector &fv, std::vector<Point> &vertices) const;

private:
	Candide3FaceMesh() = default;

	Candide3MeshConfig config_;
	Candide3Model model_;
	std::vector<cv::Point3f> shape_;
	FeatureVector baseFv_{};
	FaceMesh base_;
	FrameBand band_;
	/* Per model vertex: the correspondence moving it directly, or -1. */
	std::vector<int> direct_;
	ResidualInterpolator interpolator_;
	std::vector<std::uint16_t> interpolated_;
	mutable std::vector<Point> projected_;
	mutable std::vector<Point> residuals_;
};

} /* namespace facewire::common */
