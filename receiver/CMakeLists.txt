# SPDX-License-Identifier: MIT
# facewire_receiver: reassembly, playout, reconstruction, sinks, the daemon.
facewire_add_library(facewire_receiver facewire_common facewire_protocol facewire_transport
  opencv_imgcodecs Threads::Threads nlohmann_json::nlohmann_json)
add_executable(facewire-receiver main.cpp)
target_link_libraries(facewire-receiver PRIVATE facewire_receiver CLI11::CLI11)
