/* SPDX-License-Identifier: MIT */
/* Header, the eight messages and the trailer, in docs/protocol.md order. */
#include "facewire/protocol/datagram.h"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <optional>

#include "facewire/protocol/bit_reader.h"
#include "facewire/protocol/bit_writer.h"
#include "facewire/protocol/byte_reader.h"
#include "facewire/protocol/byte_writer.h"
#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/range_bits.h"
#include "facewire/protocol/range_coder.h"

namespace facewire::protocol {

namespace {

constexpr int64_t kMaxTranslation = (int64_t{ 1 } << 29) - 1;

bool inCoordRange(int64_t v) { return v >= kCoordMin && v <= kCoordMax; }

/* ---- SESSION ---------------------------------------------------------- */

/* The range rules of every SESSION field; TooLarge is the receiver's own limit. */
bool sessionValid(const SessionParams &s)
{
	if (s.width == 0 || s.height == 0 || s.frameRateNum == 0 || s.frameRateDen == 0)
		return false;
	/* v1 knows one landmark scheme, and it fixes the point count. */
	if (s.scheme != kSchemeDlib68Iris2 || s.pointCount != kSchemeDlib68Iris2Points)
		return false;
	if (s.quantStep == 0 || s.lookahead == 0)
		return false;
	if (static_cast<uint8_t>(s.thresholdMode) > static_cast<uint8_t>(ThresholdMode::RelativeIod))
		return false;
	const uint8_t codec = static_cast<uint8_t>(s.textureCodec);
	if (codec < static_cast<uint8_t>(TextureCodec::Jpeg) || codec > static_cast<uint8_t>(kLastTextureCodec))
		return false;
	if (s.textureSize == 0 || s.fragmentSize == 0 || s.fragmentSize > kMaxFragmentPayload)
		return false;
	const uint64_t count = (static_cast<uint64_t>(s.textureSize) + s.fragmentSize - 1) / s.fragmentSize;
	return count == s.fragmentCount;
}

/* The v2 fields: within their bounds, and all 0 in a v1 SESSION (which cannot carry them). */
bool sessionV2Valid(const SessionParams &s, uint8_t version)
{
	constexpr std::array<uint32_t, kMaxTextureLayers - 1> none{};
	if (version == kVersion)
		return s.maxDelayMs == 0 && s.residualBound == 0 && s.modelId == 0 && s.modelSize == 0 &&
		       s.modelFragments == 0 && s.modelCrc == 0 && !s.cropped() && s.cropX == 0 && s.cropY == 0 &&
		       s.cropHeight == 0 && s.textureLayers == 1 && s.coarseCodec == 0 && s.layerEnd == none &&
		       s.layerCrc == none;
	if (s.maxDelayMs > kMaxDelayMs)
		return false;
	/* The crop: all 0, or a rectangle of at least one pixel inside the frame. */
	if (s.cropped() || s.cropHeight != 0 || s.cropX != 0 || s.cropY != 0) {
		if (s.cropWidth == 0 || s.cropHeight == 0 || uint32_t{ s.cropX } + s.cropWidth > s.width ||
		    uint32_t{ s.cropY } + s.cropHeight > s.height)
			return false;
	}
	/* Layers: ends strictly increasing inside the texture, every unused entry 0. */
	if (s.textureLayers == 0 || s.textureLayers > kMaxTextureLayers)
		return false;
	if (s.coarseCodec != 0 && (s.textureLayers == 1 || s.coarseCodec > static_cast<uint8_t>(kLastTextureCodec)))
		return false;
	uint32_t previous = 0;
	for (uint8_t i = 0; i + 1 < kMaxTextureLayers; ++i) {
		if (i + 1 < s.textureLayers) {
			if (s.layerEnd[i] <= previous || s.layerEnd[i] >= s.textureSize)
				return false;
			previous = s.layerEnd[i];
		} else if (s.layerEnd[i] != 0 || s.layerCrc[i] != 0) {
			return false;
		}
	}
	if (s.modelId == 0)
		return s.modelSize == 0 && s.modelFragments == 0 && s.modelCrc == 0;
	if (s.modelSize == 0 || s.modelSize > kMaxModelSize)
		return false;
	const uint32_t piece = modelFragmentSize(s.fragmentSize);
	return (uint32_t{ s.modelSize } + piece - 1) / piece == s.modelFragments;
}

void encodeSession(ByteWriter &w, const SessionParams &s)
{
	w.u16(s.width);
	w.u16(s.height);
	w.u32(s.frameRateNum);
	w.u32(s.frameRateDen);
	w.u8(s.scheme);
	w.u8(s.pointCount);
	w.u16(s.quantStep);
	w.u8(s.lookahead);
	w.u8(static_cast<uint8_t>(s.thresholdMode));
	w.u8(static_cast<uint8_t>(s.textureCodec));
	w.u8(0); /* reserved */
	w.u32(s.threshold);
	w.u32(s.textureSize);
	w.u16(s.fragmentSize);
	w.u16(s.fragmentCount);
	w.u32(s.textureCrc);
	w.u32(s.baseFrame);
}

void encodeSessionV2Extra(ByteWriter &w, const SessionParams &s)
{
	w.u16(s.maxDelayMs);
	w.u16(s.residualBound);
	w.u8(s.modelId);
	w.u16(s.modelSize);
	w.u16(s.modelFragments);
	w.u32(s.modelCrc);
	w.u16(s.cropX);
	w.u16(s.cropY);
	w.u16(s.cropWidth);
	w.u16(s.cropHeight);
	w.u8(s.textureLayers);
	w.u8(s.coarseCodec);
	for (uint8_t i = 0; i + 1 < s.textureLayers && i + 1 < kMaxTextureLayers; ++i) {
		w.u32(s.layerEnd[i]);
		w.u32(s.layerCrc[i]);
	}
}

Result<Message, DecodeError> decodeSession(ByteReader &r, const DecodeLimits &limits, uint8_t version)
{
	SessionParams s;
	uint8_t mode, codec, reserved;
	if (!r.u16(s.width) || !r.u16(s.height) || !r.u32(s.frameRateNum) || !r.u32(s.frameRateDen) ||
	    !r.u8(s.scheme) || !r.u8(s.pointCount) || !r.u16(s.quantStep) || !r.u8(s.lookahead) ||
	    !r.u8(mode) || !r.u8(codec) || !r.u8(reserved) || !r.u32(s.threshold) ||
	    !r.u32(s.textureSize) || !r.u16(s.fragmentSize) || !r.u16(s.fragmentCount) ||
	    !r.u32(s.textureCrc) || !r.u32(s.baseFrame))
		return unexpected(DecodeError::Truncated);
	if (version == kVersion2 &&
	    (!r.u16(s.maxDelayMs) || !r.u16(s.residualBound) || !r.u8(s.modelId) || !r.u16(s.modelSize) ||
	     !r.u16(s.modelFragments) || !r.u32(s.modelCrc)))
		return unexpected(DecodeError::Truncated);
	if (version == kVersion2) {
		if (!r.u16(s.cropX) || !r.u16(s.cropY) || !r.u16(s.cropWidth) || !r.u16(s.cropHeight) ||
		    !r.u8(s.textureLayers) || !r.u8(s.coarseCodec))
			return unexpected(DecodeError::Truncated);
		/* The count says how many marks follow: checked before they are read. */
		if (s.textureLayers == 0 || s.textureLayers > kMaxTextureLayers)
			return unexpected(DecodeError::BadValue);
		for (uint8_t i = 0; i + 1 < s.textureLayers; ++i)
			if (!r.u32(s.layerEnd[i]) || !r.u32(s.layerCrc[i]))
				return unexpected(DecodeError::Truncated);
	}
	s.thresholdMode = static_cast<ThresholdMode>(mode);
	s.textureCodec = static_cast<TextureCodec>(codec);
	if (reserved != 0 || !sessionValid(s) || !sessionV2Valid(s, version))
		return unexpected(DecodeError::BadValue);
	if (s.textureSize > limits.maxTextureSize)
		return unexpected(DecodeError::TooLarge);
	return Message{ s };
}

/* ---- BASE_TEXTURE ----------------------------------------------------- */

bool fragmentValid(const TextureFragment &f)
{
	return f.count > 0 && f.index < f.count && !f.data.empty() &&
	       f.data.size() <= kMaxFragmentPayload;
}

void encodeFragment(ByteWriter &w, const TextureFragment &f)
{
	w.u16(f.index);
	w.u16(f.count);
	w.u16(static_cast<uint16_t>(f.data.size()));
	w.bytes(f.data);
}

Result<Message, DecodeError> decodeFragment(ByteReader &r)
{
	TextureFragment f;
	uint16_t length;
	if (!r.u16(f.index) || !r.u16(f.count) || !r.u16(length))
		return unexpected(DecodeError::Truncated);
	/* The declared length is checked against what remains before any copy. */
	if (length > kMaxFragmentPayload)
		return unexpected(DecodeError::TooLarge);
	std::span<const uint8_t> data;
	if (!r.bytes(length, data))
		return unexpected(DecodeError::Truncated);
	f.data.assign(data.begin(), data.end());
	if (!fragmentValid(f))
		return unexpected(DecodeError::BadValue);
	return Message{ std::move(f) };
}

/* ---- SHAPE_MODEL (v2) ------------------------------------------------- */

/*
 * BASE_TEXTURE's fields after a model id, one byte shorter in data so a
 * full fragment still fits 1200 bytes. The count is bounded by the largest
 * object (a fragment holds at least a byte); the session checks it against
 * its SESSION's modelFragments.
 */
bool modelFragmentValid(const ShapeModelFragment &f)
{
	return f.modelId != 0 && f.count > 0 && f.count <= kMaxModelSize && f.index < f.count && !f.data.empty() &&
	       f.data.size() <= kMaxModelFragmentPayload;
}

void encodeModelFragment(ByteWriter &w, const ShapeModelFragment &f)
{
	w.u8(f.modelId);
	w.u16(f.index);
	w.u16(f.count);
	w.u16(static_cast<uint16_t>(f.data.size()));
	w.bytes(f.data);
}

Result<Message, DecodeError> decodeModelFragment(ByteReader &r)
{
	ShapeModelFragment f;
	uint16_t length;
	if (!r.u8(f.modelId) || !r.u16(f.index) || !r.u16(f.count) || !r.u16(length))
		return unexpected(DecodeError::Truncated);
	if (length > kMaxModelFragmentPayload)
		return unexpected(DecodeError::TooLarge);
	std::span<const uint8_t> data;
	if (!r.bytes(length, data))
		return unexpected(DecodeError::Truncated);
	f.data.assign(data.begin(), data.end());
	if (!modelFragmentValid(f))
		return unexpected(DecodeError::BadValue);
	return Message{ std::move(f) };
}

/* ---- KEYFRAME --------------------------------------------------------- */

/* The Rice parameter with the fewest bits for these values; ties go to the smaller k. */
unsigned chooseRiceParam(const std::vector<uint32_t> &u)
{
	unsigned best = 0;
	uint64_t bestBits = UINT64_MAX;
	for (unsigned k = 0; k <= kMaxRiceParam; k++) {
		uint64_t total = 0;
		for (uint32_t v : u)
			total += riceLength(v, k);
		if (total < bestBits) {
			bestBits = total;
			best = k;
		}
	}
	return best;
}

/*
 * A MODEL record's fields that the record coder does not check itself: the
 * tag names a model we hold, nothing of a POINTS record is set, and the
 * residual's points exist (the coder checks their order and the value ranges).
 */
bool modelRecordValid(const CodedKeyframe &c, std::size_t pointCount, const ModelDirectory *models)
{
	if (c.modelTag >= kModelTags || !models || !models->find(c.modelTag))
		return false;
	if (!c.values.empty() || c.tx != 0 || c.ty != 0)
		return false;
	if (c.coding == KeyframeCoding::ModelPredictive ? c.reference >= c.frame : c.reference != 0)
		return false;
	if (c.model.coefficients.size() != models->find(c.modelTag)->coefficients.size() ||
	    c.model.residual.size() > pointCount)
		return false;
	return std::all_of(c.model.residual.begin(), c.model.residual.end(),
			   [&](const ResidualPoint &p) { return p.index < pointCount; });
}

bool keyframeValid(const KeyframeMessage &m, uint8_t version, const ModelDirectory *models)
{
	const std::size_t n = 2 * static_cast<std::size_t>(m.pointCount);
	if (m.pointCount == 0 || m.records.empty() || m.records.size() > kMaxRecords)
		return false;
	for (std::size_t j = 0; j < m.records.size(); j++) {
		const CodedKeyframe &c = m.records[j];
		if (j > 0 && c.frame >= m.records[j - 1].frame)
			return false;
		if (isModelCoding(c.coding)) {
			if (version != kVersion2 || !modelRecordValid(c, m.pointCount, models))
				return false;
			continue;
		}
		/* A POINTS record carries nothing of a MODEL one, so that decoding gives back what was encoded. */
		if (c.values.size() != n || c.modelTag != 0 || c.model != ModelRecordValues{})
			return false;
		if (c.prediction != PointPrediction::Chain &&
		    (c.coding != KeyframeCoding::Predictive || c.prediction != PointPrediction::Tree || version != kVersion2 ||
		     m.pointCount != kSchemeDlib68Iris2Points))
			return false;
		if (c.coding == KeyframeCoding::Intra) {
			if (!std::all_of(c.values.begin(), c.values.end(), [](int32_t v) { return inCoordRange(v); }))
				return false;
		} else if (c.coding == KeyframeCoding::Predictive) {
			if (c.reference >= c.frame)
				return false;
			if (std::abs(int64_t{ c.tx }) > kMaxTranslation || std::abs(int64_t{ c.ty }) > kMaxTranslation)
				return false;
			if (!std::all_of(c.values.begin(), c.values.end(),
					 [](int32_t v) { return v >= kMinChainedResidual && v <= kMaxChainedResidual; }))
				return false;
		} else {
			return false;
		}
	}
	return true;
}

/*
 * One datagram's MODEL record contexts, by tag: each started from its
 * model's priors at the first record of that tag in the datagram and
 * adapting over the later ones, so every datagram decodes alone.
 */
class ModelContexts
{
public:
	explicit ModelContexts(const ModelDirectory *models) : models_(models) {}

