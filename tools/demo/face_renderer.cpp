/* SPDX-License-Identifier: MIT */
/* Warp, then a soft mouth interior with a hint of teeth, then skin-coloured lids. */
#include "face_renderer.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace facewire::tools {

using common::FeatureVector;

namespace {

/* Sub-pixel bits for cv::fillPoly, so the soft masks do not step. */
constexpr int kPolyShift = 3;
constexpr float kPolyScale = 1 << kPolyShift;

float smoothstep(float e0, float e1, float x)
{
	const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
	return t * t * (3.0f - 2.0f * t);
}

/* A closed (or open) Catmull-Rom curve through `pts`, `per` samples per span. */
std::vector<cv::Point2f> catmullRom(const std::vector<cv::Point2f> &pts, bool closed, int per)
{
	std::vector<cv::Point2f> out;
	const int n = static_cast<int>(pts.size());
	const int spans = closed ? n : n - 1;
	auto at = [&](int i) {
		if (closed)
			return pts[(i % n + n) % n];
		return pts[std::clamp(i, 0, n - 1)];
	};
	for (int s = 0; s < spans; ++s) {
		const cv::Point2f p0 = at(s - 1), p1 = at(s), p2 = at(s + 1), p3 = at(s + 2);
		for (int k = 0; k < per; ++k) {
			const float t = static_cast<float>(k) / static_cast<float>(per);
			const float t2 = t * t, t3 = t2 * t;
			out.push_back(0.5f * ((2.0f * p1) + (p2 - p0) * t +
					      (2.0f * p0 - 5.0f * p1 + 4.0f * p2 - p3) * t2 +
					      (3.0f * p1 - p0 - 3.0f * p2 + p3) * t3));
		}
	}
	if (!closed)
		out.push_back(pts.back());
	return out;
}

/* Antialiased filled polygon as a float mask in [0, 1] over `roi`. */
cv::Mat polygonMask(const std::vector<cv::Point2f> &poly, cv::Rect roi, float blur)
{
	cv::Mat mask = cv::Mat::zeros(roi.size(), CV_8U);
	std::vector<cv::Point> fixed;
	for (const cv::Point2f &p : poly)
		fixed.emplace_back(cvRound((p.x - roi.x) * kPolyScale), cvRound((p.y - roi.y) * kPolyScale));
	cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{ fixed }, cv::Scalar(255), cv::LINE_AA, kPolyShift);
	cv::Mat f;
	mask.convertTo(f, CV_32F, 1.0 / 255.0);
	if (blur > 0.0f)
		cv::GaussianBlur(f, f, cv::Size(), blur);
	return f;
}

cv::Rect boundsOf(const std::vector<cv::Point2f> &pts, int pad, cv::Size frame)
{
	cv::Rect r = cv::boundingRect(pts);
	r.x -= pad;
	r.y -= pad;
	r.width += 2 * pad;
	r.height += 2 * pad;
	return r & cv::Rect(0, 0, frame.width, frame.height);
}

/* y of a polyline at column x, the polyline running left to right. */
float curveY(const std::vector<cv::Point2f> &curve, float x)
{
	if (x <= curve.front().x)
		return curve.front().y;
	for (std::size_t i = 1; i < curve.size(); ++i) {
		if (x <= curve[i].x) {
			const float span = std::max(curve[i].x - curve[i - 1].x, 1e-3f);
			const float t = (x - curve[i - 1].x) / span;
			return curve[i - 1].y + t * (curve[i].y - curve[i - 1].y);
		}
	}
	return curve.back().y;
}

std::vector<cv::Point2f> pick(const FeatureVector &fv, std::initializer_list<int> idx)
{
	std::vector<cv::Point2f> out;
	for (int i : idx)
		out.push_back(fv[i]);
	return out;
}

} /* namespace */

FaceRenderer::FaceRenderer(cv::Mat photo, const FaceRig &rig)
	: photo_(std::move(photo)), rig_(rig)
{
	const FeatureVector &n = rig_.neutral();
	neutralGap_ = n[common::lm::kMouthInnerBottom].y - n[common::lm::kMouthInnerTop].y;

}

