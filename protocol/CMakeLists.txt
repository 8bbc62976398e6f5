# SPDX-License-Identifier: MIT
# facewire_protocol: the wire format. Bytes in, bytes out; no I/O, no clock.
facewire_add_library(facewire_protocol)
# Only common's header-only Result<T, E> is used: nothing of common is linked,
# so the wire format builds alone (as the fuzz build does).
target_include_directories(facewire_protocol PUBLIC ${CMAKE_SOURCE_DIR}/common/include)
# Secure mode: XChaCha20-Poly1305 and key handling from libsodium.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
target_link_libraries(facewire_protocol PUBLIC PkgConfig::SODIUM)
# JSON for the traffic reports both daemons write; fmt for their text form.
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
target_link_libraries(facewire_protocol PUBLIC nlohmann_json::nlohmann_json fmt::fmt)

# Transports: thin socket adapters over standalone Asio, apart from the I/O-free
# core above so the wire format stays testable (and fuzzable) without sockets.
file(GLOB FACEWIRE_TRANSPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/transport/*.cpp)
if(FACEWIRE_TRANSPORT_SOURCES AND NOT FACEWIRE_FUZZ)
  find_package(Threads REQUIRED)
  add_library(facewire_transport STATIC ${FACEWIRE_TRANSPORT_SOURCES})
  target_link_libraries(facewire_transport PUBLIC facewire_protocol Threads::Threads)
  target_compile_definitions(facewire_transport PUBLIC ASIO_STANDALONE ASIO_NO_DEPRECATED)
endif()
