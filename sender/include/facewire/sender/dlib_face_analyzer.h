/* SPDX-License-Identifier: MIT */
/* FaceAnalyzer over dlib: HOG detection, 68-point shape predictor, tracking, iris locator. */
#pragma once

#include <memory>
#include <string>

#include "facewire/common/result.h"
#include "facewire/sender/face_analyzer.h"

namespace facewire::sender {

struct DlibAnalyzerConfig {
	std::string modelPath = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
	/* HOG detector runs on a grey frame downscaled by this: at 1/2 it finds
	 * every face of ~260 px in 5-9 ms instead of 18-38 ms at full size. */
	double detectScale = 0.5;
	/* When nothing is found at detectScale, retry at this scale (0: never).
	 * The HOG window is 80 px, so faces under ~160 px are missed at 1/2. */
	double fallbackDetectScale = 1.0;
	/* Take the box from the previous frame's landmarks instead of detecting:
	 * the predictor then costs ~2-3 ms instead of detection + predictor. */
	bool track = true;
	/* Every this many tracked frames, confirm with a cheap HOG run on a small
	 * region around the tracked box; a face the detector no longer sees there
	 * is re-detected on the full frame or declared lost (0: never). */
	int verifyInterval = 10;
	/* Size the face box is scaled to for that verification: just above the
	 * 80 px HOG window keeps it under a millisecond. */
	int verifyFaceSize = 96;
	/* Lost when more than this fraction of the 68 landmarks is outside the
	 * frame: the predictor always returns a shape, even for half a face.
	 * Below it, points outside the frame are returned where they fell. */
	double maxOutsideFraction = 0.25;
	/* Drift when the inter-ocular distance changes by more than this between
	 * two tracked frames: real zoom is far slower at 25-30 fps. */
	double maxIodChange = 0.2;
	/* Collapse when the inter-ocular distance is below this (pixels). */
	double minIodPx = 8.0;
	/* Iris centres are located when true; otherwise they are the eye centres. */
	bool locateIrises = true;
};

/*
 * Loads the shape model (~95 MB, ~1 s) once and returns an analyzer that owns
 * it. Errors: missing, unreadable or corrupt model, bad scales.
 * Thread-compatible: one analyzer per thread.
 *
 * Landmarks are sub-pixel at no cost: the analyzer runs dlib's own cascade on
 * the same model but keeps the positions as floats, where dlib's
 * full_object_detection rounds them to integer pixels (they round to dlib's).
 * Per frame: detection 1/2-scale HOG + predictor, ~9 ms at 512x512; tracked,
 * ~2.6 ms median (one core).
 */
common::Result<std::unique_ptr<FaceAnalyzer>, std::string>
createDlibAnalyzer(const DlibAnalyzerConfig &config = {});

} /* namespace facewire::sender */
