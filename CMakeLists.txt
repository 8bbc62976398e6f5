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
  add_subdirectory(protocol)
  # The library under test is instrumented too, or coverage and ASan would not see it.
  target_compile_options(facewire_protocol PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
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
add_subdirectory(tools)

if(FACEWIRE_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
