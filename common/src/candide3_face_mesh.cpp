/* SPDX-License-Identifier: MIT */
/* CANDIDE-3 mesh adaptation: pose fit, residual-driven local adaptation and the frame band. */
#include "facewire/common/candide3_face_mesh.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "facewire/common/candide3_fit.h"

namespace facewire::common {

namespace {

/* The boundary loop (edges used by one triangle) enclosing the largest area. */
std::vector<std::uint16_t> outerBoundary(const std::vector<Triangle> &triangles, std::span<const Point> v)
{
	std::map<std::pair<std::uint16_t, std::uint16_t>, int> edges;
	for (const Triangle &t : triangles) {
		for (int k = 0; k < 3; ++k) {
			const std::uint16_t a = t[k], b = t[(k + 1) % 3];
			++edges[{ std::min(a, b), std::max(a, b) }];
		}
	}
	std::multimap<std::uint16_t, std::uint16_t> next;
	for (const auto &[e, n] : edges) {
		if (n == 1) {
			next.emplace(e.first, e.second);
			next.emplace(e.second, e.first);
		}
	}

	std::vector<std::uint16_t> best;
	double bestArea = 0;
	while (!next.empty()) {
		std::vector<std::uint16_t> loop{ next.begin()->first };
		while (true) {
			auto it = next.find(loop.back());
			if (it == next.end())
				break;
			const std::uint16_t to = it->second;
			next.erase(it);
			for (auto back = next.find(to); back != next.end() && back->first == to; ++back) {
				if (back->second == loop.back()) {
					next.erase(back);
					break;
				}
			}
			if (to == loop.front())
				break;
			loop.push_back(to);
		}
		double area = 0;
		for (std::size_t i = 0; i < loop.size(); ++i) {
			const Point &p = v[loop[i]], &q = v[loop[(i + 1) % loop.size()]];
			area += static_cast<double>(p.x) * q.y - static_cast<double>(q.x) * p.y;
		}
		if (std::abs(area) > bestArea) {
			bestArea = std::abs(area);
			best = loop;
		}
	}
	return best;
}

} /* namespace */

Result<std::unique_ptr<Candide3FaceMesh>, std::string>
Candide3FaceMesh::create(Candide3Model model, const FeatureVector &baseFv, cv::Size frame,
			 const Candide3MeshConfig &config)
{
	if (frame.width < 8 || frame.height < 8 || frame.width > 16384 || frame.height > 16384)
		return unexpected(std::string("frame size out of range"));
	for (const Point &p : baseFv) {
		if (!std::isfinite(p.x) || !std::isfinite(p.y))
			return unexpected(std::string("base feature vector is not finite"));
	}
	const float iod = interOcularDistance(baseFv);
	if (!(iod >= 4.0f))
		return unexpected(std::string("base face too small (inter-ocular distance < 4 px)"));

	std::unique_ptr<Candide3FaceMesh> mesh(new Candide3FaceMesh());
	mesh->config_ = config;
	mesh->shape_ = model.deformedVertices();
	mesh->model_ = std::move(model);
	mesh->baseFv_ = baseFv;

	const auto pose = fitCandide3Pose(mesh->shape_, baseFv);
	if (!pose)
		return unexpected(std::string("pose fit failed (model lacks the feature vertices or fit degenerate)"));
	std::vector<Point> projected;
	projectCandide3(mesh->shape_, *pose, projected);

	const auto table = candide3Correspondences();
	mesh->direct_.assign(projected.size(), -1);
	std::vector<Point> anchors(table.size());
	for (std::size_t c = 0; c < table.size(); ++c) {
		Point m(0.0f, 0.0f);
		for (int k = 0; k < table[c].vertexCount; ++k) {
			mesh->direct_[table[c].vertices[k]] = static_cast<int>(c);
			m += projected[table[c].vertices[k]];
		}
		anchors[c] = m * (1.0f / table[c].vertexCount);
	}
	std::vector<Point> targets;
	for (std::size_t i = 0; i < projected.size(); ++i) {
		if (mesh->direct_[i] < 0) {
			mesh->interpolated_.push_back(static_cast<std::uint16_t>(i));
			targets.push_back(projected[i]);
		}
	}
	mesh->interpolator_ = ResidualInterpolator(anchors, targets, config.residualFalloff * iod);

	FaceMesh &m = mesh->base_;
	if (!mesh->fitModel(baseFv, m.vertices))
		return unexpected(std::string("pose fit failed on the base frame"));
	m.triangles = mesh->model_.triangles();
	/* Orient every triangle positively on the base layout, as the built-in mesh does. */
	for (Triangle &t : m.triangles) {
		if (signedArea(m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]) < 0)
			std::swap(t[1], t[2]);
	}
	const std::vector<std::uint16_t> outline = outerBoundary(m.triangles, m.vertices);
	if (outline.size() < 3)
		return unexpected(std::string("model has no outer boundary"));
	mesh->band_ = appendFrameBand(m, outline, faceFrameOf(baseFv), frame, config.band);
	return mesh;
}

bool Candide3FaceMesh::fitModel(const FeatureVector &fv, std::vector<Point> &vertices) const
{
	const auto pose = fitCandide3Pose(shape_, fv);
	if (!pose)
		return false;
	projectCandide3(shape_, *pose, projected_);

	const auto table = candide3Correspondences();
	residuals_.resize(table.size());
	for (std::size_t c = 0; c < table.size(); ++c) {
		Point target(0.0f, 0.0f), model(0.0f, 0.0f);
		for (int k = 0; k < table[c].landmarkCount; ++k)
			target += fv[table[c].landmarks[k]];
		for (int k = 0; k < table[c].vertexCount; ++k)
			model += projected_[table[c].vertices[k]];
		residuals_[c] = target * (1.0f / table[c].landmarkCount) - model * (1.0f / table[c].vertexCount);
	}

	vertices.resize(std::max(vertices.size(), projected_.size()));
	for (std::size_t i = 0; i < projected_.size(); ++i) {
		const int c = direct_[i];
		vertices[i] = c >= 0 ? projected_[i] + residuals_[c] : projected_[i];
	}
	for (std::size_t k = 0; k < interpolated_.size(); ++k)
		vertices[interpolated_[k]] += interpolator_.residual(k, residuals_);
	return true;
}

void Candide3FaceMesh::adapt(const FeatureVector &fv, std::vector<Point> &vertices) const
{
	vertices.resize(base_.vertices.size());
	if (!fitModel(fv, vertices)) {
		vertices = base_.vertices;
		return;
	}
	const SimilarityTransform global = globalAdaptation(baseFv_, fv).value_or(SimilarityTransform{});
	adaptFrameBand(band_, base_.vertices, global, config_.ringFollow, vertices);
}

} /* namespace facewire::common */
