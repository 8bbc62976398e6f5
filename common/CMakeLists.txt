# SPDX-License-Identifier: MIT
# facewire_common: pure math over plain data (landmarks, criteria, keyframes,
# interpolation, meshes, warping, image metrics, camera pixel formats; MJPEG
# decoding needs imgcodecs). No camera, socket or clock.
# The texture codecs: libavif (AVIF through aom/SVT/rav1e and dav1d) and libwebp,
# both from Debian (scripts/install-deps: libavif-dev, libwebp-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBAVIF REQUIRED IMPORTED_TARGET GLOBAL libavif)
pkg_check_modules(LIBWEBP REQUIRED IMPORTED_TARGET GLOBAL libwebp)
# opencv_quality (libopencv-contrib-dev): BRISQUE in quality_measures.cpp.
find_package(OpenCV 4 REQUIRED COMPONENTS quality)
facewire_add_library(facewire_common opencv_core opencv_imgproc opencv_imgcodecs opencv_quality spdlog::spdlog)
target_link_libraries(facewire_common PRIVATE PkgConfig::LIBAVIF PkgConfig::LIBWEBP)
