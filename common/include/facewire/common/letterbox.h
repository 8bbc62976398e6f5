/* SPDX-License-Identifier: MIT */
/* letterbox: an image scaled to fit a fixed size, aspect kept, centred on black bars. */
#pragma once

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

namespace facewire::common {

/*
 * For outputs whose size cannot change once a reader has seen it (y4m on a
 * pipe, a v4l2loopback webcam, a preview page): a later stream of another
 * size is shown whole, not cropped or stretched.
 *
 * letterboxRect(): where a source of `source` size lands inside `target`:
 * the largest rectangle of the source's aspect ratio (rounded to whole
 * pixels, at least 1x1) that fits, centred (an odd leftover pixel goes to
 * the right/bottom bar). Empty for a non-positive size.
 *
 * letterbox(): the image of any type (8UC3 BGR in the sinks) resized into
 * that rectangle (INTER_AREA when shrinking, INTER_LINEAR when growing), on
 * zeros, which is black for BGR. Same size in and out: an exact copy.
 * An empty image or a non-positive target gives an empty Mat; nothing throws.
 * The out-parameter form reuses `out`'s buffer when it already has the
 * target size and type, for the per-frame path; `out` must not be `src`.
 */
cv::Rect letterboxRect(cv::Size source, cv::Size target);
cv::Mat letterbox(const cv::Mat &src, cv::Size target);
void letterbox(const cv::Mat &src, cv::Size target, cv::Mat &out);

} /* namespace facewire::common */
