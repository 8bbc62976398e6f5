/* SPDX-License-Identifier: MIT */
/* Constants of wire formats v1 and v2; each one is drawn in docs/protocol.md. */
#pragma once

#include <cstddef>
#include <cstdint>

namespace facewire::protocol {

/* Header: magic, version<<4 | type, flags, session id (4), sequence (4). */
inline constexpr uint8_t kMagic = 0xfc;
inline constexpr uint8_t kVersion = 1;
inline constexpr std::size_t kHeaderSize = 11;
/* CRC-32C of everything before it. */
inline constexpr std::size_t kTrailerSize = 4;
inline constexpr std::size_t kOverhead = kHeaderSize + kTrailerSize;
/*
 * Version 2 (docs/protocol.md section 11): the same header with the version
 * nibble 2 (the long form), or a 7-byte short form with the session id's
 * and the sequence's low 16 bits; the CRC trailer only where flag bit 1 says.
 */
inline constexpr uint8_t kVersion2 = 2;
inline constexpr std::size_t kShortHeaderSize = 7;
/* The short form's session tag and sequence are the low bits of the full values. */
inline constexpr uint32_t kShortFieldMask = 0xffff;
/* The UDP payload that passes any path with an IPv6-sized MTU and tunnels. */
inline constexpr std::size_t kMaxDatagramSize = 1200;

enum class MessageType : uint8_t {
	Session = 1,
	BaseTexture = 2,
	Keyframe = 3,
	Bye = 4,
	/* Return-path messages (docs/protocol.md sections 7-9). */
	Nack = 5,
	Heartbeat = 6,
	Request = 7,
	/* Version 2 only: fragments of the session's shape model (docs/protocol.md 11.10). */
	ShapeModel = 8,
};
inline constexpr uint8_t kMaxMessageType = 8;
/* The highest type a v1 header may carry; a v1 ShapeModel is UnknownType. */
inline constexpr uint8_t kMaxMessageTypeV1 = 7;

/* Flags byte. A v1 decoder rejects any set bit with BadFlags. */
inline constexpr uint8_t kFlagEncrypted = 0x01;	/* reserved: future encrypted mode */
inline constexpr uint8_t kFlagsKnown = 0x00;	/* bits a v1 decoder accepts */
/* v2 only: a CRC-32C trailer follows the body; the long header form. */
inline constexpr uint8_t kFlagCrc = 0x02;
inline constexpr uint8_t kFlagLong = 0x04;
/*
 * v2 KEYFRAME only: its POINTS PREDICTIVE records are tree-predicted
 * (PointPrediction::Tree, docs/protocol.md 11.17). encodeDatagram sets it
 * from the records; a caller's header never does, and decodeDatagram moves
 * it into the records. On any other type BadFlags.
 */
inline constexpr uint8_t kFlagTree = 0x08;
inline constexpr uint8_t kFlagsKnownV2 = kFlagCrc | kFlagLong | kFlagTree;

/*
 * SESSION body; v2 appends maxDelay (2), residualBound (2), modelId (1),
 * modelSize (2), modelFragments (2), modelCrc (4), the texture's crop (4 x
 * 2), its layer count (1), the coarse layers' codec (1), then an end and a CRC (4 + 4) for
 * each layer but the last: 63 bytes for one layer, 87 for four.
 */
inline constexpr std::size_t kSessionBodySize = 40;
inline constexpr std::size_t kSessionV2Extra = 23;
inline constexpr std::size_t kSessionV2BodySize = kSessionBodySize + kSessionV2Extra;
inline constexpr std::size_t kSessionLayerMarkSize = 8;
/* A progressive texture's most layers (docs/protocol.md 11.16). */
inline constexpr uint8_t kMaxTextureLayers = 4;
/* What a v2 SESSION may declare (docs/protocol.md 11.3). */
inline constexpr uint16_t kMaxDelayMs = 2000;
inline constexpr uint16_t kMaxModelSize = 16384;
inline constexpr uint8_t kSchemeDlib68Iris2 = 1;
inline constexpr uint8_t kSchemeDlib68Iris2Points = 70;

enum class ThresholdMode : uint8_t {
	Pixels = 0,
	RelativeIod = 1,	/* fraction of the inter-ocular distance */
};

/* SESSION's texture codec; the same numbers as common::ImageCodec (the file format peekImageHeader finds). */
enum class TextureCodec : uint8_t {
	Jpeg = 1,
	Png = 2,
	Webp = 3,
	Avif = 4,	/* added within v1 (docs/protocol.md section 3) */
};
inline constexpr TextureCodec kLastTextureCodec = TextureCodec::Avif;

/* Units of the fixed-point SESSION fields. */
inline constexpr uint32_t kQuantStepUnitsPerPixel = 1024;
inline constexpr uint32_t kThresholdUnitsPerUnit = 65536;

/* BASE_TEXTURE body: index, count, length, then the bytes. */
inline constexpr std::size_t kFragmentHeaderSize = 6;
inline constexpr std::size_t kMaxFragmentPayload = kMaxDatagramSize - kOverhead - kFragmentHeaderSize;
/* The reassembler's default bound on what it allocates. */
inline constexpr uint32_t kDefaultMaxTextureSize = 4u << 20;

/* KEYFRAME body: point count, newest frame number, then the bit stream (v2: no point count, range coded). */
inline constexpr std::size_t kKeyframeBodyFixedSize = 5;
inline constexpr std::size_t kKeyframeV2BodyFixedSize = 4;
inline constexpr unsigned kRecordCountBits = 3;
inline constexpr unsigned kMaxRecords = 1u << kRecordCountBits;
inline constexpr unsigned kMaxPoints = 255;
inline constexpr unsigned kRiceParamBits = 4;
inline constexpr unsigned kMaxRiceParam = (1u << kRiceParamBits) - 1;
/* A Rice prefix of this many 1 bits escapes to a raw value. */
inline constexpr unsigned kRiceEscapePrefix = 20;
inline constexpr unsigned kRiceEscapeBits = 31;
/* Intra anchor: two's complement of this width. */
inline constexpr unsigned kAnchorBits = 29;
/* Quantised coordinates must lie in [kCoordMin, kCoordMax]. */
inline constexpr int32_t kCoordMin = -(1 << (kAnchorBits - 1));
inline constexpr int32_t kCoordMax = (1 << (kAnchorBits - 1)) - 1;
/* Range of a PREDICTIVE record's chained residuals (section 5.3); outside it the sender codes intra. */
inline constexpr int32_t kMinChainedResidual = -(1 << 30);
inline constexpr int32_t kMaxChainedResidual = (1 << 30) - 1;

/* BYE body: last frame (4), reason (1). */
inline constexpr std::size_t kByeBodySize = 5;

enum class ByeReason : uint8_t {
	Normal = 0,		/* sender finished */
	SourceEnded = 1,	/* capture source ran out */
	Error = 2,
	Restart = 3,		/* a new session follows */
};
inline constexpr uint8_t kMaxByeReason = 3;

/* NACK body: fragment count (2), range count (1), then ranges of first (2), length (2). */
inline constexpr std::size_t kNackFixedSize = 3;
inline constexpr std::size_t kNackRangeSize = 4;
/* Bounds a NACK's size (143 bytes) and the repair work one datagram can ask for. */
inline constexpr unsigned kMaxNackRanges = 32;
/*
 * v2 NACK: an object byte before v1's body says what the ranges index.
 * Texture and model: fragments, the count field the object's fragment
 * count. Sequence: sender datagrams, the count field the low 16 bits of a
 * base sequence and the ranges offsets from it (so a range never wraps).
 */
inline constexpr uint8_t kNackTexture = 0;
inline constexpr uint8_t kNackModel = 1;
inline constexpr uint8_t kNackSequence = 2;
inline constexpr uint8_t kMaxNackObject = 2;

/* SHAPE_MODEL body (v2): model id (1), then BASE_TEXTURE's index (2), count (2), length (2), data. */
inline constexpr std::size_t kModelFragmentHeaderSize = 1 + 6;
/* The model id's byte comes out of the data, so a full fragment's datagram stays 1200 bytes. */
inline constexpr std::size_t kMaxModelFragmentPayload = kMaxFragmentPayload - 1;
/*
 * The model is cut in pieces of the SESSION's fragment size, but at most
 * kMaxModelFragmentPayload (SHAPE_MODEL's body has the model id's byte more
 * than BASE_TEXTURE's): what modelFragments counts.
 */
constexpr uint16_t modelFragmentSize(uint16_t fragmentSize)
{
	return fragmentSize < kMaxModelFragmentPayload ? fragmentSize : static_cast<uint16_t>(kMaxModelFragmentPayload);
}
/* MODEL records name their model by id mod 4 (2 bits): a receiver holds the current and the previous model. */
inline constexpr unsigned kModelTagBits = 2;
inline constexpr unsigned kModelTags = 1u << kModelTagBits;

/* HEARTBEAT body: role, state, fragments held, last frame, echo, datagrams, lost, clock frame, clock time, challenge, response. */
inline constexpr std::size_t kHeartbeatBodySize = 48;

enum class PeerRole : uint8_t {
	Sender = 0,
	Receiver = 1,
};

/* HEARTBEAT state bits (receiver role); the others are reserved and zero. */
inline constexpr uint8_t kStateHasSession = 0x01;
inline constexpr uint8_t kStateTextureComplete = 0x02;
/* v2: holds the shape model the SESSION names (a v1 HEARTBEAT with it is BadValue). */
inline constexpr uint8_t kStateHasModel = 0x04;
/*
 * v2: NACKs the sequence numbers it misses (NACK object kNackSequence), so
 * a keyframe lost on the way comes again on request: the sender may drop
 * the redundant copies (docs/protocol.md 11.15).
 */
inline constexpr uint8_t kStateSequenceRepair = 0x08;
inline constexpr uint8_t kStateKnown = kStateHasSession | kStateTextureComplete;
inline constexpr uint8_t kStateKnownV2 = kStateKnown | kStateHasModel | kStateSequenceRepair;

/* REQUEST body: what (bit set below), reserved (0). */
inline constexpr std::size_t kRequestBodySize = 2;
inline constexpr uint8_t kRequestSession = 0x01;
inline constexpr uint8_t kRequestTexture = 0x02;
inline constexpr uint8_t kRequestIntra = 0x04;
inline constexpr uint8_t kRequestKnown = kRequestSession | kRequestTexture | kRequestIntra;
/* v2: the whole shape model object (a v1 REQUEST with it is BadValue). */
inline constexpr uint8_t kRequestModel = 0x08;
inline constexpr uint8_t kRequestKnownV2 = kRequestKnown | kRequestModel;

/* Field sizes as drawn in docs/protocol.md. */
static_assert(kHeaderSize == 1 + 1 + 1 + 4 + 4);
static_assert(kSessionBodySize == 2 + 2 + 4 + 4 + 1 + 1 + 2 + 1 + 1 + 1 + 1 + 4 + 4 + 2 + 2 + 4 + 4);
static_assert(kFragmentHeaderSize == 2 + 2 + 2);
static_assert(kKeyframeBodyFixedSize == 1 + 4);
static_assert(kByeBodySize == 4 + 1);
static_assert(kShortHeaderSize == 1 + 1 + 1 + 2 + 2);
static_assert(kSessionV2Extra == 2 + 2 + 1 + 2 + 2 + 4 + 2 + 2 + 2 + 2 + 1 + 1);
static_assert(kNackFixedSize == 2 + 1 && kNackRangeSize == 2 + 2);
static_assert(kOverhead + kNackFixedSize + kMaxNackRanges * kNackRangeSize == 146);
static_assert(kHeartbeatBodySize == 1 + 1 + 2 + 4 + 4 + 4 + 4 + 4 + 8 + 8 + 8);
static_assert(kRequestBodySize == 1 + 1);
static_assert(kOverhead <= 16, "header + trailer must stay within 16 bytes");
static_assert(kMaxFragmentPayload == 1179);
static_assert(kOverhead + kModelFragmentHeaderSize + kMaxModelFragmentPayload == kMaxDatagramSize);
static_assert(kCoordMin == -268435456 && kCoordMax == 268435455);
/* Residuals of a predictive record stay below 2^30, so their zigzag fits the escape. */
static_assert(kAnchorBits + 2 <= kRiceEscapeBits);

} /* namespace facewire::protocol */
