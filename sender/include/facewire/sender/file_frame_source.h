/* SPDX-License-Identifier: MIT */
/* Frame sources over files: clips (OpenCV/FFmpeg), image sequences, single images. */
#pragma once

#include <memory>
#include <string>

#include "facewire/common/result.h"
#include "facewire/sender/frame_source.h"

namespace facewire::sender {

/* Frames per second given to image sequences that do not say. */
inline constexpr double kDefaultImageSequenceFps = 30.0;

/*
 * Opens `path` as, in this order of checks:
 *  - a printf pattern with one integer conversion ("dir/%05d.png"): the files
 *    from the first existing index (0 or 1, as OpenCV does; up to 1000 is
 *    searched) up to the first missing one;
 *  - a directory: its image files (png, jpg, jpeg, bmp, tif, tiff, webp, ppm,
 *    pgm, pnm), sorted by file name;
 *  - a file with an image extension: a one-frame source;
 *  - any other file: a clip, decoded by OpenCV's FFmpeg backend.
 *
 * Image sequences run at kDefaultImageSequenceFps unless fpsOverride > 0; a
 * clip uses its own rate unless fpsOverride > 0 (timestamps follow the rate).
 * Every frame of an image sequence must have the size of the first one.
 *
 * Errors (as a message): missing path, unreadable or non-image first file,
 * not a video, empty directory, bad pattern.
 */
common::Result<std::unique_ptr<FrameSource>, std::string>
openFileSource(const std::string &path, double fpsOverride = 0);

} /* namespace facewire::sender */
