/* SPDX-License-Identifier: MIT */
/* The interface both face meshes offer the reconstructor: a base layout and its adaptation. */
#pragma once

#include <vector>

#include "facewire/common/face_mesh.h"
#include "facewire/common/landmarks.h"

namespace facewire::common {

/*
 * A mesh with a topology fixed at construction (from the base frame) whose
 * vertices follow a feature vector. The triangles never change, so a frame
 * can only deform the texture, never re-cut it.
 */
class DeformableMesh
{
public:
	virtual ~DeformableMesh() = default;

	/* The mesh on the base frame: its vertices are the texture coordinates. */
	virtual const FaceMesh &baseMesh() const = 0;

	/*
	 * Writes the vertices adapted to fv (same count and order as baseMesh()).
	 * No allocation once vertices has the right size; never throws.
	 */
	virtual void adapt(const FeatureVector &fv, std::vector<Point> &vertices) const = 0;
};

} /* namespace facewire::common */
