/* SPDX-License-Identifier: MIT */
/* The band between a face outline and the frame border: ring vertices, border vertices, triangles. */
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core/types.hpp>

#include "facewire/common/face_mesh.h"
#include "facewire/common/similarity_transform.h"

namespace facewire::common {

struct FrameBandConfig {
	/* Ring vertices around head and neck; enough to follow a round outline. */
	int ringCount = 24;
	/* Ring ellipse in face units (inter-ocular distance, origin at the eye midpoint, y down). */
	float ringCentreY = 0.35f;
	float ringRadiusX = 1.9f;
	float ringRadiusY = 2.4f;
	/* The ring keeps at least this fraction of the frame's smaller side from the border. */
	float ringMargin = 0.04f;
	/* Border vertices per frame edge, corners included once. */
	int borderPerEdge = 4;
};

/* Where the band put its vertices in the mesh. */
struct FrameBand {
	std::uint16_t ringFirst = 0;
	std::uint16_t ringCount = 0;
	std::uint16_t borderFirst = 0;
	std::uint16_t borderCount = 0;
	/* The inset rectangle the ring has to stay in. */
	cv::Rect2f ringBounds;
};

/*
 * Appends ring and border vertices to mesh and triangulates the two bands
 * outline -> ring -> border by zipping the loops in angle order around the
 * outline's centre, so the whole frame is covered. outline: vertex indices of
 * the mesh's outer boundary (any order; it must be star-shaped about its
 * centroid, which faces are). faceFrame maps face units to pixels. The ring
 * is an ellipse pulled in where it would leave the frame and pushed out where
 * it would cut the outline. Border vertices sit on the pixel edges
 * (-0.5 and size - 0.5) so every pixel centre is inside.
 */
FrameBand appendFrameBand(FaceMesh &mesh, std::span<const std::uint16_t> outline,
			  const SimilarityTransform &faceFrame, cv::Size frame,
			  const FrameBandConfig &config = {});

/*
 * Adapts the band: ring vertices move by a damped fraction (follow) of the
 * global motion and stay inside ringBounds; border vertices do not move.
 */
void adaptFrameBand(const FrameBand &band, std::span<const Point> baseVertices,
		    const SimilarityTransform &global, float follow, std::span<Point> vertices);

/* The similarity from face units (IOD, origin at the eye midpoint, x along the eyes) to pixels. */
SimilarityTransform faceFrameOf(const FeatureVector &fv);

} /* namespace facewire::common */
