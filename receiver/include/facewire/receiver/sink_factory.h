/* SPDX-License-Identifier: MIT */
/* createSink: a --sink spec to a FrameSink. */
#pragma once

#include <memory>
#include <string>

#include "facewire/common/result.h"
#include "facewire/receiver/frame_sink.h"

namespace facewire::receiver {

/*
 * spec: y4m:PATH | y4m:- (stdout) | video:PATH (encoded with ffmpeg: libx264
 * for .mp4/.mkv/.mov, libvpx-vp9 for .webm, mjpeg for .avi) | png:DIR |
 * http://ADDR:PORT[?host=NAME[:PORT]&token=TOKEN] (ADDR an IP address or
 * "localhost"; PORT 1-65535, or 0 for any free port; host= may repeat and
 * names what the Host header may say besides the bound address; token= of
 * 16+ characters is required on a non-loopback address; see
 * http_preview_sink.h and docs/operations.md) | v4l2:/dev/videoN.
 *
 * Only the spec is checked here (and, for v4l2, that the node exists and is
 * a character device); files, directories, sockets and devices are opened
 * by FrameSink::open(). Errors name the spec and say what is wrong.
 */
common::Result<std::unique_ptr<FrameSink>, std::string> createSink(const std::string &spec);

} /* namespace facewire::receiver */
