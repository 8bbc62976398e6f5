/* SPDX-License-Identifier: MIT */
/* Ring and border vertices around a face outline, and the zipped triangles between the loops. */
#include "facewire/common/mesh_frame_band.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace facewire::common {

namespace {

double angleAbout(Point c, Point p)
{
	return std::atan2(static_cast<double>(p.y) - c.y, static_cast<double>(p.x) - c.x);
}

std::vector<std::uint16_t> sortedByAngle(std::span<const std::uint16_t> loop, std::span<const Point> v, Point c)
{
	std::vector<std::uint16_t> out(loop.begin(), loop.end());
	std::sort(out.begin(), out.end(), [&](std::uint16_t a, std::uint16_t b) {
		return angleAbout(c, v[a]) < angleAbout(c, v[b]);
	});
	return out;
}

/* Farthest crossing of the ray c + t dir (dir unit) with the closed polygon; 0 if none. */
double rayToPolygon(Point c, cv::Point2d dir, std::span<const std::uint16_t> loop, std::span<const Point> v)
{
	double best = 0;
	for (std::size_t i = 0; i < loop.size(); ++i) {
		const cv::Point2d p = v[loop[i]], q = v[loop[(i + 1) % loop.size()]];
		const cv::Point2d e = q - p, w = p - cv::Point2d(c);
		const double den = dir.x * e.y - dir.y * e.x;
		if (std::abs(den) < 1e-12)
			continue;
		const double t = (w.x * e.y - w.y * e.x) / den;
		const double s = (w.x * dir.y - w.y * dir.x) / den;
		if (s >= 0 && s <= 1 && t > best)
			best = t;
	}
	return best;
}

/* Distance from c along dir (unit) to the boundary of rect; 0 when c is outside. */
double rayToRect(Point c, cv::Point2d dir, const cv::Rect2f &r)
{
	double t = std::numeric_limits<double>::max();
	if (dir.x > 1e-12)
		t = std::min(t, (r.x + r.width - c.x) / dir.x);
	else if (dir.x < -1e-12)
		t = std::min(t, (r.x - c.x) / dir.x);
	if (dir.y > 1e-12)
		t = std::min(t, (r.y + r.height - c.y) / dir.y);
	else if (dir.y < -1e-12)
		t = std::min(t, (r.y - c.y) / dir.y);
	return std::max(0.0, t);
}

/* Unwrapped angles of a loop sorted by angle, from index first on, relative to origin; one turn in all. */
std::vector<double> unwrapped(const std::vector<std::uint16_t> &loop, std::span<const Point> v, Point c,
			      std::size_t first, double origin)
{
	constexpr double kTurn = 2 * std::numbers::pi;
	std::vector<double> out(loop.size() + 1);
	double prev = angleAbout(c, v[loop[first]]);
	out[0] = std::remainder(prev - origin, kTurn);
	for (std::size_t k = 1; k < loop.size(); ++k) {
		const double a = angleAbout(c, v[loop[(first + k) % loop.size()]]);
		double step = a - prev;
		if (step < 0)
			step += kTurn;
		out[k] = out[k - 1] + step;
		prev = a;
	}
	out[loop.size()] = out[0] + kTurn;
	return out;
}

/*
 * Triangulates the annulus between loop a (inner) and loop b (outer), both
 * sorted by angle about c: each step adds the next vertex of whichever loop
 * comes first by angle, unless that triangle would be inverted and the other
 * one is not.
 */
void zip(const std::vector<std::uint16_t> &a, const std::vector<std::uint16_t> &b,
	 std::span<const Point> v, Point c, std::vector<Triangle> &out)
{
	if (a.empty() || b.empty())
		return;
	const double origin = angleAbout(c, v[a[0]]);
	std::size_t bFirst = 0;
	double bestDiff = std::numeric_limits<double>::max();
	for (std::size_t j = 0; j < b.size(); ++j) {
		const double d = std::abs(std::remainder(angleAbout(c, v[b[j]]) - origin, 2 * std::numbers::pi));
		if (d < bestDiff) {
			bestDiff = d;
			bFirst = j;
		}
	}
	const std::vector<double> angA = unwrapped(a, v, c, 0, origin);
	const std::vector<double> angB = unwrapped(b, v, c, bFirst, origin);

	std::size_t i = 0, j = 0;
	while (i < a.size() || j < b.size()) {
		const std::uint16_t ai = a[i % a.size()], ai1 = a[(i + 1) % a.size()];
		const std::uint16_t bj = b[(bFirst + j) % b.size()], bj1 = b[(bFirst + j + 1) % b.size()];
		const Triangle advA{ ai, bj, ai1 }, advB{ ai, bj, bj1 };
		bool takeA;
		if (i == a.size())
			takeA = false;
		else if (j == b.size())
			takeA = true;
		else {
			takeA = angA[i + 1] <= angB[j + 1];
			const float areaA = signedArea(v[ai], v[bj], v[ai1]);
			const float areaB = signedArea(v[ai], v[bj], v[bj1]);
			if (takeA && areaA <= 0 && areaB > 0)
				takeA = false;
			else if (!takeA && areaB <= 0 && areaA > 0)
				takeA = true;
		}
		if (takeA) {
			out.push_back(advA);
			++i;
		} else {
			out.push_back(advB);
			++j;
		}
	}
}

} /* namespace */

