# SPDX-License-Identifier: MIT
# facewire_receiver: reassembly, playout, reconstruction, sinks, the daemon.
facewire_add_library(facewire_receiver facewire_common facewire_protocol facewire_transport
  opencv_imgcodecs Threads::Threads nlohmann_json::nlohmann_json)
# The HTTP preview is served by Boost.Beast (header-only, over Boost.Asio; Debian's
# libboost-dev 1.74). Only http_preview_sink.cpp includes it: Boost.Asio and the
# standalone Asio of the transports cannot share a translation unit (see that file).
find_package(Boost 1.74 REQUIRED)
target_link_libraries(facewire_receiver PRIVATE Boost::headers)
add_executable(facewire-receiver main.cpp)
target_link_libraries(facewire-receiver PRIVATE facewire_receiver CLI11::CLI11)
