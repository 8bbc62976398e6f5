/* SPDX-License-Identifier: MIT */
/* Landmark moves per expression, the cylinder head turn, and their dense backward maps. */
#include "face_rig.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <tuple>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "rbf_field.h"

namespace facewire::tools {

using common::FeatureVector;
namespace lm = common::lm;

namespace {

/* Mouth gap at full opening, in inter-ocular distances: a wide spoken vowel. */
constexpr float kMouthGap = 0.30f;
/* Rounded vowels pull each mouth corner this far towards the middle. */
constexpr float kRoundPull = 0.07f;
/* A full brow raise, in inter-ocular distances. */
constexpr float kBrowLift = 0.13f;
/* Width of the expression RBF: about one eye height, so a blink stays local. */
constexpr float kExpressionSigma = 0.14f;
/* Ridge of the RBF fit: small enough to hit the landmarks within ~0.1 px. */
constexpr float kExpressionRidge = 1e-3f;
/* Dense fields are evaluated every kFieldStep pixels, then upsampled. */
constexpr int kFieldStep = 2;
/* Fixed-point iterations inverting the turn: the map contracts by ~0.4 each. */
constexpr int kTurnIterations = 6;

constexpr float kDegToRad = std::numbers::pi_v<float> / 180.0f;

float smoothstep(float e0, float e1, float x)
{
	const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
	return t * t * (3.0f - 2.0f * t);
}

cv::Point2f rotateAbout(cv::Point2f p, cv::Point2f c, float s, float co)
{
	const cv::Point2f d = p - c;
	return { c.x + co * d.x - s * d.y, c.y + s * d.x + co * d.y };
}

} /* namespace */

FaceRig::FaceRig(const FeatureVector &neutral, cv::Size frame)
	: neutral_(neutral), frame_(frame), iod_(common::interOcularDistance(neutral))
{
	const cv::Rect2f box = common::landmarkBox(neutral);
	const float faceW = neutral[lm::kJawLast].x - neutral[lm::kJawFirst].x;

	axisX_ = 0.5f * (neutral[lm::kJawFirst].x + neutral[lm::kJawLast].x);
	radius_ = 0.5f * faceW * 1.15f;
	/* Turning about a line this far in front of the axis keeps the face from sliding sideways. */
	axisDepth_ = 0.3f * radius_;
	const cv::Point2f bridge = neutral[lm::kNoseBridgeFirst], base = neutral[33];
	noseCentre_ = 0.5f * (bridge + base);
	noseSigma_ = { 0.16f * iod_, 0.45f * std::max(base.y - bridge.y, 1.0f) };
	noseDepth_ = 0.28f * radius_;
	pivot_ = { box.x + 0.5f * box.width, box.y + 1.25f * box.height };
	maskCentre_ = { box.x + 0.5f * box.width, box.y + 0.3f * box.height };
	maskRadii_ = { 0.8f * box.width, 0.95f * box.height };
}

FeatureVector FaceRig::expression(const TalkParams &p) const
{
	FeatureVector e = neutral_;
	const float u = iod_;

	/* Mouth: the lower lip and jaw drop, the upper lip lifts a little. */
	const float gap = kMouthGap * u * p.mouthOpen;
	auto down = [&](std::size_t i, float amount) { e[i].y += amount; };
	for (auto [i, w] : { std::pair{ 66, 1.0f }, { 65, 0.85f }, { 67, 0.85f } })
		down(i, 0.8f * gap * w);
	for (auto [i, w] : { std::pair{ 62, 1.0f }, { 61, 0.85f }, { 63, 0.85f } })
		down(i, -0.2f * gap * w);
	for (auto [i, w] : { std::pair{ 57, 1.0f }, { 56, 0.9f }, { 58, 0.9f }, { 55, 0.6f }, { 59, 0.6f } })
		down(i, 0.8f * gap * w);
	for (auto [i, w] : { std::pair{ 51, 1.0f }, { 50, 0.9f }, { 52, 0.9f }, { 49, 0.6f }, { 53, 0.6f } })
		down(i, -0.15f * gap * w);
	for (std::size_t i : { 48, 54, 60, 64 })
		down(i, 0.3f * gap);
	/* The chin follows the jaw's hinge: most at the chin, none at the ears. */
	for (auto [i, w] : { std::pair{ 8, 0.75f }, { 7, 0.7f }, { 9, 0.7f }, { 6, 0.55f }, { 10, 0.55f },
			     { 5, 0.4f }, { 11, 0.4f }, { 4, 0.22f }, { 12, 0.22f }, { 3, 0.08f }, { 13, 0.08f } })
		down(i, gap * w);

	const float pull = kRoundPull * u * p.mouthRound * p.mouthOpen;
	for (auto [l, r, w] : { std::tuple{ 48, 54, 1.0f }, { 60, 64, 1.0f }, { 49, 53, 0.5f },
				{ 59, 55, 0.5f }, { 61, 63, 0.4f }, { 67, 65, 0.4f } }) {
		e[l].x += pull * w;
		e[r].x -= pull * w;
	}

	/* Blink: each upper-lid point travels to the lower-lid point below it. */
	for (auto [up, low] : { std::pair{ 37, 41 }, { 38, 40 }, { 43, 47 }, { 44, 46 } }) {
		const cv::Point2f d = neutral_[low] - neutral_[up];
		e[up] += 0.92f * p.blink * d;
		e[low] -= 0.08f * p.blink * d;
	}

	/* Brows: the middle of each arch rises most. */
	const float lift = kBrowLift * u * p.browRaise;
	for (std::size_t i = lm::kBrowLeftFirst; i <= lm::kBrowRightLast; ++i) {
		const std::size_t k = (i - lm::kBrowLeftFirst) % 5;
		const float w = (k == 2) ? 1.0f : (k == 1 || k == 3) ? 0.92f : 0.75f;
		e[i].y -= lift * w;
	}
	return e;
}

float FaceRig::depth(float xr, float y) const
{
	/* Clamped short of the silhouette so the turn stays invertible. */
	const float s = std::clamp(xr / radius_, -0.95f, 0.95f);
	float z = radius_ * std::sqrt(1.0f - s * s);
	const float nx = (axisX_ + xr - noseCentre_.x) / noseSigma_.width;
	const float ny = (y - noseCentre_.y) / noseSigma_.height;
	z += noseDepth_ * std::exp(-0.5f * (nx * nx + ny * ny));
	return z;
}

float FaceRig::turnedX(float xr, float y, float sinYaw, float cosYaw) const
{
	return xr * cosYaw + (depth(xr, y) - axisDepth_) * sinYaw;
}

cv::Point2f FaceRig::pose(cv::Point2f q, const TalkParams &p) const
{
	const float yaw = p.yawDeg * kDegToRad, roll = p.rollDeg * kDegToRad;
	const float x = axisX_ + turnedX(q.x - axisX_, q.y, std::sin(yaw), std::cos(yaw));
	cv::Point2f r = rotateAbout({ x, q.y }, pivot_, std::sin(roll), std::cos(roll));
	r.x += p.shiftX * static_cast<float>(frame_.width);
	r.y += p.shiftY * static_cast<float>(frame_.height);
	return r;
}

FeatureVector FaceRig::pose(const FeatureVector &fv, const TalkParams &p) const
{
	FeatureVector out;
	for (std::size_t i = 0; i < fv.size(); ++i)
		out[i] = pose(fv[i], p);
	return out;
}

float FaceRig::headMask(cv::Point2f q) const
{
	const float dx = (q.x - maskCentre_.x) / maskRadii_.width;
	const float dy = (q.y - maskCentre_.y) / maskRadii_.height;
	return 1.0f - smoothstep(1.0f, 1.5f, std::sqrt(dx * dx + dy * dy));
}

cv::Mat FaceRig::sourceMap(const TalkParams &p, const FeatureVector &expr) const
{
	const float yaw = p.yawDeg * kDegToRad, roll = p.rollDeg * kDegToRad;
	const float sy = std::sin(yaw), cy = std::cos(yaw);
	const float sr = std::sin(-roll), cr = std::cos(-roll);
	const cv::Point2f shift(p.shiftX * static_cast<float>(frame_.width),
				p.shiftY * static_cast<float>(frame_.height));

	/* Head pose, inverted on a coarse grid: undo shift and roll exactly, the turn by iteration. */
	const int gw = (frame_.width + kFieldStep - 1) / kFieldStep;
	const int gh = (frame_.height + kFieldStep - 1) / kFieldStep;
	const float offset = 0.5f * static_cast<float>(kFieldStep - 1);
	cv::Mat grid(gh, gw, CV_32FC2);
	for (int gy = 0; gy < gh; ++gy) {
		auto *row = grid.ptr<cv::Vec2f>(gy);
		for (int gx = 0; gx < gw; ++gx) {
			const cv::Point2f out(static_cast<float>(gx * kFieldStep) + offset,
					      static_cast<float>(gy * kFieldStep) + offset);
			const cv::Point2f u = rotateAbout(out - shift, pivot_, sr, cr);
			const float target = u.x - axisX_;
			float xr = target;
			for (int it = 0; it < kTurnIterations; ++it)
				xr += target - turnedX(xr, u.y, sy, cy);
			const cv::Point2f src(axisX_ + xr, u.y);
			const float m = headMask(src);
			row[gx] = cv::Vec2f(m * (src.x - out.x), m * (src.y - out.y));
		}
	}
	cv::Mat headDisp;
	cv::resize(grid, headDisp, cv::Size(gw * kFieldStep, gh * kFieldStep), 0, 0, cv::INTER_LINEAR);
	headDisp = headDisp(cv::Rect(0, 0, frame_.width, frame_.height));

	/* Expression: RBF of the backward landmark displacements, centred where they moved to. */
	std::vector<cv::Point2f> centres, values;
	for (std::size_t i = 0; i < common::kDlibPointCount; ++i) {
		centres.push_back(expr[i]);
		values.push_back(neutral_[i] - expr[i]);
	}
	const cv::Mat exprDisp = rbfDisplacementField(centres, values, kExpressionSigma * iod_,
						      kExpressionRidge, frame_, kFieldStep);

	/* photo = y + exprDisp(y) with y = out + headDisp(out). */
	cv::Mat y(frame_, CV_32FC2);
	for (int r = 0; r < frame_.height; ++r) {
		const auto *d = headDisp.ptr<cv::Vec2f>(r);
		auto *o = y.ptr<cv::Vec2f>(r);
		for (int c = 0; c < frame_.width; ++c)
			o[c] = cv::Vec2f(static_cast<float>(c) + d[c][0], static_cast<float>(r) + d[c][1]);
	}
	cv::Mat exprAtY;
	cv::remap(exprDisp, exprAtY, y, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar());
	return y + exprAtY;
}

} /* namespace facewire::tools */