void FaceRenderer::render(const TalkParams &p, cv::Mat &out, FeatureVector &posed) const
{
	/*
	 * The warp leaves the lids where they are: squeezing a whole eye into a
	 * line makes the RBF ring and smear the iris over the cheek. The lid is
	 * drawn over the eye instead, from the skin above it.
	 */
	TalkParams openParams = p;
	openParams.blink = 0.0f;
	const FeatureVector exprOpen = rig_.expression(openParams);
	const cv::Mat map = rig_.sourceMap(p, exprOpen);
	cv::remap(photo_, out, map, cv::noArray(), cv::INTER_CUBIC, cv::BORDER_REFLECT101);
	posed = rig_.pose(rig_.expression(p), p);

	drawMouth(out, posed);
	if (p.blink > 0.02f) {
		const FeatureVector open = rig_.pose(exprOpen, p);
		drawLid(out, open, posed, true, p.blink);
		drawLid(out, open, posed, false, p.blink);
	}
}

void FaceRenderer::drawMouth(cv::Mat &img, const FeatureVector &posed) const
{
	const float u = rig_.interOcular();
	const float gap = posed[common::lm::kMouthInnerBottom].y - posed[common::lm::kMouthInnerTop].y;
	/* The photo's own smile already shows teeth; only draw where the mouth opened further. */
	const float alpha = smoothstep(0.02f * u, 0.09f * u, gap - neutralGap_);
	if (alpha <= 0.0f)
		return;

	const std::vector<cv::Point2f> upper = catmullRom(pick(posed, { 60, 61, 62, 63, 64 }), false, 8);
	const std::vector<cv::Point2f> lower = catmullRom(pick(posed, { 60, 67, 66, 65, 64 }), false, 8);
	std::vector<cv::Point2f> poly = upper;
	poly.insert(poly.end(), lower.rbegin() + 1, lower.rend() - 1);

	const cv::Rect roi = boundsOf(poly, 4, img.size());
	if (roi.area() <= 0)
		return;
	const cv::Mat mask = polygonMask(poly, roi, 0.6f);

	const float left = posed[60].x, right = posed[64].x;
	const float width = std::max(right - left, 1.0f), mid = 0.5f * (left + right);
	const float tooth = width / 7.0f;
	const cv::Vec3f cavity(40, 42, 96), deep(18, 16, 40);
	const cv::Vec3f teeth(196, 214, 230), lowerTeeth(150, 160, 178), tongue(78, 84, 165);

	for (int y = 0; y < roi.height; ++y) {
		const float *mrow = mask.ptr<float>(y);
		auto *pix = img.ptr<cv::Vec3b>(roi.y + y) + roi.x;
		const float fy = static_cast<float>(roi.y + y);
		for (int x = 0; x < roi.width; ++x) {
			const float a = alpha * mrow[x];
			if (a <= 0.0f)
				continue;
			const float fx = static_cast<float>(roi.x + x);
			const float top = curveY(upper, fx), bottom = curveY(lower, fx);
			const float h = std::max(bottom - top, 1.0f);
			const float v = (fy - top) / h;
			const float across = std::abs(fx - mid) / (0.5f * width);

			/* Darker towards the back of the mouth. */
			cv::Vec3f c = cavity + (deep - cavity) * (1.0f - std::abs(2.0f * v - 1.0f));
			/* Tongue: a low mound in the middle of the floor. */
			const float tongueIn = smoothstep(0.55f, 0.8f, v + 0.25f * across * across);
			c += (tongue - c) * (0.7f * tongueIn * (1.0f - smoothstep(0.6f, 0.9f, across)));
			/* Upper teeth hang from the upper lip, shorter towards the corners. */
			const float teethDepth = std::min(0.12f * u, 0.45f * h) * (1.0f - across * across);
			const float inTeeth = (1.0f - smoothstep(teethDepth - 1.0f, teethDepth + 0.5f, fy - top)) *
					      (1.0f - smoothstep(0.75f, 0.95f, across));
			if (inTeeth > 0.0f) {
				/* A faint gap between incisors, and shade as the teeth recede. */
				const float k = std::fmod(std::abs(fx - mid), tooth);
				const float seam = 1.0f - 0.2f * (1.0f - smoothstep(0.0f, 0.9f, std::min(k, tooth - k)));
				const float down = std::clamp((fy - top) / std::max(teethDepth, 1.0f), 0.0f, 1.0f);
				const cv::Vec3f t = teeth * (seam * (1.0f - 0.35f * across) * (1.0f - 0.18f * down));
				c += (t - c) * inTeeth;
			}
			const float lowDepth = std::min(0.035f * u, 0.15f * h) * (1.0f - 2.0f * across * across);
			const float inLow = lowDepth > 0.0f ? 1.0f - smoothstep(lowDepth - 1.0f, lowDepth + 0.5f, bottom - fy) : 0.0f;
			c += (lowerTeeth - c) * (0.45f * inLow);

			const cv::Vec3b src = pix[x];
			for (int ch = 0; ch < 3; ++ch)
				pix[x][ch] = cv::saturate_cast<uchar>(src[ch] + a * (c[ch] - src[ch]));
		}
	}
}

