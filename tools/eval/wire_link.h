/* SPDX-License-Identifier: MIT */
/* The eval's lossless link: every message through real wire bytes and back. */
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "facewire/protocol/messages.h"
#include "facewire/common/result.h"
#include "facewire/sender/keyframe_pipeline.h"

namespace facewire::tools {

struct WireSetup {
	/* What SESSION announces (sender::sessionParams), and the step coordinates are quantised with. */
	protocol::SessionParams session;
	float quantStep = 1.0f;
	float coordTolerance = 0.0f;	/* StreamSettings::coordTolerance */
	protocol::PointPrediction prediction = protocol::PointPrediction::Tree;
};

/* Bytes per message type: UDP payloads, without the 28 bytes of UDP/IPv4 header. */
struct WireStats {
	uint64_t sessionBytes = 0, textureBytes = 0, keyframeBytes = 0, byeBytes = 0;
	uint64_t sessionDatagrams = 0, textureDatagrams = 0, keyframeDatagrams = 0, byeDatagrams = 0;
};

struct DecodedKeyframe {
	int64_t frame = 0;
	std::vector<int32_t> coords;
};

struct WireResult {
	WireStats stats;
	/* What the receiver reassembled and decoded. */
	std::vector<uint8_t> texture;
	std::vector<DecodedKeyframe> keyframes;
	/* The KEYFRAME datagrams as sent, for --dump-keyframes. */
	std::vector<std::vector<uint8_t>> keyframeDatagrams;
};

/*
 * Encodes SESSION, the BASE_TEXTURE fragments, one KEYFRAME datagram per
 * keyframe and BYE, then decodes every datagram as a receiver would. Any
 * decode failure is an error: on a lossless link it is a bug.
 */
common::Result<WireResult, std::string> transmit(const WireSetup &setup, std::span<const uint8_t> texture,
						 const std::vector<sender::Keyframe> &keyframes);

} /* namespace facewire::tools */
