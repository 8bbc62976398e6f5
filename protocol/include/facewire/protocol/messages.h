/* SPDX-License-Identifier: MIT */
/* Host-side plain structs of the v1 messages, one per type code. */
#pragma once

#include <cstdint>
#include <variant>
#include <vector>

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

	bool operator==(const SessionParams &) const = default;
};

/* BASE_TEXTURE: bytes [index * fragmentSize, +data.size()) of the texture. */
struct TextureFragment {
	uint16_t index = 0;
	uint16_t count = 0;
	std::vector<uint8_t> data;

	bool operator==(const TextureFragment &) const = default;
};

/* A decoded keyframe: absolute quantised coordinates x0, y0, x1, y1, ... */
struct KeyframeRecord {
	uint32_t frame = 0;
	std::vector<int32_t> coords;

	bool operator==(const KeyframeRecord &) const = default;
};

enum class KeyframeCoding : uint8_t {
	Intra = 0,
	Predictive = 1,
};

/*
 * A keyframe as it travels. Intra: values are the absolute coordinates.
 * Predictive: coords = reference coords + (tx, ty) + values, so values are
 * the residuals once the mean translation is taken out.
 */
struct CodedKeyframe {
	uint32_t frame = 0;
	KeyframeCoding coding = KeyframeCoding::Intra;
	uint32_t reference = 0;		/* Predictive only */
	int32_t tx = 0, ty = 0;		/* Predictive only */
	std::vector<int32_t> values;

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

/* In type-code order: index + 1 is the MessageType. */
using Message = std::variant<SessionParams, TextureFragment, KeyframeMessage, Bye>;

MessageType messageType(const Message &message);

} /* namespace facewire::protocol */