void FaceRenderer::drawLid(cv::Mat &img, const FeatureVector &open, const FeatureVector &posed,
			   bool leftEye, float blink) const
{
	const int a = leftEye ? 36 : 42;
	const int up1 = a + 1, up2 = a + 2, b = a + 3;
	const float u = rig_.interOcular();
	const float creaseLift = 0.055f * u;
	/* Height of the skin band mirrored into the lid: stays below the brow. */
	const float band = 0.06f * u;
	/* Skips the fold shadow just above the crease when picking lid skin. */
	const float skip = 0.02f * u;
	const cv::Point2f lift(0.0f, -creaseLift);

	/*
	 * The lid spans from the crease above the open eye down to where its
	 * edge is now, and runs a little past both corners so that no lashes
	 * peek out at the ends.
	 */
	cv::Point2f axis = open[a] - open[b];
	axis *= 1.0f / std::max(std::hypot(axis.x, axis.y), 1e-3f);
	const cv::Point2f endA = open[a] + 0.06f * u * axis + 0.3f * lift;
	const cv::Point2f endB = open[b] - 0.05f * u * axis + 0.3f * lift;
	std::vector<cv::Point2f> crease = catmullRom(
		{ endA, open[a] + 0.6f * lift, open[up1] + lift, open[up2] + lift, open[b] + 0.6f * lift, endB },
		false, 6);
	/* At full closure the edge goes a little past the lower contour, over the lower lashes. */
	const cv::Point2f past(0.0f, 0.025f * u * smoothstep(0.7f, 1.0f, blink));
	std::vector<cv::Point2f> edge = catmullRom(
		{ endA, posed[a] + 0.5f * past, posed[up1] + past, posed[up2] + past, posed[b] + 0.5f * past, endB },
		false, 6);
	/* curveY() wants left to right. */
	if (crease.front().x > crease.back().x) {
		std::reverse(crease.begin(), crease.end());
		std::reverse(edge.begin(), edge.end());
	}
	std::vector<cv::Point2f> poly = crease;
	poly.insert(poly.end(), edge.rbegin() + 1, edge.rend() - 1);

	const cv::Rect roi = boundsOf(poly, 4, img.size());
	if (roi.area() <= 0)
		return;
	const cv::Mat mask = polygonMask(poly, roi, 1.0f);
	const float alpha = smoothstep(0.03f, 0.3f, blink);
	const cv::Vec3f lash(35, 30, 40);
	const float eyeMid = 0.5f * (open[a].x + open[b].x);
	const float eyeHalf = std::max(0.5f * std::abs(open[b].x - open[a].x), 1.0f);

	/*
	 * Lid texture: the skin above the crease, past the lashes, mirrored
	 * downwards (squeezed if the lid is taller than the band) and read from
	 * the frame before the lid is drawn. It fades in below the crease, so
	 * the fold keeps the open lid's shadow and shows no seam.
	 */
	cv::Mat before;
	cv::Mat srcX(roi.size(), CV_32F), srcY(roi.size(), CV_32F);
	std::vector<float> toEdge(static_cast<std::size_t>(roi.area()));
	std::vector<float> fromTop(static_cast<std::size_t>(roi.area()));
	for (int y = 0; y < roi.height; ++y) {
		float *sx = srcX.ptr<float>(y), *sy = srcY.ptr<float>(y);
		const float fy = static_cast<float>(roi.y + y);
		for (int x = 0; x < roi.width; ++x) {
			const float fx = static_cast<float>(roi.x + x);
			const float top = curveY(crease, fx), bottom = curveY(edge, fx);
			const float squeeze = std::min(1.0f, band / std::max(bottom - top, 1.0f));
			sx[x] = fx;
			sy[x] = top - skip - std::max(fy - top, 0.0f) * squeeze;
			toEdge[static_cast<std::size_t>(y * roi.width + x)] = bottom - fy;
			fromTop[static_cast<std::size_t>(y * roi.width + x)] =
				(fy - top) / std::max(bottom - top, 1.0f);
		}
	}
	cv::remap(img, before, srcX, srcY, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
	/* Skin pores stretched vertically read as streaks; soften them along y. */
	cv::GaussianBlur(before, before, cv::Size(), 0.6, 1.4);

	/*
	 * The mirrored skin comes from under the brow, the brightest skin on the
	 * face; a lid in that colour reads as a white eyeball. Shift it to the
	 * median of a ring around the lid (socket shadow and all), which is what
	 * the eye surroundings look like and what a closed lid blends into.
	 */
	const cv::Mat inside = mask > 0.5f;
	cv::Mat ring;
	const int grow = std::max(2, cvRound(0.05f * u));
	cv::dilate(inside, ring, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * grow + 1, 2 * grow + 1)));
	ring &= ~inside;
	std::vector<float> channel[3];
	for (int y = 0; y < roi.height; ++y) {
		const auto *r = ring.ptr<uchar>(y);
		const auto *p = img.ptr<cv::Vec3b>(roi.y + y) + roi.x;
		for (int x = 0; x < roi.width; ++x)
			if (r[x])
				for (int ch = 0; ch < 3; ++ch)
					channel[ch].push_back(p[x][ch]);
	}
	const cv::Scalar lidMean = cv::mean(before, inside);
	cv::Vec3f tone(0.0f, 0.0f, 0.0f);
	for (int ch = 0; ch < 3 && !channel[0].empty(); ++ch) {
		auto &v = channel[ch];
		std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
		tone[ch] = v[v.size() / 2] - static_cast<float>(lidMean[ch]);
	}

	for (int y = 0; y < roi.height; ++y) {
		const float *mrow = mask.ptr<float>(y);
		const auto *lid = before.ptr<cv::Vec3b>(y);
		auto *pix = img.ptr<cv::Vec3b>(roi.y + y) + roi.x;
		for (int x = 0; x < roi.width; ++x) {
			const std::size_t k = static_cast<std::size_t>(y * roi.width + x);
			const float m = alpha * mrow[x] * smoothstep(0.0f, 0.12f, fromTop[k]);
			if (m <= 0.0f)
				continue;
			const float d = toEdge[k];
			/* Slightly darker towards the lash line, where the lid curves away. */
			cv::Vec3f c = (cv::Vec3f(lid[x]) + tone) * (0.93f + 0.07f * smoothstep(0.0f, 0.1f * u, d));
			/* Lashes are thickest mid-lid and thin out towards the corners. */
			const float across = std::abs(static_cast<float>(roi.x + x) - eyeMid) / eyeHalf;
			const float lashIn = blink * (1.0f - smoothstep(0.0f, std::max(0.03f * u, 1.5f), d)) *
					     (1.0f - smoothstep(0.6f, 1.1f, across));
			c += (lash - c) * (0.85f * lashIn);
			const cv::Vec3b src = pix[x];
			for (int ch = 0; ch < 3; ++ch)
				pix[x][ch] = cv::saturate_cast<uchar>(src[ch] + m * (c[ch] - src[ch]));
		}
	}
}

} /* namespace facewire::tools */
