# SPDX-License-Identifier: MIT
# facewire_common: pure math over plain data (landmarks, criteria, keyframes,
# interpolation, meshes, warping, image metrics, camera pixel formats; MJPEG
# decoding needs imgcodecs). No camera, socket or clock.
facewire_add_library(facewire_common opencv_core opencv_imgproc opencv_imgcodecs spdlog::spdlog)
