/* SPDX-License-Identifier: MIT */
/* The shape model object's bytes (docs/protocol.md 11.12): fixed fields, mean, packed modes, steps, priors. */
#include "facewire/protocol/shape_model_object.h"

#include <algorithm>

#include "facewire/protocol/bit_reader.h"
#include "facewire/protocol/bit_writer.h"
#include "facewire/protocol/byte_reader.h"
#include "facewire/protocol/byte_writer.h"

namespace facewire::protocol {

namespace {

/* Bumped with any change of the layout below; a receiver refuses others (BadValue). */
constexpr uint8_t kObjectFormat = 1;
/* format, point count, K, mode bits, pose scale step (2), translation step (2). */
constexpr std::size_t kObjectFixedSize = 8;
constexpr unsigned kMinModeBits = 8;
constexpr unsigned kMaxModeBits = 16;
/* 4 pose, K coefficients, residual count, gap, delta. */
constexpr std::size_t kFixedPriors = 4 + 3;

/* One mode's bytes: 2P values of modeBits bits, MSB first, zero bits to the next byte. */
std::size_t modeBytes(std::size_t pointCount, unsigned modeBits)
{
	return (2 * pointCount * modeBits + 7) / 8;
}

/* The whole object's size for these header fields; at most about 34 KB, so no overflow. */
std::size_t objectSize(std::size_t pointCount, std::size_t modes, unsigned modeBits)
{
	return kObjectFixedSize + 2 * 2 * pointCount + modes * modeBytes(pointCount, modeBits) + modes * 2 * 2 +
	       (kFixedPriors + modes) * kIntPriorBytes + 1;
}

bool headerValid(std::size_t pointCount, std::size_t modes, unsigned modeBits, uint16_t poseScaleStep,
		 uint16_t translationStep)
{
	return pointCount >= 1 && pointCount <= kMaxPoints && modes >= 1 && modes <= kMaxRecordModes &&
	       modeBits >= kMinModeBits && modeBits <= kMaxModeBits && poseScaleStep > 0 && translationStep > 0;
}

bool priorValid(const IntPrior &p)
{
	return p.zero != 0 && p.sign != 0 && std::all_of(p.bucket.begin(), p.bucket.end(), [](uint8_t b) { return b != 0; });
}

/* Every prior in wire order, the way both directions walk them. */
template<typename Priors, typename Fn>
void forEachPrior(Priors &priors, Fn fn)
{
	for (auto &p : priors.pose)
		fn(p);
	for (auto &p : priors.coefficients)
		fn(p);
	fn(priors.residualCount);
	fn(priors.residualGap);
	fn(priors.residualDelta);
}

} /* namespace */

Result<std::vector<uint8_t>, EncodeError> encodeShapeModelObject(const ShapeModelObject &o)
{
	const std::size_t k = o.modes.size();
	const std::size_t n = 2 * static_cast<std::size_t>(o.pointCount);
	if (!headerValid(o.pointCount, k, o.modeBits, o.poseScaleStep, o.translationStep))
		return unexpected(EncodeError::BadValue);
	if (o.mean.size() != n || o.coefficientSteps.size() != k || o.sd.size() != k ||
	    o.priors.coefficients.size() != k)
		return unexpected(EncodeError::BadValue);
	/* Only the top modeBits bits of a mode value travel: the rest must be zero, or it would not come back. */
	const unsigned drop = kMaxModeBits - o.modeBits;
	const int32_t mask = (1 << drop) - 1;
	for (const std::vector<int16_t> &mode : o.modes)
		if (mode.size() != n || !std::all_of(mode.begin(), mode.end(), [&](int16_t v) { return (v & mask) == 0; }))
			return unexpected(EncodeError::BadValue);
	if (std::find(o.coefficientSteps.begin(), o.coefficientSteps.end(), 0) != o.coefficientSteps.end())
		return unexpected(EncodeError::BadValue);
	bool priorsValid = o.priors.residualFlag != 0;
	forEachPrior(o.priors, [&](const IntPrior &p) { priorsValid = priorsValid && priorValid(p); });
	if (!priorsValid)
		return unexpected(EncodeError::BadValue);
	const std::size_t size = objectSize(o.pointCount, k, o.modeBits);
	if (size > kMaxModelSize)
		return unexpected(EncodeError::TooLarge);

	std::vector<uint8_t> out;
	out.reserve(size);
	ByteWriter w(out);
	w.u8(kObjectFormat);
	w.u8(o.pointCount);
	w.u8(static_cast<uint8_t>(k));
	w.u8(o.modeBits);
	w.u16(o.poseScaleStep);
	w.u16(o.translationStep);
	for (int16_t v : o.mean)
		w.u16(static_cast<uint16_t>(v));
	for (const std::vector<int16_t> &mode : o.modes) {
		BitWriter bw(out);
		for (int16_t v : mode)
			bw.bits(static_cast<uint32_t>(v >> drop), o.modeBits);
		bw.finish();
	}
	for (uint16_t s : o.coefficientSteps)
		w.u16(s);
	for (uint16_t s : o.sd)
		w.u16(s);
	forEachPrior(o.priors, [&](const IntPrior &p) {
		w.u8(p.zero);
		w.u8(p.sign);
		for (uint8_t b : p.bucket)
			w.u8(b);
	});
	w.u8(o.priors.residualFlag);
	return out;
}

Result<ShapeModelObject, DecodeError> decodeShapeModelObject(std::span<const uint8_t> bytes)
{
	if (bytes.size() > kMaxModelSize)
		return unexpected(DecodeError::TooLarge);
	ByteReader r(bytes);
	ShapeModelObject o;
	uint8_t format, modes;
	if (!r.u8(format) || !r.u8(o.pointCount) || !r.u8(modes) || !r.u8(o.modeBits) || !r.u16(o.poseScaleStep) ||
	    !r.u16(o.translationStep))
		return unexpected(DecodeError::Truncated);
	if (format != kObjectFormat || !headerValid(o.pointCount, modes, o.modeBits, o.poseScaleStep, o.translationStep))
		return unexpected(DecodeError::BadValue);
	/* The header fixes the size: checked whole before anything is allocated. */
	const std::size_t size = objectSize(o.pointCount, modes, o.modeBits);
	if (size > kMaxModelSize)
		return unexpected(DecodeError::TooLarge);
	if (bytes.size() < size)
		return unexpected(DecodeError::Truncated);
	if (bytes.size() > size)
		return unexpected(DecodeError::LengthMismatch);

	const std::size_t n = 2 * static_cast<std::size_t>(o.pointCount);
	o.mean.resize(n);
	for (int16_t &v : o.mean) {
		uint16_t u = 0;
		(void)r.u16(u);
		v = static_cast<int16_t>(u);
	}
	const unsigned drop = kMaxModeBits - o.modeBits;
	const uint32_t sign = uint32_t{ 1 } << (o.modeBits - 1);
	o.modes.assign(modes, std::vector<int16_t>(n));
	for (std::vector<int16_t> &mode : o.modes) {
		std::span<const uint8_t> packed;
		(void)r.bytes(modeBytes(o.pointCount, o.modeBits), packed);
		BitReader br(packed);
		for (int16_t &v : mode) {
			uint32_t u = 0;
			(void)br.bits(o.modeBits, u);
			/* Sign-extended, then back to the top bits of 16: always within int16. */
			const int32_t value = static_cast<int32_t>((u ^ sign) - sign) * (int32_t{ 1 } << drop);
			v = static_cast<int16_t>(value);
		}
		uint32_t pad = 0;
		(void)br.bits(static_cast<unsigned>(br.remainingBits()), pad);
		if (pad != 0)
			return unexpected(DecodeError::BadValue);
	}
	o.coefficientSteps.resize(modes);
	for (uint16_t &s : o.coefficientSteps) {
		(void)r.u16(s);
		if (s == 0)
			return unexpected(DecodeError::BadValue);
	}
	o.sd.resize(modes);
	for (uint16_t &s : o.sd)
		(void)r.u16(s);
	o.priors.coefficients.resize(modes);
	bool priorsValid = true;
	forEachPrior(o.priors, [&](IntPrior &p) {
		(void)(r.u8(p.zero) && r.u8(p.sign));
		for (uint8_t &b : p.bucket)
			(void)r.u8(b);
		priorsValid = priorsValid && priorValid(p);
	});
	(void)r.u8(o.priors.residualFlag);
	if (!priorsValid || o.priors.residualFlag == 0)
		return unexpected(DecodeError::BadValue);
	return o;
}

} /* namespace facewire::protocol */
