/* SPDX-License-Identifier: MIT */
/* A 2D triangle mesh: vertex positions in image pixels plus a fixed triangle list. */
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "facewire/common/landmarks.h"

namespace facewire::common {

/* Three vertex indices; meshes stay far below 65536 vertices. */
using Triangle = std::array<std::uint16_t, 3>;

/*
 * Vertices use the landmark convention (landmarks.h: pixels, origin at the
 * top-left pixel centre, y down). Every mesh facewire builds orients its
 * triangles so that signedArea() > 0 on the layout it was built on; a
 * triangle whose area turns negative later has flipped.
 */
struct FaceMesh {
	std::vector<Point> vertices;
	std::vector<Triangle> triangles;
};

/* Twice the signed area of (a, b, c): positive when c lies clockwise on screen of a->b. */
inline float signedArea(Point a, Point b, Point c)
{
	return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

} /* namespace facewire::common */
