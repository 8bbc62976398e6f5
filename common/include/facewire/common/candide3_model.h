/* SPDX-License-Identifier: MIT */
/* The CANDIDE-3 face model read from a .wfm file: vertices, triangles, animation and shape units. */
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <opencv2/core/types.hpp>

#include "facewire/common/face_mesh.h"
#include "facewire/common/result.h"

namespace facewire::common {

/* One animation or shape unit: a named set of vertex displacements (model units). */
struct Candide3Unit {
	std::string name;
	std::vector<std::pair<std::uint16_t, cv::Point3f>> displacements;
};

/*
 * Model coordinates as in the file (Ahlberg 2001): x towards the subject's
 * left (image right when facing the camera), y up, z towards the viewer,
 * roughly one unit from the nose tip to the top of the skull.
 *
 * File format, whitespace-separated numbers, lines starting with '#' are
 * comments (a unit's name is the comment before it): vertex count then one
 * "x y z" line per vertex; face count then one "i j k" line per triangle;
 * animation unit count then per unit a displacement count and that many
 * "vertex dx dy dz" lines; the same for shape units; then one parameter value
 * per animation unit and per shape unit. Anything after (texture
 * coordinates) is ignored.
 */
class Candide3Model
{
public:
	/* Reads and parses path; every malformed or truncated file is an error saying where. */
	static Result<Candide3Model, std::string> load(const std::string &path);
	static Result<Candide3Model, std::string> parse(std::string_view text);

	const std::vector<cv::Point3f> &vertices() const { return vertices_; }
	const std::vector<Triangle> &triangles() const { return triangles_; }
	const std::vector<Candide3Unit> &animationUnits() const { return animationUnits_; }
	const std::vector<Candide3Unit> &shapeUnits() const { return shapeUnits_; }
	const std::vector<float> &animationParameters() const { return animationParameters_; }
	const std::vector<float> &shapeParameters() const { return shapeParameters_; }

	/* The vertices with the file's shape and animation parameters applied. */
	std::vector<cv::Point3f> deformedVertices() const;

private:
	std::vector<cv::Point3f> vertices_;
	std::vector<Triangle> triangles_;
	std::vector<Candide3Unit> animationUnits_;
	std::vector<Candide3Unit> shapeUnits_;
	std::vector<float> animationParameters_;
	std::vector<float> shapeParameters_;
};

} /* namespace facewire::common */
