/* SPDX-License-Identifier: MIT */
/* facewire-sender's work: read, analyse, select keyframes, send; one io_context thread. */
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <string>

#include "facewire/common/result.h"

#include "facewire/sender/camera_request.h"
#include "facewire/sender/frame_source.h"
#include "facewire/sender/stream_settings.h"
#include "facewire/sender/texture_encoder.h"

namespace facewire::sender {

struct SenderDaemonConfig {
	/* A clip, image sequence or image; or a camera: v4l2:/dev/videoN, libcamera: or libcamera:ID. */
	std::string input;
	/* The mode asked of a camera (the closest one it has is taken). */
	CameraRequest camera;
	/* Opens an input that isCameraSpec() names; unset: openCameraSource (tests give an emulated camera). */
	std::function<common::Result<std::unique_ptr<FrameSource>, std::string>(const std::string &, const CameraRequest &)>
		openCamera;
	std::string dest;
	/* Stop after this many frames (0: the whole input). */
	int64_t maxFrames = 0;
	StreamSettings stream;
	/* Which point stream's keyframe flags came from (for the log and the stats file; stream holds the values). */
	OperatingPoint operatingPoint = OperatingPoint::Paper;
	/* Link rate including UDP/IP headers; 0 = unlimited. */
	double maxKbps = 0;
	/* Records per KEYFRAME datagram: the new keyframe and the ones before it. */
	unsigned redundancy = 3;
	/* Lower the redundancy to 2 while receivers report under 2% loss. */
	bool adaptiveRedundancy = true;
	/*
	 * A keyframe waits up to this long to share a datagram with the next
	 * (0: none; v2 receivers add it to their playout delay). -1: from
	 * maxKbps (linkBudget).
	 */
	int maxDelayMs = -1;
	/*
	 * A keyframe decided early may wait as long as a keyframe a whole
	 * lookahead after the one before it would (keyframeSlackFrames): it then
	 * shares datagrams at no cost in latency. Off by default: on the shared
	 * clips it saved almost nothing, it leaves every held keyframe only the
	 * receivers' jitter margin, and with maxDelay 0 it puts several records
	 * in a datagram where the redundancy assumes one (docs/operations.md).
	 */
	bool lookaheadHold = false;
	/* Wire format 1 or 2; 0 = 2, or 1 in the secure mode (v2 sealing is not specified yet). */
	int wireVersion = 0;
	/*
	 * v2: learn a shape model of the speaker's keyframes, send it once
	 * (and again when it stops fitting), and send keyframes as its codes
	 * once receivers hold it (docs/protocol.md 11.5, 11.10).
	 */
	bool shapeModel = false;
	/*
	 * The whole texture again this long after a pass (0: never), for late
	 * joiners without a return path; skipped while a unicast destination
	 * answers. Its share of a group's link is texture bytes * 8 / this.
	 */
	double textureRepeatSeconds = 10;
	/* Base texture budget in bytes; 0 = chosen from maxKbps (none when unlimited). */
	std::size_t textureBytes = 0;
	/*
	 * The texture's format. Auto: AVIF (or WebP) within a budget, where a
	 * few KB must look as good as they can; JPEG at textureQuality when
	 * there is none (no search to wait for, and what every receiver decodes).
	 */
	TextureFormat textureFormat = TextureFormat::Auto;
	/*
	 * v2 with a budget: a coarse layer first (what the link carries in
	 * about 1.5 s), the finest after it (docs/protocol.md 11.16), so that a
	 * thin link shows a face in a second or two instead of after the whole
	 * texture; with it the default budget grows from 3 s to 16 s of half the
	 * link.
	 */
	bool progressiveTexture = true;
	/*
	 * v2: the texture covers the face's landmark box grown by this much of
	 * its size on each side (the head and its surroundings), the rest of the
	 * frame filled from its border. < 0: auto, 0.5 with a budget and the
	 * whole frame without one. --no-texture-crop: always the whole frame.
	 */
	double textureCrop = -1;
	bool textureCropOff = false;
	/* Pre-shared key for the encrypted mode: a file, or an environment variable's name. */
	std::string keyFile;
	std::string keyEnv;
	std::string statsJson;
	/* A stats line in the log this often; 0 = never. */
	double statsIntervalSeconds = 10;
	/* After the input ends, how long to keep answering repairs before BYE. */
	double lingerSeconds = 0.5;
	/* Read a clip at its own frame rate, as a camera delivers (false: as fast as analysis goes). */
	bool realtime = true;
};

/* Exit codes, documented in docs/operations.md. */
inline constexpr int kSenderExitOk = 0;
inline constexpr int kSenderExitFailed = 1;
inline constexpr int kSenderExitUsage = 2;
inline constexpr int kSenderExitInput = 3;
inline constexpr int kSenderExitNetwork = 4;
inline constexpr int kSenderExitKey = 5;

/* Runs until the input ends (BYE sent) or SIGINT/SIGTERM; returns the exit code. */
int runSenderDaemon(const SenderDaemonConfig &config);

} /* namespace facewire::sender */
