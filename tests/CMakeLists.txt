# SPDX-License-Identifier: MIT
include(GoogleTest)

# One gtest binary per folder under tests/unit, sources picked up by glob.
function(facewire_add_unit_tests folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/${folder}/*.cpp)
  if(NOT sources)
    return()
  endif()
  set(target facewire_unit_${folder})
  add_executable(${target} ${sources})
  target_link_libraries(${target} PRIVATE ${ARGN} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${target} PRIVATE
    FACEWIRE_SHARED_DIR="${FACEWIRE_SHARED_DIR}"
    FACEWIRE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    FACEWIRE_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

facewire_add_unit_tests(common facewire_common)
facewire_add_unit_tests(protocol facewire_protocol)
facewire_add_unit_tests(sender facewire_sender)
facewire_add_unit_tests(receiver facewire_receiver)
if(TARGET facewire_transport)
  file(GLOB transport_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/protocol/transport/*.cpp)
  if(transport_test_sources)
    add_executable(facewire_unit_transport ${transport_test_sources})
    target_link_libraries(facewire_unit_transport PRIVATE facewire_transport GTest::gtest GTest::gmock GTest::gtest_main)
    gtest_discover_tests(facewire_unit_transport DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
  endif()
endif()

add_subdirectory(integration)
if(FACEWIRE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# The tools' testable pieces (the eval's codec comparison and wire link, the shape study).
file(GLOB tool_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/tools/*.cpp)
if(tool_test_sources)
  add_executable(facewire_unit_tools ${tool_test_sources}
    ${CMAKE_SOURCE_DIR}/tools/eval/codec_compare.cpp
    ${CMAKE_SOURCE_DIR}/tools/eval/wire_link.cpp
    ${CMAKE_SOURCE_DIR}/tools/eval/eval_run.cpp
    ${CMAKE_SOURCE_DIR}/tools/eval/rate_sweep.cpp)
  target_include_directories(facewire_unit_tools PRIVATE ${CMAKE_SOURCE_DIR}/tools/eval)
  target_link_libraries(facewire_unit_tools PRIVATE facewire_sender facewire_receiver facewire_common facewire_protocol
    GTest::gtest GTest::gmock GTest::gtest_main)
  # The shape study's affine pose (tools/shape).
  target_link_libraries(facewire_unit_tools PRIVATE facewire_shape_study)
  target_compile_definitions(facewire_unit_tools PRIVATE
    FACEWIRE_SHARED_DIR="${FACEWIRE_SHARED_DIR}" FACEWIRE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(facewire_unit_tools DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endif()

# The report script's own tests, with Debian's python3 (matplotlib lives there).
if(EXISTS /usr/bin/python3)
  add_test(NAME report_script
    COMMAND /usr/bin/python3 -m unittest discover -s ${CMAKE_SOURCE_DIR}/tools/report -p "test_*.py")
  set_tests_properties(report_script PROPERTIES LABELS unit)
endif()
