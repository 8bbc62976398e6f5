# SPDX-License-Identifier: MIT
# End-to-end runs of the built tools on clips (skip without ../shared).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  add_executable(facewire_integration ${sources})
  target_link_libraries(facewire_integration PRIVATE nlohmann_json::nlohmann_json
    facewire_common facewire_sender facewire_receiver opencv_imgcodecs opencv_videoio Threads::Threads GTest::gtest GTest::gtest_main)
  target_compile_definitions(facewire_integration PRIVATE
    FACEWIRE_SHARED_DIR="${FACEWIRE_SHARED_DIR}"
    FACEWIRE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    FACEWIRE_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  # Real-time processes on loopback: run alone, so that parallel unit tests do not starve them.
  gtest_discover_tests(facewire_integration DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration RUN_SERIAL TRUE)
endif()