SimilarityTransform faceFrameOf(const FeatureVector &fv)
{
	const Point l = eyeCentre(fv, true), r = eyeCentre(fv, false);
	const Point mid = (l + r) * 0.5f, d = r - l;
	return { d.x, d.y, mid.x, mid.y };
}

FrameBand appendFrameBand(FaceMesh &mesh, std::span<const std::uint16_t> outline,
			  const SimilarityTransform &faceFrame, cv::Size frame, const FrameBandConfig &config)
{
	FrameBand band;
	if (outline.size() < 3)
		return band;

	Point c(0.0f, 0.0f);
	for (std::uint16_t i : outline)
		c += mesh.vertices[i];
	c *= 1.0f / static_cast<float>(outline.size());
	const std::vector<std::uint16_t> inner = sortedByAngle(outline, mesh.vertices, c);

	const float margin = config.ringMargin * static_cast<float>(std::min(frame.width, frame.height));
	band.ringBounds = cv::Rect2f(margin, margin, frame.width - 1 - 2 * margin, frame.height - 1 - 2 * margin);
	const cv::Rect2f frameRect(-0.5f, -0.5f, static_cast<float>(frame.width), static_cast<float>(frame.height));

	band.ringFirst = static_cast<std::uint16_t>(mesh.vertices.size());
	const int ringCount = std::max(config.ringCount, 3);
	for (int k = 0; k < ringCount; ++k) {
		const double phi = 2 * std::numbers::pi * k / ringCount;
		const Point face(static_cast<float>(config.ringRadiusX * std::cos(phi)),
				 static_cast<float>(config.ringCentreY + config.ringRadiusY * std::sin(phi)));
		const Point onEllipse = faceFrame.apply(face);
		cv::Point2d dir(onEllipse.x - c.x, onEllipse.y - c.y);
		const double len = std::hypot(dir.x, dir.y);
		if (len < 1e-6)
			dir = { std::cos(phi), std::sin(phi) };
		else
			dir /= len;
		const double rOut = rayToPolygon(c, dir, inner, mesh.vertices);
		const double rMax = rayToRect(c, dir, band.ringBounds);
		const double rIn = rOut * 1.1 + 2.0;
		double r;
		if (rMax < rIn)
			/* The face reaches the inset: split what is left up to the frame edge. */
			r = 0.5 * (rOut + std::max(rOut, rayToRect(c, dir, frameRect)));
		else
			r = std::clamp(len, rIn, rMax);
		mesh.vertices.emplace_back(static_cast<float>(c.x + dir.x * r), static_cast<float>(c.y + dir.y * r));
	}
	band.ringCount = static_cast<std::uint16_t>(ringCount);

	band.borderFirst = static_cast<std::uint16_t>(mesh.vertices.size());
	const int per = std::max(config.borderPerEdge, 1);
	const float x0 = -0.5f, y0 = -0.5f, x1 = frame.width - 0.5f, y1 = frame.height - 0.5f;
	for (int k = 0; k < per; ++k) {
		const float t = static_cast<float>(k) / per;
		mesh.vertices.emplace_back(x0 + t * (x1 - x0), y0);
		mesh.vertices.emplace_back(x1, y0 + t * (y1 - y0));
		mesh.vertices.emplace_back(x1 - t * (x1 - x0), y1);
		mesh.vertices.emplace_back(x0, y1 - t * (y1 - y0));
	}
	band.borderCount = static_cast<std::uint16_t>(4 * per);

	std::vector<std::uint16_t> ring(band.ringCount), border(band.borderCount);
	for (std::uint16_t k = 0; k < band.ringCount; ++k)
		ring[k] = band.ringFirst + k;
	for (std::uint16_t k = 0; k < band.borderCount; ++k)
		border[k] = band.borderFirst + k;
	ring = sortedByAngle(ring, mesh.vertices, c);
	border = sortedByAngle(border, mesh.vertices, c);

	zip(inner, ring, mesh.vertices, c, mesh.triangles);
	zip(ring, border, mesh.vertices, c, mesh.triangles);
	return band;
}

void adaptFrameBand(const FrameBand &band, std::span<const Point> baseVertices,
		    const SimilarityTransform &global, float follow, std::span<Point> vertices)
{
	const cv::Rect2f &r = band.ringBounds;
	for (std::size_t i = band.ringFirst; i < band.ringFirst + band.ringCount; ++i) {
		if (i >= baseVertices.size() || i >= vertices.size())
			return;
		const Point b = baseVertices[i];
		const Point p = b + (global.apply(b) - b) * follow;
		/* A ring vertex placed outside the inset on the base frame may stay there, no further. */
		vertices[i].x = std::clamp(p.x, std::min(r.x, b.x), std::max(r.x + r.width, b.x));
		vertices[i].y = std::clamp(p.y, std::min(r.y, b.y), std::max(r.y + r.height, b.y));
	}
	for (std::size_t i = band.borderFirst; i < band.borderFirst + band.borderCount; ++i) {
		if (i >= baseVertices.size() || i >= vertices.size())
			return;
		vertices[i] = baseVertices[i];
	}
}

} /* namespace facewire::common */
