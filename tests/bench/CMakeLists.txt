# SPDX-License-Identifier: MIT
# Speed is measured here, never in unit tests. Run with `make bench`.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  add_executable(facewire_bench ${sources})
  target_link_libraries(facewire_bench PRIVATE facewire_sender facewire_receiver
    facewire_common facewire_protocol benchmark::benchmark benchmark::benchmark_main)
  target_compile_definitions(facewire_bench PRIVATE
    FACEWIRE_SHARED_DIR="${FACEWIRE_SHARED_DIR}")
endif()
