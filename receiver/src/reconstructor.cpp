/* SPDX-License-Identifier: MIT */
/* Reconstruction: mesh adaptation per feature vector, then one dense inverse-affine remap. */
#include "facewire/receiver/reconstructor.h"

#include <cmath>

#include "facewire/common/builtin_face_mesh.h"
#include "facewire/common/candide3_face_mesh.h"
#include "facewire/common/candide3_model.h"

namespace facewire::receiver {

namespace {

bool finite(const common::FeatureVector &fv)
{
	for (const common::Point &p : fv) {
		if (!std::isfinite(p.x) || !std::isfinite(p.y))
			return false;
	}
	return true;
}

} /* namespace */

Reconstructor::Reconstructor(std::unique_ptr<common::DeformableMesh> mesh, const cv::Mat &base)
	: mesh_(std::move(mesh)), base_(base.clone()), warper_(base.size())
{
	current_ = mesh_->baseMesh();
}

common::Result<std::unique_ptr<Reconstructor>, std::string>
Reconstructor::create(const ReconstructorConfig &config, const cv::Mat &baseBgr, const common::FeatureVector &baseFv)
{
	if (baseBgr.empty() || baseBgr.type() != CV_8UC3)
		return common::unexpected(std::string("base texture must be a non-empty BGR 8UC3 image"));

	std::unique_ptr<common::DeformableMesh> mesh;
	switch (config.mesh) {
	case MeshKind::Builtin: {
		auto built = common::BuiltinFaceMesh::create(baseFv, baseBgr.size());
		if (!built)
			return common::unexpected("built-in mesh: " + built.error());
		mesh = std::move(built.value());
		break;
	}
	case MeshKind::Candide3: {
		auto model = common::Candide3Model::load(config.candidePath);
		if (!model)
			return common::unexpected("CANDIDE-3: " + model.error());
		auto built = common::Candide3FaceMesh::create(std::move(model.value()), baseFv, baseBgr.size());
		if (!built)
			return common::unexpected("CANDIDE-3 mesh: " + built.error());
		mesh = std::move(built.value());
		break;
	}
	default:
		return common::unexpected(std::string("unknown mesh kind"));
	}
	return std::unique_ptr<Reconstructor>(new Reconstructor(std::move(mesh), baseBgr));
}

void Reconstructor::render(const common::FeatureVector &fv, cv::Mat &out)
{
	const common::FaceMesh &base = mesh_->baseMesh();
	if (finite(fv))
		mesh_->adapt(fv, current_.vertices);
	else
		current_.vertices = base.vertices;
	warper_.buildMap(current_.vertices, base.vertices, base.triangles);
	warper_.remap(base_, out);
}

} /* namespace facewire::receiver */
