# SPDX-License-Identifier: MIT
# facewire_sender: frame sources, face analysis, keyframe pipeline, the daemon.
facewire_add_library(facewire_sender facewire_common facewire_protocol facewire_transport
  opencv_videoio opencv_imgcodecs dlib::dlib nlohmann_json::nlohmann_json)
add_executable(facewire-sender main.cpp)
target_link_libraries(facewire-sender PRIVATE facewire_sender CLI11::CLI11)
