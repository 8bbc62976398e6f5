/* SPDX-License-Identifier: MIT */
/* The shape-model study's measurements: fit error, keyframe coding bits, residuals. */
#include "shape_study.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "facewire/common/interpolation.h"
#include "facewire/common/quantile.h"
#include "facewire/sender/keyframe_pipeline.h"

namespace facewire::tools {

using common::FeatureVector;

namespace {

/* A residual point's index: 70 points need 7 bits. */
constexpr int kResidualIndexBits = 7;

int ueBits(uint32_t v)
{
	int n = 0;
	for (uint64_t x = uint64_t{ v } + 1; x > 1; x >>= 1)
		++n;
	return 2 * n + 1;
}

uint32_t zigzag(int32_t v)
{
	return v >= 0 ? 2u * static_cast<uint32_t>(v) : 2u * static_cast<uint32_t>(-(v + 1)) + 1u;
}

} /* namespace */

double quantileOf(std::vector<double> v, double p)
{
	return common::quantile(std::move(v), p);
}

int expGolombBits(int32_t v)
{
	return ueBits(zigzag(v));
}

double entropyBits(const std::vector<int32_t> &values)
{
	if (values.empty())
		return 0;
	std::map<int32_t, int64_t> counts;
	for (int32_t v : values)
		++counts[v];
	const double n = static_cast<double>(values.size());
	double h = 0;
	for (const auto &[v, c] : counts) {
		const double p = static_cast<double>(c) / n;
		h -= p * std::log2(p);
	}
	return h;
}

double adaptiveRiceBits(const std::vector<int32_t> &values)
{
	/* LOCO-I: k is the smallest with N * 2^k >= A (A: sum of past |zz|, N: their count), halved every 64. */
	int64_t a = 2, n = 1;
	double bits = 0;
	for (int32_t v : values) {
		const uint32_t u = zigzag(v);
		int k = 0;
		while ((n << k) < a && k < 24)
			++k;
		/* Unary quotient with an escape at 20, as docs/protocol.md's rice_k. */
		const uint32_t q = u >> k;
		bits += q < 20 ? static_cast<double>(q) + 1.0 + k : 20.0 + 31.0;
		a += u;
		if (++n == 64) {
			a /= 2;
			n /= 2;
		}
	}
	return bits;
}

common::Result<ShapeTrack, std::string> readLandmarkCsv(const std::string &path, double fps, bool smooth,
							const common::LandmarkFilterConfig &filter)
{
	using common::unexpected;
	if (!(fps > 0))
		return unexpected(path + ": no frame rate");
	std::ifstream in(path);
	if (!in)
		return unexpected(path + ": cannot open");
	std::string line;
	if (!std::getline(in, line) || line.rfind("frame,face", 0) != 0)
		return unexpected(path + ": not a facewire-eval landmark CSV (header)");
	ShapeTrack track;
	track.fps = fps;
	track.name = path;
	common::LandmarkFilter smoother(filter);
	const float dt = static_cast<float>(1.0 / fps);
	int64_t row = 0;
	while (std::getline(in, line)) {
		if (line.empty())
			continue;
		std::istringstream s(line);
		std::string cell;
		std::vector<double> v;
		while (std::getline(s, cell, ',')) {
			char *end = nullptr;
			const double x = std::strtod(cell.c_str(), &end);
			if (end == cell.c_str())
				return unexpected(path + ": line " + std::to_string(row + 2) + ": not a number");
			v.push_back(x);
		}
		if (v.size() != 2 + 2 * common::kFeaturePointCount)
			return unexpected(path + ": line " + std::to_string(row + 2) + ": " + std::to_string(v.size()) +
					  " fields, not 142");
		if (static_cast<int64_t>(v[0]) != row)
			return unexpected(path + ": line " + std::to_string(row + 2) + ": frames out of order");
		FeatureVector fv;
		for (std::size_t p = 0; p < common::kFeaturePointCount; ++p)
			fv[p] = common::Point(static_cast<float>(v[2 + 2 * p]), static_cast<float>(v[3 + 2 * p]));
		const bool face = v[1] != 0;
		if (face && smooth)
			fv = smoother.filter(fv, dt);
		else if (!face)
			smoother.reset();
		track.points.push_back(fv);
		track.faceFound.push_back(face);
		++row;
	}
	if (track.points.empty())
		return unexpected(path + ": no frames");
	return track;
}

void ErrorAccumulator::add(const FeatureVector &measured, const FeatureVector &shown)
{
	const double scale = 100.0 / std::max(1e-6f, common::interOcularDistance(measured));
	double worst = 0;
	for (std::size_t p = 0; p < common::kFeaturePointCount; ++p) {
		const double e = std::hypot(static_cast<double>(shown[p].x) - measured[p].x,
					    static_cast<double>(shown[p].y) - measured[p].y);
		px_.push_back(e);
		iod_.push_back(e * scale);
		for (std::size_t g = 0; g < std::size(kPointGroups); ++g)
			if (p >= kPointGroups[g].first && p <= kPointGroups[g].last)
				groups_[g].push_back(e);
		sumPx_ += e;
		sumIod_ += e * scale;
		worst = std::max(worst, e);
	}
	for (int b = 0; b < 3; ++b)
		if (worst > kResidualBounds[b])
			++over_[b];
	++frames_;
}

ErrorStats ErrorAccumulator::stats() const
{
	ErrorStats s;
	s.frames = frames_;
	if (px_.empty())
		return s;
	const double n = static_cast<double>(px_.size());
	s.meanPx = sumPx_ / n;
	s.meanIod = sumIod_ / n;
	s.maxPx = *std::max_element(px_.begin(), px_.end());
	s.maxIod = *std::max_element(iod_.begin(), iod_.end());
	s.p99Px = quantileOf(px_, 0.99);
	s.p99Iod = quantileOf(iod_, 0.99);
	for (int b = 0; b < 3; ++b)
		s.overBound[b] = static_cast<double>(over_[b]) / static_cast<double>(frames_);
	for (const auto &g : groups_)
		s.groupP99Px.push_back(quantileOf(g, 0.99));
	return s;
}

std::vector<FeatureVector> trainingFrames(const ShapeTrack &track, double seconds)
{
	const std::size_t last = seconds > 0 ? std::min(track.points.size(), static_cast<std::size_t>(std::llround(seconds * track.fps)))
					     : track.points.size();
	std::vector<FeatureVector> out;
	for (std::size_t f = 0; f < last; ++f)
		if (track.faceFound[f])
			out.push_back(track.points[f]);
	return out;
}

common::Result<ErrorStats, std::string> fitError(const common::ShapeModel &model, const ShapeTrack &track,
						 std::size_t first, std::size_t last)
{
	ErrorAccumulator acc;
	last = std::min(last, track.points.size());
	for (std::size_t f = first; f < last; ++f) {
		if (!track.faceFound[f])
			continue;
		const auto fit = common::fitShapeModel(model, track.points[f]);
		if (!fit)
			return common::unexpected(track.name + ": frame " + std::to_string(f) + ": fit: " +
						  common::shapeModelErrorName(fit.error()));
		const auto shown = common::synthesiseShape(model, *fit);
		if (!shown)
			return common::unexpected(std::string("synthesis: ") + common::shapeModelErrorName(shown.error()));
		acc.add(track.points[f], *shown);
	}
	return acc.stats();
}

common::Result<ErrorStats, std::string> scheduledFitError(const ShapeTrack &track, const std::vector<double> &schedule,
							  std::size_t modes)
{
	ErrorAccumulator acc;
	std::size_t current = SIZE_MAX;
	common::ShapeModel model;
	common::ShapeLearnOptions lo;
	lo.modes = modes;
	for (std::size_t f = 0; f < track.points.size(); ++f) {
		std::size_t use = SIZE_MAX;
		for (std::size_t i = 0; i < schedule.size(); ++i)
			if (static_cast<double>(f) >= schedule[i] * track.fps)
				use = i;
		if (use == SIZE_MAX || !track.faceFound[f])
			continue;
		if (use != current) {
			auto m = common::learnShapeModel(trainingFrames(track, schedule[use]), lo);
			if (!m)
				return common::unexpected(track.name + ": model of " + std::to_string(schedule[use]) +
							  " s: " + common::shapeModelErrorName(m.error()));
			model = std::move(*m);
			current = use;
		}
		const auto fit = common::fitShapeModel(model, track.points[f]);
		if (!fit)
			return common::unexpected(track.name + ": frame " + std::to_string(f) + ": fit: " +
						  common::shapeModelErrorName(fit.error()));
		const auto shown = common::synthesiseShape(model, *fit);
		if (!shown)
			return common::unexpected(track.name + ": frame " + std::to_string(f) + ": synthesis: " +
						  common::shapeModelErrorName(shown.error()));
		acc.add(track.points[f], *shown);
	}
	return acc.stats();
}

common::Result<std::vector<FeatureVector>, std::string> transplant(const common::ShapeModel &donor,
								  std::span<const FeatureVector> frames,
								  const common::ShapeModel &target)
{
	common::ShapeModel poseOnly;
	poseOnly.mean = donor.mean;
	std::vector<FeatureVector> out;
	out.reserve(frames.size());
	const float scale = target.referenceScale > 0 ? target.referenceScale : 1.0f;
	for (const FeatureVector &y : frames) {
		const auto fit = common::fitShapeModel(poseOnly, y, 1);
		if (!fit)
			return common::unexpected(std::string("transplant: ") + common::shapeModelErrorName(fit.error()));
		const common::SimilarityTransform back = fit->pose.inverse();
		FeatureVector moved;
		for (std::size_t i = 0; i < common::kFeaturePointCount; ++i) {
			const common::Point x = back.apply(y[i]);
			const common::Point d(x.x - donor.mean[2 * i], x.y - donor.mean[2 * i + 1]);
			moved[i] = common::Point((target.mean[2 * i] + d.x) * scale, (target.mean[2 * i + 1] + d.y) * scale);
		}
		out.push_back(moved);
	}
	return out;
}

std::vector<int64_t> paperKeyframes(const ShapeTrack &track)
{
	sender::KeyframePipeline pipeline(common::SelectorConfig{}, sender::KeyframeMode::Interp);
	std::vector<sender::Keyframe> keys;
	for (std::size_t f = 0; f < track.points.size(); ++f)
		pipeline.push(static_cast<int64_t>(f), track.faceFound[f], track.points[f], keys);
	pipeline.finish(keys);
	std::vector<int64_t> out;
	for (const auto &k : keys)
		out.push_back(k.frame);
	std::sort(out.begin(), out.end());
	out.erase(std::unique(out.begin(), out.end()), out.end());
	return out;
}

std::vector<int64_t> evenKeyframes(const ShapeTrack &track, int period)
{
	std::vector<int64_t> out;
	int64_t last = -1;
	for (std::size_t f = 0; f < track.points.size(); ++f) {
		if (!track.faceFound[f])
			continue;
		if (out.empty() || static_cast<int64_t>(f) - out.back() >= period)
			out.push_back(static_cast<int64_t>(f));
		last = static_cast<int64_t>(f);
	}
	if (last >= 0 && out.back() != last)
		out.push_back(last);
	return out;
}

common::Result<CodingStats, std::string> codeKeyframes(const common::QuantisedShapeModel &model, const ShapeTrack &track,
						       const std::vector<int64_t> &keyframes)
{
	using common::unexpected;
	const auto sent = common::dequantiseShapeModel(model);
	if (!sent)
		return unexpected(std::string("model: ") + common::shapeModelErrorName(sent.error()));
	const std::size_t k = model.modes.size();
	const float tstep = std::ldexp(static_cast<float>(model.translationStep), -common::kTranslationStepFracBits);

	CodingStats st;
	ErrorAccumulator decodedAcc, residualAcc[3];
	std::vector<std::vector<int32_t>> coefDelta(k), poseDelta(4);
	std::vector<FeatureVector> shownPlain, shownResidual, exact;
	std::vector<int64_t> frames;
	std::vector<int32_t> prev;
	double residualBits[3] = { 0, 0, 0 };
	int64_t residualFrames[3] = { 0, 0, 0 };
	for (int64_t kf : keyframes) {
		const std::size_t f = static_cast<std::size_t>(kf);
		if (f >= track.points.size() || !track.faceFound[f])
			continue;
		const FeatureVector &measured = track.points[f];
		const auto fit = common::fitShapeModel(*sent, measured);
		if (!fit)
			return unexpected(track.name + ": keyframe " + std::to_string(kf) + ": fit: " +
					  common::shapeModelErrorName(fit.error()));
		const auto code = common::quantiseShapeFit(model, *fit);
		if (!code)
			return unexpected(track.name + ": keyframe " + std::to_string(kf) + ": quantise: " +
					  common::shapeModelErrorName(code.error()));
		const auto shown = common::synthesiseQuantised(model, *code);
		if (!shown)
			return unexpected(track.name + ": keyframe " + std::to_string(kf) + ": synthesis: " +
					  common::shapeModelErrorName(shown.error()));
		std::vector<int32_t> params(code->coefficients.begin(), code->coefficients.end());
		params.insert(params.end(), { code->a, code->b, code->tx, code->ty });
		if (!prev.empty()) {
			for (std::size_t m = 0; m < k; ++m)
				coefDelta[m].push_back(params[m] - prev[m]);
			for (std::size_t p = 0; p < 4; ++p)
				poseDelta[p].push_back(params[k + p] - prev[k + p]);
		}
		prev = params;
		decodedAcc.add(measured, *shown);

		const auto r = common::pointResidual(measured, *shown);
		if (!r)
			return unexpected(std::string("residual: ") + common::shapeModelErrorName(r.error()));
		FeatureVector corrected15 = *shown;
		for (int b = 0; b < 3; ++b) {
			const auto over = common::pointsOverBound(*r, kResidualBounds[b]);
			FeatureVector corrected = *shown;
			residualBits[b] += 1; /* has-residual flag */
			if (!over.empty()) {
				++residualFrames[b];
				residualBits[b] += ueBits(static_cast<uint32_t>(over.size() - 1));
				for (std::size_t p : over) {
					const auto dx = static_cast<int32_t>(std::lround(r->delta[p].x / tstep));
					const auto dy = static_cast<int32_t>(std::lround(r->delta[p].y / tstep));
					residualBits[b] += kResidualIndexBits + expGolombBits(dx) + expGolombBits(dy);
					corrected[p] += common::Point(static_cast<float>(dx) * tstep, static_cast<float>(dy) * tstep);
				}
			}
			residualAcc[b].add(measured, corrected);
			if (b == 1)
				corrected15 = corrected;
		}
		shownPlain.push_back(*shown);
		shownResidual.push_back(corrected15);
		exact.push_back(measured);
		frames.push_back(kf);
	}
	st.keyframes = static_cast<int64_t>(frames.size());
	if (frames.empty())
		return unexpected(track.name + ": no keyframe with a face");
	const double seconds = static_cast<double>(track.points.size()) / track.fps;
	st.keyframesPerSecond = static_cast<double>(st.keyframes) / seconds;
	st.decoded = decodedAcc.stats();
	for (const auto &d : coefDelta) {
		st.coefficientEntropyBits += entropyBits(d);
		st.coefficientRiceBits += d.empty() ? 0 : adaptiveRiceBits(d) / static_cast<double>(d.size());
	}
	for (const auto &d : poseDelta) {
		st.poseEntropyBits += entropyBits(d);
		st.poseRiceBits += d.empty() ? 0 : adaptiveRiceBits(d) / static_cast<double>(d.size());
	}
	for (int b = 0; b < 3; ++b) {
		st.residualShare[b] = static_cast<double>(residualFrames[b]) / static_cast<double>(st.keyframes);
		st.residualBits[b] = residualBits[b] / static_cast<double>(st.keyframes);
		st.withResidual[b] = residualAcc[b].stats();
	}

	/* The receiver's eq. 2 between consecutive keyframes, on every face frame between them. */
	ErrorAccumulator plain, withRes, exactAcc;
	for (std::size_t i = 0; i + 1 < frames.size(); ++i) {
		const int64_t a = frames[i], b = frames[i + 1];
		for (int64_t f = a; f < b || (i + 2 == frames.size() && f == b); ++f) {
			const std::size_t u = static_cast<std::size_t>(f);
			if (!track.faceFound[u])
				continue;
			const FeatureVector &m = track.points[u];
			plain.add(m, common::interpolateFeatures(shownPlain[i], a, shownPlain[i + 1], b, f));
			withRes.add(m, common::interpolateFeatures(shownResidual[i], a, shownResidual[i + 1], b, f));
			exactAcc.add(m, common::interpolateFeatures(exact[i], a, exact[i + 1], b, f));
		}
	}
	st.interpolated = plain.stats();
	st.interpolatedResidual = withRes.stats();
	st.interpolatedExact = exactAcc.stats();
	return st;
}

} /* namespace facewire::tools */
