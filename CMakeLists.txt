# SPDX-License-Identifier: MIT
# facewire: a face over a link too thin for video.
cmake_minimum_required(VERSION 3.20)
project(facewire VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(FACEWIRE_BUILD_TESTS "Build unit and integration tests" ON)
option(FACEWIRE_BUILD_BENCH "Build Google Benchmark targets" ON)
# The fuzz build compiles only what the fuzz targets need, with clang's libFuzzer.
option(FACEWIRE_FUZZ "Build libFuzzer targets only (needs clang)" OFF)

add_compile_options(-Wall -Wextra)

# Sanitizer builds (`make asan`, `make tsan`): every target of this tree instrumented, compile
# and link, at -O1 with frame pointers so that reports have whole stacks; a UBSan finding
# aborts instead of printing and going on, so it fails the test. System libraries
# (OpenCV, dlib, libstdc++) stay uninstrumented.
set(FACEWIRE_SANITIZE "" CACHE STRING "Sanitizers for every target: address,undefined or thread (empty: none)")
if(FACEWIRE_SANITIZE)
  set(sanitize_flags -fsanitize=${FACEWIRE_SANITIZE} -fno-omit-frame-pointer)
  if(FACEWIRE_SANITIZE MATCHES "undefined")
    list(APPEND sanitize_flags -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${sanitize_flags} -O1 -g)
  add_link_options(${sanitize_flags})
endif()

# Where the shared clips and models live; tests that need them skip without them.
set(FACEWIRE_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "Shared clips and models")

# One library per folder, sources picked up from src/ so that adding a file
# needs no edit here. A folder with no sources yet becomes an interface target.
function(facewire_add_library name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  if(sources)
    add_library(${name} STATIC ${sources})
    set(scope PUBLIC)
  else()
    add_library(${name} INTERFACE)
    set(scope INTERFACE)
  endif()
  target_include_directories(${name} ${scope} ${CMAKE_CURRENT_SOURCE_DIR}/include)
  if(ARGN)
    target_link_libraries(${name} ${scope} ${ARGN})
  endif()
endfunction()

if(FACEWIRE_FUZZ)
  # Everything the targets link is instrumented too, or coverage and ASan would not see it;
  # a UBSan finding aborts, so it is a crash input like any other.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # common and receiver for fuzz_receiver_core (no dlib: the sender is not built).
  # CLI11 only because receiver/ names it for its daemon, which is not built here.
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
  find_package(spdlog REQUIRED)
  find_package(CLI11 CONFIG REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(Threads REQUIRED)
  add_subdirectory(common EXCLUDE_FROM_ALL)
  add_subdirectory(protocol)
  # receiver/ links the transports, which protocol/ leaves out of the fuzz build.
  if(NOT TARGET facewire_transport)
    file(GLOB transport_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/protocol/src/transport/*.cpp)
    add_library(facewire_transport STATIC EXCLUDE_FROM_ALL ${transport_sources})
    target_link_libraries(facewire_transport PUBLIC facewire_protocol Threads::Threads)
    target_compile_definitions(facewire_transport PUBLIC ASIO_STANDALONE ASIO_NO_DEPRECATED)
  endif()
  add_subdirectory(receiver EXCLUDE_FROM_ALL)
  add_subdirectory(tests/fuzz)
  return()
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(dlib REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(common)
add_subdirectory(protocol)
add_subdirectory(sender)
add_subdirectory(receiver)
# Under TSan, dlib's templates (the shape model's deserialisation at start, HOG and the
# landmark regression per frame) run ~8x slower instrumented and make the real-time
# daemon tests fail on time, not on a race. That one source only computes on the frame
# handed to it, on the thread that calls it: it is left uninstrumented (the mutexes it
# might take are still seen, and every other source of the daemons is instrumented).
if(FACEWIRE_SANITIZE MATCHES "thread")
  set_source_files_properties(sender/src/dlib_face_analyzer.cpp TARGET_DIRECTORY facewire_sender
    PROPERTIES COMPILE_OPTIONS -fno-sanitize=thread)
endif()
add_subdirectory(tools)

if(FACEWIRE_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
  # Every unit test binary and nothing else: what `make asan` builds and runs.
  get_property(unit_targets DIRECTORY tests PROPERTY BUILDSYSTEM_TARGETS)
  list(FILTER unit_targets INCLUDE REGEX "^facewire_unit_")
  add_custom_target(facewire_unit_tests)
  add_dependencies(facewire_unit_tests ${unit_targets})
endif()
