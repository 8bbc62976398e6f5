# SPDX-License-Identifier: MIT
# facewire_sender: frame sources, face analysis, keyframe pipeline, the daemon.
facewire_add_library(facewire_sender facewire_common facewire_protocol facewire_transport
  opencv_videoio opencv_imgcodecs dlib::dlib nlohmann_json::nlohmann_json Threads::Threads)

# The libcamera source, only where pkg-config finds libcamera (Debian: libcamera-dev).
find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(LIBCAMERA QUIET IMPORTED_TARGET GLOBAL libcamera)
endif()
if(LIBCAMERA_FOUND)
  message(STATUS "facewire: libcamera ${LIBCAMERA_VERSION} found, building the libcamera source")
  target_sources(facewire_sender PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/libcamera/libcamera_frame_source.cpp)
  target_link_libraries(facewire_sender PRIVATE PkgConfig::LIBCAMERA)
  target_compile_definitions(facewire_sender PUBLIC FACEWIRE_HAVE_LIBCAMERA)
else()
  message(STATUS "facewire: libcamera not found, building without the libcamera source")
endif()

add_executable(facewire-sender main.cpp)
target_link_libraries(facewire-sender PRIVATE facewire_sender CLI11::CLI11)
