/* SPDX-License-Identifier: MIT */
/* Host-side plain structs of the messages, one per type code. */
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <variant>
#include <vector>

#include "facewire/protocol/model_record_coding.h"
#include "facewire/protocol/wire_format.h"

namespace facewire::protocol {

/* SESSION: everything a receiver needs before the first texture fragment or keyframe. */
struct SessionParams {
	uint16_t width = 0;
	uint16_t height = 0;
	uint32_t frameRateNum = 0;
	uint32_t frameRateDen = 1;
	uint8_t scheme = kSchemeDlib68Iris2;
	uint8_t pointCount = kSchemeDlib68Iris2Points;
	/* Coordinate step in 1/1024 px: 512 = half a pixel. */
	uint16_t quantStep = 512;
	/* Keyframe selector: lookahead N and threshold (1/65536 of a pixel or of the IOD). */
	uint8_t lookahead = 5;
	ThresholdMode thresholdMode = ThresholdMode::Pixels;
	uint32_t threshold = 4 * kThresholdUnitsPerUnit;
	/* The base texture, sent as BASE_TEXTURE fragments. */
	TextureCodec textureCodec = TextureCodec::Jpeg;
	uint32_t textureSize = 0;
	uint16_t fragmentSize = kMaxFragmentPayload;
	uint16_t fragmentCount = 0;
	uint32_t textureCrc = 0;
	uint32_t baseFrame = 0;
	/*
	 * Version 2 only (a v1 SESSION cannot carry them, so they must stay 0
	 * there): the sender's --max-delay-ms, which the receiver adds to its
	 * playout delay; the residual bound of MODEL records in 1/1024 px; the
	 * shape model the session's MODEL records use (0 = none, and then the
	 * size, fragment count and CRC are 0 too).
	 */
	uint16_t maxDelayMs = 0;
	uint16_t residualBound = 0;
	uint8_t modelId = 0;
	uint16_t modelSize = 0;
	uint16_t modelFragments = 0;
	uint32_t modelCrc = 0;
	/*
	 * Version 2 only: the rectangle of the frame the texture covers (all 0 =
	 * the whole frame; the receiver fills the rest from the crop's border),
	 * and its layers: each a whole image file, coarse first, so that a thin
	 * link shows a picture long before the texture is in. layerEnd and
	 * layerCrc describe the first textureLayers - 1 layers; the last ends at
	 * textureSize under textureCrc. Unused entries are 0.
	 */
	uint16_t cropX = 0;
	uint16_t cropY = 0;
	uint16_t cropWidth = 0;
	uint16_t cropHeight = 0;
	uint8_t textureLayers = 1;
	/*
	 * The format of the layers before the last: 0 = textureCodec, else a
	 * TextureCodec value (a coarse layer of a few hundred bytes is better as
	 * WebP, whose container is 20 bytes where AVIF's is 286). 0 with one layer.
	 */
	uint8_t coarseCodec = 0;
	std::array<uint32_t, kMaxTextureLayers - 1> layerEnd{};
	std::array<uint32_t, kMaxTextureLayers - 1> layerCrc{};

	bool cropped() const { return cropWidth != 0; }
	/* Bytes [layerBegin(i), layerEnd(i)) of the texture are layer i. */
	uint32_t layerBegin(uint8_t i) const { return i == 0 ? 0 : layerEnd[i - 1]; }
	uint32_t layerEndAt(uint8_t i) const { return i + 1 >= textureLayers ? textureSize : layerEnd[i]; }
	TextureCodec layerCodec(uint8_t i) const
	{
		return i + 1 >= textureLayers || coarseCodec == 0 ? textureCodec : static_cast<TextureCodec>(coarseCodec);
	}

	bool operator==(const SessionParams &) const = default;
};

/* BASE_TEXTURE: bytes [index * fragmentSize, +data.size()) of the texture. */
struct TextureFragment {
	uint16_t index = 0;
	uint16_t count = 0;
	std::vector<uint8_t> data;

	bool operator==(const TextureFragment &) const = default;
};

/*
 * A shape-model keyframe's codes (v2 MODEL records): the pose a, b, tx, ty
 * and one coefficient per mode, of the model with this tag, and the points
 * the model misses by more than the session's bound, in coordinate steps.
 */
struct KeyframeModelCodes {
	uint8_t tag = 0;
	std::vector<int32_t> codes;
	std::vector<ResidualPoint> residual;

	bool operator==(const KeyframeModelCodes &) const = default;
};

/*
 * A decoded keyframe: absolute quantised coordinates x0, y0, x1, y1, ...
 * With model set it travels as a MODEL record, and coords must be what the
 * model synthesises from the codes plus the residual (the receiver computes
 * them from the codes; the sender's model coder fills both in).
 */
struct KeyframeRecord {
	uint32_t frame = 0;
	std::vector<int32_t> coords;
	std::optional<KeyframeModelCodes> model{};
	/*
	 * Sender side, optional: coordinate i may go as any code in
	 * [low[i], high[i]] (coords[i] within), and a PREDICTIVE record takes
	 * the one its prediction makes cheapest (chooseWithinSlack). Both empty:
	 * exactly coords. They never travel.
	 */
	std::vector<int32_t> low{}, high{};

