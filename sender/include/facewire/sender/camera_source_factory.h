/* SPDX-License-Identifier: MIT */
/* Camera sources by name: "v4l2:/dev/videoN", "libcamera:" or "libcamera:ID", for the sender's --input. */
#pragma once

#include <memory>
#include <string>

#include "facewire/common/result.h"
#include "facewire/sender/camera_request.h"
#include "facewire/sender/frame_source.h"

namespace facewire::sender {

/* True when `spec` names a camera ("v4l2:..." or "libcamera:..."), not a file. */
bool isCameraSpec(const std::string &spec);

/*
 * Opens the camera `spec` names with the mode closest to `request`:
 *  - "v4l2:/dev/videoN": a V4l2FrameSource over the real device;
 *  - "libcamera:" (the first camera) or "libcamera:ID": a LibcameraFrameSource,
 *    or an error saying the build has no libcamera support.
 * The source is live but not paced: the caller wraps it in a LiveFrameSource
 * so that a slow consumer drops the oldest frames instead of queueing them.
 * Its read() returns ReadStatus::Waiting while an unplugged camera is away.
 *
 * Errors (as a message naming the device): not a camera spec, empty path, no
 * such device, permission denied (with the group "video" advice), busy, not a
 * V4L2 or not a capture device, unsupported format, no libcamera cameras.
 */
common::Result<std::unique_ptr<FrameSource>, std::string> openCameraSource(const std::string &spec,
									  const CameraRequest &request);

} /* namespace facewire::sender */
