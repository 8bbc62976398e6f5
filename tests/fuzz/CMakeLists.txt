# SPDX-License-Identifier: MIT
# libFuzzer targets; configured only with -DFACEWIRE_FUZZ=ON and clang. The top-level
# fuzz branch instruments every library (fuzzer-no-link, ASan, UBSan); the targets add
# libFuzzer's main.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# What each target links; the wire format alone unless named here.
set(fuzz_image_header_libs facewire_common)
set(fuzz_texture_decode_libs facewire_common)
set(fuzz_receiver_core_libs facewire_receiver)
foreach(src ${sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  if(DEFINED ${name}_libs)
    target_link_libraries(${name} PRIVATE ${${name}_libs})
  else()
    target_link_libraries(${name} PRIVATE facewire_protocol)
  endif()
endforeach()

# The receiver target's seeds: a real sender's stream as fuzz input (not built by default):
#   cmake --build build-fuzz --target make_receiver_core_corpus &&
#   build-fuzz/bin/make_receiver_core_corpus tests/fuzz/corpus/fuzz_receiver_core
add_executable(make_receiver_core_corpus EXCLUDE_FROM_ALL corpus/make_receiver_core_corpus.cpp)
target_include_directories(make_receiver_core_corpus PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(make_receiver_core_corpus PRIVATE facewire_protocol opencv_imgcodecs opencv_imgproc)