	bool operator==(const KeyframeRecord &) const = default;
};

enum class KeyframeCoding : uint8_t {
	Intra = 0,
	Predictive = 1,
	/* v2 MODEL records (docs/protocol.md 11.5): the codes of a shape model's pose and coefficients. */
	ModelIntra = 2,		/* model.pose and model.coefficients are the codes themselves */
	ModelPredictive = 3,	/* ... the differences to the reference record's codes */
};

/*
 * What a POINTS PREDICTIVE record's residual of a point is taken against:
 * the previous point's (Chain, section 5.3) or its parent's in the scheme's
 * prediction tree (Tree, v2 only: section 11.17; a KEYFRAME v2 header's flag
 * bit 3 says its records use it).
 */
enum class PointPrediction : uint8_t {
	Chain = 0,
	Tree = 1,
};

constexpr bool isModelCoding(KeyframeCoding c)
{
	return c == KeyframeCoding::ModelIntra || c == KeyframeCoding::ModelPredictive;
}

/*
 * A keyframe as it travels. Intra: values are the absolute coordinates.
 * Predictive: coords = reference coords + (tx, ty) + values, so values are
 * the residuals once the mean translation is taken out. Model*: what the
 * points are is the shape model's business (the receiver synthesises them
 * from model's codes and adds model.residual in coordinate steps); values,
 * tx and ty stay empty and 0.
 */
struct CodedKeyframe {
	uint32_t frame = 0;
	KeyframeCoding coding = KeyframeCoding::Intra;
	uint32_t reference = 0;		/* Predictive and ModelPredictive only */
	int32_t tx = 0, ty = 0;		/* Predictive only */
	std::vector<int32_t> values;	/* Intra and Predictive only */
	PointPrediction prediction = PointPrediction::Chain;	/* Predictive only */
	uint8_t modelTag = 0;		/* Model* only: the model's id mod kModelTags */
	ModelRecordValues model{};	/* Model* only */

	bool operator==(const CodedKeyframe &) const = default;
};

/* KEYFRAME: 1..kMaxRecords records, newest first, frames strictly decreasing. */
struct KeyframeMessage {
	uint8_t pointCount = kSchemeDlib68Iris2Points;
	std::vector<CodedKeyframe> records;

	bool operator==(const KeyframeMessage &) const = default;
};

/* BYE: the sender stops after lastFrame. */
struct Bye {
	uint32_t lastFrame = 0;
	ByeReason reason = ByeReason::Normal;

	bool operator==(const Bye &) const = default;
};

/* SHAPE_MODEL (v2): bytes [index * fragmentSize, +data.size()) of model `modelId`'s object (the SESSION's fragment size). */
struct ShapeModelFragment {
	uint8_t modelId = 0;	/* 1..255, the SESSION's modelId */
	uint16_t index = 0;
	uint16_t count = 0;
	std::vector<uint8_t> data;

	bool operator==(const ShapeModelFragment &) const = default;
};

/* Fragments [first, first + length) of the texture. */
struct NackRange {
	uint16_t first = 0;
	uint16_t length = 0;

	bool operator==(const NackRange &) const = default;
};

/*
 * NACK: texture fragments the receiver lacks, as 1..kMaxNackRanges ranges in
 * increasing order with at least one index between them.
 */
struct Nack {
	uint16_t fragmentCount = 0;	/* the SESSION's (texture or model), so a stale NACK is recognised */
	std::vector<NackRange> ranges;
	/*
	 * v2 only (v1: always kNackTexture): what the ranges index, kNack*.
	 * For kNackSequence, fragmentCount holds the low 16 bits of the base
	 * sequence and the ranges are offsets from it.
	 */
	uint8_t object = kNackTexture;

	bool operator==(const Nack &) const = default;
};

/* HEARTBEAT: liveness and the counters a peer may want, in both directions. */
struct Heartbeat {
	PeerRole role = PeerRole::Receiver;
	uint8_t state = 0;		/* kState* bits, receiver role */
	uint16_t fragmentsHeld = 0;	/* receiver: texture fragments held */
	uint32_t lastFrame = 0;		/* receiver: last frame rendered; sender: newest keyframe */
	uint32_t echoSequence = 0;	/* receiver: highest sequence accepted from the sender */
	uint32_t datagrams = 0;		/* datagrams received (receiver) or sent (sender) */
	uint32_t lost = 0;		/* receiver: sequence numbers never received */
	/*
	 * Sender: a clock report, as in an RTCP sender report. clockTime is
	 * when frame clockFrame was captured, in microseconds since the Unix
	 * epoch on the sender's wall clock; 0 = no report. Receiver: both 0.
	 */
	uint32_t clockFrame = 0;
	uint64_t clockTime = 0;
	/*
	 * Path validation, both ways (docs/protocol.md 6b). challenge: a value
	 * the other end must send back from the address it got this at (0 =
	 * none); response: the last challenge the other end sent us (0 = none).
	 * A sender's challenge is its address-bound token for the receiver, a
	 * receiver's is unpredictable and fresh per run, so an echo proves the
	 * other end receives at that address now.
	 */
	uint64_t challenge = 0;
	uint64_t response = 0;

	bool operator==(const Heartbeat &) const = default;
};

/* REQUEST: "send me" any of SESSION, the whole texture, an intra keyframe. */
struct Request {
	uint8_t what = kRequestSession;	/* kRequest* bits, at least one */

	bool operator==(const Request &) const = default;
};

/* In type-code order: index + 1 is the MessageType. */
using Message = std::variant<SessionParams, TextureFragment, KeyframeMessage, Bye, Nack, Heartbeat, Request,
			     ShapeModelFragment>;

MessageType messageType(const Message &message);

} /* namespace facewire::protocol */
