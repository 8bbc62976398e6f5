/* SPDX-License-Identifier: MIT */
/* The receiver's synthesis stage: base texture mapped onto the mesh adapted to a feature vector. */
#pragma once

#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "facewire/common/deformable_mesh.h"
#include "facewire/common/face_mesh.h"
#include "facewire/common/landmarks.h"
#include "facewire/common/mesh_warper.h"
#include "facewire/common/result.h"

namespace facewire::receiver {

enum class MeshKind { Builtin, Candide3 };

struct ReconstructorConfig {
	MeshKind mesh = MeshKind::Builtin;
	/* The CANDIDE-3 .wfm file; read once by create(), only for MeshKind::Candide3. */
	std::string candidePath;
};

/*
 * Paper Sec. 3.2: global + local adaptation of a fixed-topology mesh to each
 * feature vector, then inverse-affine mapping of the base frame (frame 0)
 * triangle by triangle. Owns its mesh and maps; not copyable; one per stream.
 */
class Reconstructor
{
public:
	/* baseBgr: the base texture (frame 0, BGR 8UC3); baseFv: its feature vector. */
	static common::Result<std::unique_ptr<Reconstructor>, std::string>
	create(const ReconstructorConfig &config, const cv::Mat &baseBgr, const common::FeatureVector &baseFv);

	Reconstructor(const Reconstructor &) = delete;
	Reconstructor &operator=(const Reconstructor &) = delete;

	/*
	 * Renders the base texture deformed onto the mesh adapted to fv; out gets
	 * base's size/type. A feature vector with non-finite points renders the
	 * base frame unchanged. Never throws; no allocation after the first call
	 * unless out changes.
	 */
	void render(const common::FeatureVector &fv, cv::Mat &out);

	/* The adapted mesh of the last render (vertices, triangles), for debugging and the report. */
	const common::FaceMesh &mesh() const { return current_; }
	/* The mesh on the base frame: its vertices are the texture coordinates. */
	const common::FaceMesh &baseMesh() const { return mesh_->baseMesh(); }
	const cv::Mat &base() const { return base_; }

private:
	Reconstructor(std::unique_ptr<common::DeformableMesh> mesh, const cv::Mat &base);

	std::unique_ptr<common::DeformableMesh> mesh_;
	cv::Mat base_;
	common::MeshWarper warper_;
	common::FaceMesh current_;
};

} /* namespace facewire::receiver */
