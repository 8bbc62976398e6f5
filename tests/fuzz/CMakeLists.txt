# SPDX-License-Identifier: MIT
# libFuzzer targets; configured only with -DFACEWIRE_FUZZ=ON and clang.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM sources ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_image_header.cpp)
foreach(src ${sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE facewire_protocol)
endforeach()

# peekImageHeader (common) includes no OpenCV and the fuzz build has no facewire_common:
# its one source is compiled in, instrumented, and nothing of protocol is needed.
add_executable(fuzz_image_header fuzz_image_header.cpp ${CMAKE_SOURCE_DIR}/common/src/image_header.cpp)
target_include_directories(fuzz_image_header PRIVATE ${CMAKE_SOURCE_DIR}/common/include)
target_compile_options(fuzz_image_header PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(fuzz_image_header PRIVATE -fsanitize=fuzzer,address,undefined)
