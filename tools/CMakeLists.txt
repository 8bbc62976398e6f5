# SPDX-License-Identifier: MIT
# Measurement and demo tools, built to build/bin/.
file(GLOB eval_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/eval/*.cpp)
if(eval_sources)
  add_executable(facewire-eval ${eval_sources})
  target_link_libraries(facewire-eval PRIVATE facewire_sender facewire_receiver
    facewire_common facewire_protocol CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_compile_definitions(facewire-eval PRIVATE FACEWIRE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
file(GLOB demo_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/demo/*.cpp)
if(demo_sources)
  add_executable(facewire-make-demo ${demo_sources})
  target_link_libraries(facewire-make-demo PRIVATE facewire_common
    opencv_videoio opencv_imgcodecs dlib::dlib CLI11::CLI11 spdlog::spdlog)
endif()

# facewire-impair: the userspace impairment relay (loss, reordering, duplicates, delay, corruption).
file(GLOB impair_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/impair/*.cpp)
if(impair_sources AND TARGET facewire_transport)
  add_executable(facewire-impair ${impair_sources})
  target_link_libraries(facewire-impair PRIVATE facewire_transport facewire_common CLI11::CLI11 spdlog::spdlog)
endif()

# facewire-selector-sweep: the three keyframe selectors on one clip (docs/keyframe-selection.md).
file(GLOB selector_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/selectors/*.cpp)
if(selector_sources)
  add_executable(facewire-selector-sweep ${selector_sources})
  target_link_libraries(facewire-selector-sweep PRIVATE facewire_sender facewire_receiver
    facewire_common facewire_protocol CLI11::CLI11 nlohmann_json::nlohmann_json)
endif()

# facewire-shape-study: the point distribution model's K, training window and steps (docs/shape-model.md).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/shape/shape_study.cpp)
  add_library(facewire_shape_study STATIC ${CMAKE_CURRENT_SOURCE_DIR}/shape/shape_study.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/shape/affine_pose_study.cpp)
  target_include_directories(facewire_shape_study PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/shape)
  target_link_libraries(facewire_shape_study PUBLIC facewire_common nlohmann_json::nlohmann_json PRIVATE facewire_sender)
  add_executable(facewire-shape-study ${CMAKE_CURRENT_SOURCE_DIR}/shape/main.cpp)
  target_link_libraries(facewire-shape-study PRIVATE facewire_shape_study CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
endif()