	/* nullptr when the directory holds no model at this tag. */
	ModelRecordContexts *find(uint8_t tag)
	{
		if (!models_ || tag >= kModelTags)
			return nullptr;
		const ModelRecordPriors *priors = models_->find(tag);
		if (!priors)
			return nullptr;
		if (!contexts_[tag])
			contexts_[tag].emplace(*priors);
		return &*contexts_[tag];
	}

private:
	const ModelDirectory *models_;
	std::array<std::optional<ModelRecordContexts>, kModelTags> contexts_;
};

/* What encodeRecords needs for MODEL records (v2 only): the stream's coder and the contexts. */
struct ModelRecordSink {
	RangeEncoder &enc;
	ModelContexts contexts;
};

/*
 * The records, in v1's codes, over a BitWriter (v1) or the range coder's
 * direct bits (v2). v2 puts a kind bit before each record: 0 = POINTS (the
 * v1 record), 1 = MODEL: the tag and the predicted bit as direct bits, a
 * predicted record's reference as a PREDICTIVE one's, then the record coder's
 * adaptive bits in the same stream. False if a MODEL record does not code
 * (a value out of the integer code's range).
 */
template<typename Writer>
bool encodeRecords(Writer &bw, const KeyframeMessage &m, ModelRecordSink *models)
{
	const bool v2 = models != nullptr;
	bw.bits(static_cast<uint32_t>(m.records.size() - 1), kRecordCountBits);
	std::vector<uint32_t> u;
	u.reserve(2 * m.pointCount);
	for (std::size_t j = 0; j < m.records.size(); j++) {
		const CodedKeyframe &c = m.records[j];
		if (j > 0)
			bw.expGolomb(m.records[j - 1].frame - c.frame - 1);
		if (v2 && isModelCoding(c.coding)) {
			bw.bit(true);
			bw.bits(c.modelTag, kModelTagBits);
			const bool predicted = c.coding == KeyframeCoding::ModelPredictive;
			bw.bit(predicted);
			if (predicted)
				bw.expGolomb(c.frame - c.reference - 1);
			ModelRecordContexts *contexts = models->contexts.find(c.modelTag);
			if (!contexts || !encodeModelRecord(models->enc, *contexts, c.model))
				return false;
			continue;
		}
		if (v2)
			bw.bit(false);
		bw.bit(c.coding == KeyframeCoding::Predictive);
		u.clear();
		if (c.coding == KeyframeCoding::Predictive) {
			bw.expGolomb(c.frame - c.reference - 1);
			for (int32_t v : c.values)
				u.push_back(zigzag(v));
			const unsigned k = chooseRiceParam(u);
			bw.bits(k, kRiceParamBits);
			bw.signedExpGolomb(c.tx);
			bw.signedExpGolomb(c.ty);
			for (uint32_t v : u)
				bw.rice(v, k);
		} else {
			/* Anchor point absolutely, then each point as a step from the one before. */
			for (std::size_t i = 2; i < c.values.size(); i++)
				u.push_back(zigzag(c.values[i] - c.values[i - 2]));
			const unsigned k = chooseRiceParam(u);
			bw.bits(k, kRiceParamBits);
			bw.bits(static_cast<uint32_t>(c.values[0]), kAnchorBits);
			bw.bits(static_cast<uint32_t>(c.values[1]), kAnchorBits);
			for (uint32_t v : u)
				bw.rice(v, k);
		}
	}
	return true;
}

bool encodeKeyframe(std::vector<uint8_t> &out, const KeyframeMessage &m, uint8_t version,
		    const ModelDirectory *models)
{
	ByteWriter w(out);
	if (version == kVersion2) {
		w.u32(m.records.front().frame);
		RangeEncoder enc;
		RangeBitWriter bw(enc);
		ModelRecordSink sink{ enc, ModelContexts(models) };
		if (!encodeRecords(bw, m, &sink))
			return false;
		const std::vector<uint8_t> coded = enc.finish();
		out.insert(out.end(), coded.begin(), coded.end());
		return true;
	}
	w.u8(m.pointCount);
	w.u32(m.records.front().frame);
	BitWriter bw(out);
	const bool ok = encodeRecords(bw, m, nullptr);
	bw.finish();
	return ok;
}

int32_t signExtendAnchor(uint32_t v)
{
	const uint32_t sign = uint32_t{ 1 } << (kAnchorBits - 1);
	return static_cast<int32_t>((v ^ sign) - sign);
}

/* What decodeRecords needs for MODEL records (v2 only). */
struct ModelRecordSource {
	RangeDecoder &dec;
	ModelContexts contexts;
};

/* Reads `ue(refGap)` and sets the reference refGap + 1 frames before frame; BadValue below frame 0. */
template<typename Reader>
std::optional<DecodeError> decodeReference(Reader &br, uint32_t frame, uint32_t &reference)
{
	uint32_t refGap;
	if (!br.expGolomb(refGap))
		return br.error();
	if (uint64_t{ refGap } + 1 > frame)
		return DecodeError::BadValue;
	reference = frame - refGap - 1;
	return std::nullopt;
}

/*
 * A MODEL record after its kind bit. Its length depends on its model's mode
 * count, so a tag the directory does not hold ends the datagram
 * (UnknownModel): nothing after it can be found.
 */
template<typename Reader>
std::optional<DecodeError> decodeModelRecordFields(Reader &br, ModelRecordSource &models, CodedKeyframe &c,
						   std::size_t pointCount)
{
	uint32_t tag;
	if (!br.bits(kModelTagBits, tag))
		return br.error();
	c.modelTag = static_cast<uint8_t>(tag);
	ModelRecordContexts *contexts = models.contexts.find(c.modelTag);
	if (!contexts)
		return DecodeError::UnknownModel;
	bool predicted;
	if (!br.bit(predicted))
		return br.error();
	c.coding = predicted ? KeyframeCoding::ModelPredictive : KeyframeCoding::ModelIntra;
	if (predicted)
		if (auto e = decodeReference(br, c.frame, c.reference))
			return e;
	auto values = decodeModelRecord(models.dec, *contexts, pointCount);
	if (!values)
		return values.error();
	c.model = std::move(*values);
	return std::nullopt;
}

template<typename Reader>
std::optional<DecodeError> decodeRecords(Reader &br, KeyframeMessage &m, uint32_t newest,
					 const DecodeLimits &limits, ModelRecordSource *models)
{
	const bool v2 = models != nullptr;
	uint32_t count;
	if (!br.bits(kRecordCountBits, count))
		return br.error();
	if (count + 1 > limits.maxRecords)
		return DecodeError::TooLarge;
	m.records.resize(count + 1);

	const std::size_t n = 2 * static_cast<std::size_t>(m.pointCount);
	uint32_t frame = newest;
	for (std::size_t j = 0; j < m.records.size(); j++) {
		CodedKeyframe &c = m.records[j];
		if (j > 0) {
			uint32_t gap;
			if (!br.expGolomb(gap))
				return br.error();
			if (uint64_t{ gap } + 1 > frame)
				return DecodeError::BadValue;
			frame -= gap + 1;
		}
		c.frame = frame;
		bool modelRecord = false, predictive;
		if (v2 && !br.bit(modelRecord))
			return br.error();
		if (modelRecord) {
			if (auto e = decodeModelRecordFields(br, *models, c, m.pointCount))
				return e;
			continue;
		}
		if (!br.bit(predictive))
			return br.error();
		c.values.resize(n);
		uint32_t k;
		if (predictive) {
			c.coding = KeyframeCoding::Predictive;
			if (auto e = decodeReference(br, frame, c.reference))
				return e;
			if (!br.bits(kRiceParamBits, k) || !br.signedExpGolomb(c.tx) || !br.signedExpGolomb(c.ty))
				return br.error();
			if (std::abs(int64_t{ c.tx }) > kMaxTranslation || std::abs(int64_t{ c.ty }) > kMaxTranslation)
				return DecodeError::BadValue;
			for (std::size_t i = 0; i < n; i++) {
				uint32_t u;
				if (!br.rice(k, u))
					return br.error();
				/* u < 2^31 by construction, so the residual is within +-2^30. */
				c.values[i] = unzigzag(u);
			}
		} else {
			c.coding = KeyframeCoding::Intra;
			uint32_t x0, y0;
			if (!br.bits(kRiceParamBits, k) || !br.bits(kAnchorBits, x0) || !br.bits(kAnchorBits, y0))
				return br.error();
			c.values[0] = signExtendAnchor(x0);
			c.values[1] = signExtendAnchor(y0);
			for (std::size_t i = 2; i < n; i++) {
				uint32_t u;
				if (!br.rice(k, u))
					return br.error();
				const int64_t v = int64_t{ c.values[i - 2] } + unzigzag(u);
				if (!inCoordRange(v))
					return DecodeError::BadValue;
				c.values[i] = static_cast<int32_t>(v);
			}
		}
	}
	return std::nullopt;
}

Result<Message, DecodeError> decodeKeyframe(ByteReader &r, const DecodeLimits &limits, uint8_t version,
					    const ModelDirectory *models)
{
	KeyframeMessage m;
	uint32_t newest;
	if (version == kVersion2) {
		/* The point count is the SESSION scheme's. */
		m.pointCount = kSchemeDlib68Iris2Points;
		if (!r.u32(newest))
			return unexpected(DecodeError::Truncated);
		if (m.pointCount > limits.maxPoints)
			return unexpected(DecodeError::TooLarge);
		RangeDecoder dec(r.rest());
		RangeBitReader br(dec);
		ModelRecordSource source{ dec, ModelContexts(models) };
		if (auto e = decodeRecords(br, m, newest, limits, &source))
			return unexpected(*e);
		/* The body must be exactly the encoder's bytes for these records. */
		if (auto e = dec.checkEnd())
			return unexpected(*e);
		std::span<const uint8_t> consumed;
		(void)r.bytes(r.remaining(), consumed);
		return Message{ std::move(m) };
	}
	if (!r.u8(m.pointCount) || !r.u32(newest))
		return unexpected(DecodeError::Truncated);
	if (m.pointCount == 0)
		return unexpected(DecodeError::BadValue);
	if (m.pointCount > limits.maxPoints)
		return unexpected(DecodeError::TooLarge);

	BitReader br(r.rest());
	if (auto e = decodeRecords(br, m, newest, limits, nullptr))
		return unexpected(*e);

	/* Only the zero padding of the last byte may follow. */
	const std::size_t left = br.remainingBits();
	if (left >= 8)
		return unexpected(DecodeError::LengthMismatch);
	uint32_t pad = 0;
	if (!br.bits(static_cast<unsigned>(left), pad))
		return unexpected(br.error());
	if (pad != 0)
		return unexpected(DecodeError::BadValue);
	std::span<const uint8_t> consumed;
	(void)r.bytes(r.remaining(), consumed);
	return Message{ std::move(m) };
}

/* ---- BYE -------------------------------------------------------------- */

void encodeBye(ByteWriter &w, const Bye &b)
{
	w.u32(b.lastFrame);
	w.u8(static_cast<uint8_t>(b.reason));
}

Result<Message, DecodeError> decodeBye(ByteReader &r)
{
	Bye b;
	uint8_t reason;
	if (!r.u32(b.lastFrame) || !r.u8(reason))
		return unexpected(DecodeError::Truncated);
	if (reason > kMaxByeReason)
		return unexpected(DecodeError::BadValue);
	b.reason = static_cast<ByeReason>(reason);
	return Message{ b };
}

/* ---- NACK ------------------------------------------------------------- */

/*
 * v1 knows texture NACKs only (and carries no object byte). Fragment ranges
 * stay within the object's count; sequence ranges are offsets from a base
 * whose low bits any value may be, so they only stay within 2^16.
 */
bool nackValid(const Nack &n, uint8_t version)
{
	if (n.object > (version == kVersion2 ? kMaxNackObject : kNackTexture))
		return false;
	const bool sequence = n.object == kNackSequence;
	if ((!sequence && n.fragmentCount == 0) || n.ranges.empty() || n.ranges.size() > kMaxNackRanges)
		return false;
	const uint32_t end = sequence ? 0x10000 : n.fragmentCount;
	/* At least one index between ranges: adjacent ones must be merged. */
	uint32_t next = 0;
	for (const NackRange &r : n.ranges) {
		if (r.length == 0 || r.first < next || uint32_t{ r.first } + r.length > end)
			return false;
		next = uint32_t{ r.first } + r.length + 1;
	}
	return true;
}

void encodeNack(ByteWriter &w, const Nack &n, uint8_t version)
{
	if (version == kVersion2)
		w.u8(n.object);
	w.u16(n.fragmentCount);
	w.u8(static_cast<uint8_t>(n.ranges.size()));
	for (const NackRange &r : n.ranges) {
		w.u16(r.first);
		w.u16(r.length);
	}
}

Result<Message, DecodeError> decodeNack(ByteReader &r, uint8_t version)
{
	Nack n;
	uint8_t count;
	if (version == kVersion2) {
		if (!r.u8(n.object))
			return unexpected(DecodeError::Truncated);
		if (n.object > kMaxNackObject)
			return unexpected(DecodeError::BadValue);
	}
	if (!r.u16(n.fragmentCount) || !r.u8(count))
		return unexpected(DecodeError::Truncated);
	if (count == 0)
		return unexpected(DecodeError::BadValue);
	if (count > kMaxNackRanges)
		return unexpected(DecodeError::TooLarge);
	if (r.remaining() < count * kNackRangeSize)
		return unexpected(DecodeError::Truncated);
	n.ranges.resize(count);
	for (NackRange &range : n.ranges)
		(void)(r.u16(range.first) && r.u16(range.length));
	if (!nackValid(n, version))
		return unexpected(DecodeError::BadValue);
	return Message{ std::move(n) };
}

/* ---- HEARTBEAT -------------------------------------------------------- */

/* kStateHasModel and kStateSequenceRepair are v2's: a v1 receiver holds no model and cannot NACK sequences. */
bool heartbeatValid(const Heartbeat &h, uint8_t version)
{
	const uint8_t known = version == kVersion2 ? kStateKnownV2 : kStateKnown;
	if (h.role == PeerRole::Sender)
		return h.state == 0 && h.fragmentsHeld == 0 && h.echoSequence == 0 && h.lost == 0 &&
		       (h.clockTime != 0 || h.clockFrame == 0);
	return h.role == PeerRole::Receiver && (h.state & ~known) == 0 && h.clockFrame == 0 && h.clockTime == 0;
}

void encodeHeartbeat(ByteWriter &w, const Heartbeat &h)
{
	w.u8(static_cast<uint8_t>(h.role));
	w.u8(h.state);
	w.u16(h.fragmentsHeld);
	w.u32(h.lastFrame);
	w.u32(h.echoSequence);
	w.u32(h.datagrams);
	w.u32(h.lost);
	w.u32(h.clockFrame);
	w.u64(h.clockTime);
	w.u64(h.challenge);
	w.u64(h.response);
}

Result<Message, DecodeError> decodeHeartbeat(ByteReader &r, uint8_t version)
{
	Heartbeat h;
	uint8_t role;
	if (!r.u8(role) || !r.u8(h.state) || !r.u16(h.fragmentsHeld) || !r.u32(h.lastFrame) ||
	    !r.u32(h.echoSequence) || !r.u32(h.datagrams) || !r.u32(h.lost) || !r.u32(h.clockFrame) ||
	    !r.u64(h.clockTime) || !r.u64(h.challenge) || !r.u64(h.response))
		return unexpected(DecodeError::Truncated);
	h.role = static_cast<PeerRole>(role);
	if (!heartbeatValid(h, version))
		return unexpected(DecodeError::BadValue);
	return Message{ h };
}

/* ---- REQUEST ---------------------------------------------------------- */

/* kRequestModel is v2's, as the model is. */
bool requestValid(const Request &q, uint8_t version)
{
	return q.what != 0 && (q.what & ~(version == kVersion2 ? kRequestKnownV2 : kRequestKnown)) == 0;
}

void encodeRequest(ByteWriter &w, const Request &q)
{
	w.u8(q.what);
	w.u8(0); /* reserved */
}

Result<Message, DecodeError> decodeRequest(ByteReader &r, uint8_t version)
{
	Request q;
	uint8_t reserved;
	if (!r.u8(q.what) || !r.u8(reserved))
		return unexpected(DecodeError::Truncated);
	if (reserved != 0 || !requestValid(q, version))
		return unexpected(DecodeError::BadValue);
	return Message{ q };
}

/* ---- header and trailer ----------------------------------------------- */

bool messageValid(const Message &message, uint8_t version, const ModelDirectory *models)
{
	switch (message.index()) {
	case 0: return sessionValid(std::get<SessionParams>(message));
	case 1: return fragmentValid(std::get<TextureFragment>(message));
	case 2: return keyframeValid(std::get<KeyframeMessage>(message), version, models);
	case 3: return static_cast<uint8_t>(std::get<Bye>(message).reason) <= kMaxByeReason;
	case 4: return nackValid(std::get<Nack>(message), version);
	case 5: return heartbeatValid(std::get<Heartbeat>(message), version);
	case 6: return requestValid(std::get<Request>(message), version);
	default:
		return version == kVersion2 && modelFragmentValid(std::get<ShapeModelFragment>(message));
	}
}

} /* namespace */

MessageType messageType(const Message &message)
{
	return static_cast<MessageType>(message.index() + 1);
}

bool shortFormAllowed(MessageType type)
{
	/*
	 * SESSION names the whole session id (what a tag is resolved against);
	 * BYE ends a session and a HEARTBEAT proves a path: neither may be had
	 * for a 16-bit tag and sequence (docs/protocol.md 11.1).
	 */
	return type != MessageType::Session && type != MessageType::Bye && type != MessageType::Heartbeat;
}

uint32_t extend16(uint16_t low, uint32_t expected)
{
	/* The candidate within 2^15 of expected either way; distances are mod 2^32. */
	const uint32_t candidate = (expected & ~kShortFieldMask) | low;
	const int32_t delta = static_cast<int32_t>(candidate - expected);
	if (delta > 0x7fff)
		return candidate - 0x10000;
	if (delta < -0x8000)
		return candidate + 0x10000;
	return candidate;
}

std::size_t datagramOverhead(const DatagramHeader &header)
{
	if (header.version != kVersion2)
		return kOverhead;
	return ((header.flags & kFlagLong) ? kHeaderSize : kShortHeaderSize) +
	       ((header.flags & kFlagCrc) ? kTrailerSize : 0);
}

Result<std::vector<uint8_t>, EncodeError> encodeDatagram(const DatagramHeader &header,
							  const Message &message,
							  const ModelDirectory *models)
{
	const bool v2 = header.version == kVersion2;
	if (header.version != kVersion && !v2)
		return unexpected(EncodeError::BadValue);
	if ((header.flags & ~(v2 ? kFlagsKnownV2 : kFlagsKnown)) != 0 || (header.flags & kFlagTree) != 0 ||
	    !messageValid(message, header.version, models))
		return unexpected(EncodeError::BadValue);
	/* One prediction per datagram: the flag speaks for all its PREDICTIVE records. */
	std::optional<PointPrediction> prediction;
	if (const auto *k = std::get_if<KeyframeMessage>(&message))
		for (const CodedKeyframe &c : k->records) {
			if (c.coding != KeyframeCoding::Predictive)
				continue;
			if (prediction && *prediction != c.prediction)
				return unexpected(EncodeError::BadValue);
			prediction = c.prediction;
		}
	const uint8_t flags = header.flags | (prediction == PointPrediction::Tree ? kFlagTree : 0);
	const bool isSession = message.index() == 0;
	if (isSession && !sessionV2Valid(std::get<SessionParams>(message), header.version))
		return unexpected(EncodeError::BadValue);
	const bool longForm = !v2 || (header.flags & kFlagLong) != 0;
	if (!longForm && !shortFormAllowed(messageType(message)))
		return unexpected(EncodeError::BadValue);
	if (v2 && message.index() == 2 && std::get<KeyframeMessage>(message).pointCount != kSchemeDlib68Iris2Points)
		return unexpected(EncodeError::BadValue);

	std::vector<uint8_t> out;
	out.reserve(128);
	ByteWriter w(out);
	w.u8(kMagic);
	w.u8(static_cast<uint8_t>((header.version << 4) | static_cast<uint8_t>(messageType(message))));
	w.u8(flags);
	if (longForm) {
		w.u32(header.session);
		w.u32(header.sequence);
	} else {
		w.u16(static_cast<uint16_t>(header.session & kShortFieldMask));
		w.u16(static_cast<uint16_t>(header.sequence & kShortFieldMask));
	}

	switch (message.index()) {
	case 0:
		encodeSession(w, std::get<SessionParams>(message));
		if (v2)
			encodeSessionV2Extra(w, std::get<SessionParams>(message));
		break;
	case 1: encodeFragment(w, std::get<TextureFragment>(message)); break;
	case 2:
		if (!encodeKeyframe(out, std::get<KeyframeMessage>(message), header.version, models))
			return unexpected(EncodeError::BadValue);
		break;
	case 3: encodeBye(w, std::get<Bye>(message)); break;
	case 4: encodeNack(w, std::get<Nack>(message), header.version); break;
	case 5: encodeHeartbeat(w, std::get<Heartbeat>(message)); break;
	case 6: encodeRequest(w, std::get<Request>(message)); break;
	case 7: encodeModelFragment(w, std::get<ShapeModelFragment>(message)); break;
	default: return unexpected(EncodeError::BadValue);
	}

	const bool crc = !v2 || (header.flags & kFlagCrc) != 0;
	if (out.size() + (crc ? kTrailerSize : 0) > kMaxDatagramSize)
		return unexpected(EncodeError::TooLarge);
	if (crc)
		w.u32(crc32c(out));
	return out;
}

Result<Datagram, DecodeError> decodeDatagram(std::span<const uint8_t> bytes, const DecodeLimits &limits,
					     const ModelDirectory *models)
{
	if (bytes.size() > limits.maxDatagramSize)
		return unexpected(DecodeError::TooLarge);

	/* Identity before integrity: a later version may change what follows. */
	ByteReader r(bytes);
	uint8_t magic, versionType, flags;
	if (!r.u8(magic))
		return unexpected(DecodeError::Truncated);
	if (magic != kMagic)
		return unexpected(DecodeError::BadMagic);
	if (!r.u8(versionType))
		return unexpected(DecodeError::Truncated);
	const uint8_t version = versionType >> 4;
	if (version != kVersion && version != kVersion2)
		return unexpected(DecodeError::BadVersion);
	const bool v2 = version == kVersion2;
	const uint8_t type = versionType & 0x0f;
	if (type < static_cast<uint8_t>(MessageType::Session) || type > (v2 ? kMaxMessageType : kMaxMessageTypeV1))
		return unexpected(DecodeError::UnknownType);
	if (!r.u8(flags))
		return unexpected(DecodeError::Truncated);
	if ((flags & ~(v2 ? kFlagsKnownV2 : kFlagsKnown)) != 0)
		return unexpected(DecodeError::BadFlags);
	if ((flags & kFlagTree) != 0 && type != static_cast<uint8_t>(MessageType::Keyframe))
		return unexpected(DecodeError::BadFlags);
	const bool longForm = !v2 || (flags & kFlagLong) != 0;
	const bool hasCrc = !v2 || (flags & kFlagCrc) != 0;
	const std::size_t headerSize = longForm ? kHeaderSize : kShortHeaderSize;
	const std::size_t trailerSize = hasCrc ? kTrailerSize : 0;
	if (bytes.size() < headerSize + trailerSize)
		return unexpected(DecodeError::Truncated);

	const std::size_t bodyEnd = bytes.size() - trailerSize;
	if (hasCrc) {
		ByteReader trailer(bytes.subspan(bodyEnd));
		uint32_t crc = 0;
		(void)trailer.u32(crc);
		if (crc != crc32c(bytes.first(bodyEnd)))
			return unexpected(DecodeError::BadChecksum);
	}

	Datagram d{ {}, Bye{} };
	/* The tree bit describes the records, and goes into them. */
	d.header.flags = flags & static_cast<uint8_t>(~kFlagTree);
	d.header.version = version;
	ByteReader body(bytes.first(bodyEnd));
	std::span<const uint8_t> skipped;
	(void)body.bytes(3, skipped);
	if (longForm) {
		if (!body.u32(d.header.session) || !body.u32(d.header.sequence))
			return unexpected(DecodeError::Truncated);
	} else {
		uint16_t tag, sequence;
		if (!body.u16(tag) || !body.u16(sequence))
			return unexpected(DecodeError::Truncated);
		d.header.session = tag;
		d.header.sequence = sequence;
	}

	if (!longForm && !shortFormAllowed(static_cast<MessageType>(type)))
		return unexpected(DecodeError::BadValue);
	Result<Message, DecodeError> m = unexpected(DecodeError::UnknownType);
	switch (static_cast<MessageType>(type)) {
	case MessageType::Session: m = decodeSession(body, limits, version); break;
	case MessageType::BaseTexture: m = decodeFragment(body); break;
	case MessageType::Keyframe: m = decodeKeyframe(body, limits, version, models); break;
	case MessageType::Bye: m = decodeBye(body); break;
	case MessageType::Nack: m = decodeNack(body, version); break;
	case MessageType::Heartbeat: m = decodeHeartbeat(body, version); break;
	case MessageType::Request: m = decodeRequest(body, version); break;
	case MessageType::ShapeModel: m = decodeModelFragment(body); break;
	}
	if (!m)
		return unexpected(m.error());
	if (body.remaining() != 0)
		return unexpected(DecodeError::LengthMismatch);
	if ((flags & kFlagTree) != 0) {
		bool predictive = false;
		for (CodedKeyframe &c : std::get<KeyframeMessage>(*m).records)
			if (c.coding == KeyframeCoding::Predictive) {
				c.prediction = PointPrediction::Tree;
				predictive = true;
			}
		/* The flag on a datagram without a PREDICTIVE record has no meaning: one spelling per datagram. */
		if (!predictive)
			return unexpected(DecodeError::BadFlags);
	}
	d.message = std::move(*m);
	return d;
}

} /* namespace facewire::protocol */
