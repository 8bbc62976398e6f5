/* SPDX-License-Identifier: MIT */
/* The built-in face mesh: 68 landmarks, 2 irises, forehead, head ring and frame border. */
#pragma once

#include <array>
#include <memory>
#include <span>
#include <string>

#include "facewire/common/deformable_mesh.h"
#include "facewire/common/mesh_adaptation.h"
#include "facewire/common/mesh_frame_band.h"
#include "facewire/common/result.h"

namespace facewire::common {

struct BuiltinMeshConfig {
	/* Forehead height above the brows, in eye-line-to-nose-base heights. */
	float foreheadLift = 1.0f;
	/* Residual falloff of the forehead vertices, in inter-ocular distances. */
	float foreheadFalloff = 0.6f;
	/*
	 * Fraction of the global head motion the ring follows: 0 pins it like
	 * the border (hair and background stretch), 1 moves it rigidly with
	 * the face (the band to the fixed border stretches instead). Measured on
	 * talk_d3 (frames 30..150 from frame 0, full-frame PSNR): 0 -> 23.7 dB,
	 * 0.3 -> 22.5, 0.6 -> 21.1, 1 -> 19.6 (repeating frame 0: 20.5): body
	 * and background there stay put while the head moves, so pinned wins.
	 */
	float ringFollow = 0.0f;
	FrameBandConfig band;
};

/*
 * Vertex layout: 0..69 the feature vector (landmarks.h order), then
 * kForeheadCount forehead vertices above dlib 17, 19, 21, 22, 24, 26, then
 * the ring and border vertices of the frame band. The face triangles are a
 * stored list (faceTriangles()): a Delaunay triangulation of a canonical mean
 * face with the eye and inner/outer mouth contours forced in as edges, so
 * blinks and mouth motion deform proper triangles. The band triangles are
 * zipped once on the base frame; no triangle changes after create().
 */
class BuiltinFaceMesh : public DeformableMesh
{
public:
	static constexpr std::size_t kForeheadFirst = kFeaturePointCount;
	static constexpr std::size_t kForeheadCount = 6;
	static constexpr std::size_t kFaceVertexCount = kForeheadFirst + kForeheadCount;

	static Result<std::unique_ptr<BuiltinFaceMesh>, std::string>
	create(const FeatureVector &baseFv, cv::Size frame, const BuiltinMeshConfig &config = {});

	/* The stored face triangles over the first kFaceVertexCount vertices. */
	static std::span<const Triangle> faceTriangles();
	/* The canonical mean face in face units (IOD 1, eye midpoint at the origin). */
	static const FeatureVector &canonicalLayout();
	/* Forehead vertices derived from the brows and the eye line of fv. */
	static std::array<Point, kForeheadCount> foreheadVertices(const FeatureVector &fv, float lift);
	/* The face outline (jaw, then forehead) as vertex indices. */
	static std::span<const std::uint16_t> outline();

	const FaceMesh &baseMesh() const override { return base_; }
	void adapt(const FeatureVector &fv, std::vector<Point> &vertices) const override;

	const FrameBand &band() const { return band_; }

private:
	BuiltinFaceMesh() = default;

	BuiltinMeshConfig config_;
	FeatureVector baseFv_{};
	FaceMesh base_;
	FrameBand band_;
	ResidualInterpolator forehead_;
};

} /* namespace facewire::common */
