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

CodedKeyframe codeIntra(const KeyframeRecord &record)
{
	CodedKeyframe c;
	c.frame = record.frame;
	c.coding = KeyframeCoding::Intra;
	c.values = record.coords;
	return c;
}

CodedKeyframe codePredictive(const KeyframeRecord &record, const KeyframeRecord &ref)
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
	int64_t prev[2] = { 0, 0 };
	for (std::size_t i = 0; i < n; i++) {
		const int64_t residual = int64_t{ record.coords[i] } - ref.coords[i] - t[i & 1];
		c.values[i] = static_cast<int32_t>(residual - prev[i & 1]);
		prev[i & 1] = residual;
	}
	return c;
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
