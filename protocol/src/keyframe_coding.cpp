/* SPDX-License-Identifier: MIT */
/* Mean-translation prediction of keyframes, residuals chained point to point, and the exact inverse. */
#include "facewire/protocol/keyframe_coding.h"

#include <algorithm>
#include <climits>
#include <cstdint>
#include <span>

#include "facewire/protocol/int_model.h"

namespace facewire::protocol {

namespace {

/* floor(a / b) for b > 0, which C++'s truncating division is not for a < 0. */
int64_t floorDiv(int64_t a, int64_t b)
{
	const int64_t q = a / b;
	return (a % b != 0 && a < 0) ? q - 1 : q;
}

} /* namespace */

/*
 * Fitted to the residuals of keyframes 8 frames apart on the six shared
 * clips (Prim's minimum spanning tree from point 33 on the mean absolute
 * difference of two points' residuals): 10-13% fewer residual bits than the
 * chain on the three speech clips it never saw (docs/protocol.md 11.17). The chin follows the lower lip, the mouth the nose's base, each
 * eye its own corners: points that move together, not those numbered together.
 */
const std::array<int8_t, kSchemeDlib68Iris2Points> kPredictionParent = {
	1, 2, 3, 4, 5, 6, 7, 8, 66, 8, 9, 10, 11, 12, 13, 14, 15,	/* jaw 0..16 */
	36, 17, 18, 19, 20, 21, 22, 23, 24, 25,				/* brows 17..26 */
	28, 29, 30, 33, 32, 33, -1, 33, 34,				/* nose 27..35 */
	41, 36, 37, 42, 39, 40, 27, 44, 45, 46, 47, 42,			/* eyes 36..47 */
	60, 61, 51, 32, 51, 63, 64, 56, 57, 58, 59, 60,			/* outer lips 48..59 */
	49, 62, 51, 62, 53, 56, 65, 66,					/* inner lips 60..67 */
	40, 47,								/* irises 68, 69 */
};

const std::array<uint8_t, kSchemeDlib68Iris2Points> kPredictionOrder = {
	33, 32, 31, 34, 35, 30, 29, 28, 27, 42, 47, 46, 45, 39, 40, 41, 36, 44, 43, 37, 38, 51, 50, 62,
	61, 63, 52, 49, 53, 60, 48, 64, 54, 59, 58, 57, 56, 65, 66, 67, 55, 17, 18, 19, 20, 21, 22, 23,
	24, 25, 26, 69, 68, 8, 9, 7, 10, 11, 12, 13, 14, 15, 16, 6, 5, 4, 3, 2, 1, 0,
};

CodedKeyframe codeIntra(const KeyframeRecord &record)
{
	CodedKeyframe c;
	c.frame = record.frame;
	c.coding = KeyframeCoding::Intra;
	c.values = record.coords;
	return c;
}

CodedKeyframe codePredictive(const KeyframeRecord &record, const KeyframeRecord &ref, PointPrediction prediction)
{
	CodedKeyframe c;
	c.frame = record.frame;
	c.coding = KeyframeCoding::Predictive;
	c.reference = ref.frame;

	const std::size_t n = std::min(record.coords.size(), ref.coords.size());
	const int64_t points = static_cast<int64_t>(n / 2);
	int64_t sum[2] = { 0, 0 };
	for (std::size_t i = 0; i < n; i++)
		sum[i & 1] += int64_t{ record.coords[i] } - ref.coords[i];
	int64_t t[2] = { 0, 0 };
	if (points > 0)
		for (int a = 0; a < 2; a++)
			t[a] = floorDiv(2 * sum[a] + points, 2 * points);
	c.tx = static_cast<int32_t>(t[0]);
	c.ty = static_cast<int32_t>(t[1]);

	/*
	 * Neighbouring points move together (a jaw, a lip, a brow), so each
	 * residual is sent as its difference from the previous point's residual
	 * on the same axis: on real clips this takes a quarter off the bits.
	 */
	c.values.resize(n);
	if (prediction == PointPrediction::Tree && n == 2 * kPredictionParent.size()) {
		c.prediction = PointPrediction::Tree;
		auto residual = [&](std::size_t i) { return int64_t{ record.coords[i] } - ref.coords[i] - t[i & 1]; };
		for (std::size_t i = 0; i < n; i++) {
			const int parent = kPredictionParent[i / 2];
			c.values[i] = static_cast<int32_t>(residual(i) - (parent < 0 ? 0 : residual(2 * parent + (i & 1))));
		}
		return c;
	}
	int64_t prev[2] = { 0, 0 };
	for (std::size_t i = 0; i < n; i++) {
		const int64_t residual = int64_t{ record.coords[i] } - ref.coords[i] - t[i & 1];
		c.values[i] = static_cast<int32_t>(residual - prev[i & 1]);
		prev[i & 1] = residual;
	}
	return c;
}

std::vector<int32_t> chooseWithinSlack(const KeyframeRecord &record, const KeyframeRecord &ref,
				       PointPrediction prediction)
{
	const std::size_t n = record.coords.size();
	if (record.low.size() != n || record.high.size() != n || ref.coords.size() != n || n < 2)
		return record.coords;
	const int64_t points = static_cast<int64_t>(n / 2);
	int64_t sum[2] = { 0, 0 };
	for (std::size_t i = 0; i < n; i++)
		sum[i & 1] += int64_t{ record.coords[i] } - ref.coords[i];
	int64_t t[2];
	for (int a = 0; a < 2; a++)
		t[a] = floorDiv(2 * sum[a] + points, 2 * points);

	std::vector<int32_t> out = record.coords;
	std::vector<int64_t> residual(n, 0);
	auto choose = [&](std::size_t i, int64_t predictedResidual) {
		const int64_t target = int64_t{ ref.coords[i] } + t[i & 1] + predictedResidual;
		const int64_t lo = std::min<int64_t>(record.low[i], record.coords[i]);
		const int64_t hi = std::max<int64_t>(record.high[i], record.coords[i]);
		out[i] = static_cast<int32_t>(std::clamp(target, lo, hi));
		residual[i] = int64_t{ out[i] } - ref.coords[i] - t[i & 1];
	};
	if (prediction == PointPrediction::Tree && n == 2 * kPredictionParent.size()) {
		for (const uint8_t p : kPredictionOrder)
			for (std::size_t a = 0; a < 2; a++) {
				const int parent = kPredictionParent[p];
				choose(2 * p + a, parent < 0 ? 0 : residual[2 * parent + a]);
			}
		return out;
	}
	for (std::size_t i = 0; i < n; i++)
		choose(i, i < 2 ? 0 : residual[i - 2]);
	return out;
}

bool predictiveInRange(const CodedKeyframe &coded)
{
	return std::all_of(coded.values.begin(), coded.values.end(), [](int32_t v) {
		return v >= kMinChainedResidual && v <= kMaxChainedResidual;
	});
}

Result<KeyframeRecord, DecodeError> resolveKeyframe(const CodedKeyframe &coded, const KeyframeRecord *ref)
{
	KeyframeRecord r;
	r.frame = coded.frame;
	if (coded.coding == KeyframeCoding::Intra) {
		for (int32_t v : coded.values)
			if (v < kCoordMin || v > kCoordMax)
				return unexpected(DecodeError::BadValue);
		r.coords = coded.values;
		return r;
	}
	if (!ref || ref->frame != coded.reference)
		return unexpected(DecodeError::MissingReference);
	if (ref->coords.size() != coded.values.size())
		return unexpected(DecodeError::BadValue);
	r.coords.resize(coded.values.size());
	if (coded.prediction == PointPrediction::Tree) {
		if (coded.values.size() != 2 * kPredictionParent.size())
			return unexpected(DecodeError::BadValue);
		/* Parents first: each residual is its value plus its parent's residual (64-bit, at most 70 deep). */
		std::array<int64_t, 2 * kSchemeDlib68Iris2Points> residual{};
		for (const uint8_t p : kPredictionOrder)
			for (std::size_t a = 0; a < 2; a++) {
				const int parent = kPredictionParent[p];
				const std::size_t i = 2 * p + a;
				residual[i] = coded.values[i] + (parent < 0 ? 0 : residual[2 * parent + a]);
				const int64_t v = int64_t{ ref->coords[i] } + (a ? coded.ty : coded.tx) + residual[i];
				if (v < kCoordMin || v > kCoordMax)
					return unexpected(DecodeError::BadValue);
				r.coords[i] = static_cast<int32_t>(v);
			}
		return r;
	}
	int64_t residual[2] = { 0, 0 };
	for (std::size_t i = 0; i < coded.values.size(); i++) {
		residual[i & 1] += coded.values[i];
		/* 64-bit: at most 255 points of 31-bit values cannot overflow before the range check. */
		const int64_t v = int64_t{ ref->coords[i] } + ((i & 1) ? coded.ty : coded.tx) + residual[i & 1];
		if (v < kCoordMin || v > kCoordMax)
			return unexpected(DecodeError::BadValue);
		r.coords[i] = static_cast<int32_t>(v);
	}
	return r;
}

CodedKeyframe codeModel(const KeyframeRecord &record, const KeyframeRecord *ref)
{
	CodedKeyframe c;
	c.frame = record.frame;
	c.coding = KeyframeCoding::ModelIntra;
	if (!record.model)
		return c;
	const KeyframeModelCodes &m = *record.model;
	c.modelTag = m.tag;
	c.model.residual = m.residual;
	auto split = [&c](std::span<const int32_t> v) {
		for (std::size_t i = 0; i < v.size(); i++) {
			if (i < c.model.pose.size())
				c.model.pose[i] = v[i];
			else
				c.model.coefficients.push_back(v[i]);
		}
	};
	if (ref && ref->model && ref->model->tag == m.tag && ref->model->codes.size() == m.codes.size()) {
		std::vector<int32_t> d(m.codes.size());
		bool fits = true;
		for (std::size_t i = 0; i < d.size(); i++) {
			const int64_t v = int64_t{ m.codes[i] } - ref->model->codes[i];
			fits = fits && v >= -int64_t{ kIntMaxMagnitude } && v <= int64_t{ kIntMaxMagnitude };
			d[i] = fits ? static_cast<int32_t>(v) : 0;
		}
		if (fits) {
			c.coding = KeyframeCoding::ModelPredictive;
			c.reference = ref->frame;
			split(d);
			return c;
		}
	}
	split(m.codes);
	return c;
}

bool modelInRange(const CodedKeyframe &coded)
{
	auto ok = [](int32_t v) { return v >= -int32_t{ kIntMaxMagnitude } && v <= int32_t{ kIntMaxMagnitude }; };
	return std::all_of(coded.model.pose.begin(), coded.model.pose.end(), ok) &&
	       std::all_of(coded.model.coefficients.begin(), coded.model.coefficients.end(), ok) &&
	       std::all_of(coded.model.residual.begin(), coded.model.residual.end(),
			   [&ok](const ResidualPoint &p) { return ok(p.dx) && ok(p.dy); });
}

Result<KeyframeRecord, DecodeError> resolveModelKeyframe(const CodedKeyframe &coded, const KeyframeRecord *ref,
							 const ModelSynthesis *synthesis, std::size_t pointCount)
{
	if (!isModelCoding(coded.coding))
		return unexpected(DecodeError::BadValue);
	KeyframeModelCodes m;
	m.tag = coded.modelTag;
	m.residual = coded.model.residual;
	m.codes.assign(coded.model.pose.begin(), coded.model.pose.end());
	m.codes.insert(m.codes.end(), coded.model.coefficients.begin(), coded.model.coefficients.end());
	if (coded.coding == KeyframeCoding::ModelPredictive) {
		if (!ref || ref->frame != coded.reference || !ref->model || ref->model->tag != m.tag)
			return unexpected(DecodeError::MissingReference);
		if (ref->model->codes.size() != m.codes.size())
			return unexpected(DecodeError::BadValue);
		for (std::size_t i = 0; i < m.codes.size(); i++) {
			const int64_t v = int64_t{ ref->model->codes[i] } + m.codes[i];
			if (v < INT32_MIN || v > INT32_MAX)
				return unexpected(DecodeError::BadValue);
			m.codes[i] = static_cast<int32_t>(v);
		}
	}
	if (!synthesis)
		return unexpected(DecodeError::UnknownModel);
	Result<std::vector<int32_t>, DecodeError> coords = synthesis->synthesise(m.tag, m.codes);
	if (!coords)
		return unexpected(coords.error());
	if (coords->size() != 2 * pointCount)
		return unexpected(DecodeError::BadValue);
	KeyframeRecord r;
	r.frame = coded.frame;
	r.coords = std::move(*coords);
	for (const ResidualPoint &p : m.residual) {
		if (p.index >= pointCount)
			return unexpected(DecodeError::BadValue);
		const int64_t x = int64_t{ r.coords[2 * p.index] } + p.dx;
		const int64_t y = int64_t{ r.coords[2 * p.index + 1] } + p.dy;
		if (x < kCoordMin || x > kCoordMax || y < kCoordMin || y > kCoordMax)
			return unexpected(DecodeError::BadValue);
		r.coords[2 * p.index] = static_cast<int32_t>(x);
		r.coords[2 * p.index + 1] = static_cast<int32_t>(y);
	}
	for (int32_t v : r.coords)
		if (v < kCoordMin || v > kCoordMax)
			return unexpected(DecodeError::BadValue);
	r.model = std::move(m);
	return r;
}

} /* namespace facewire::protocol */
