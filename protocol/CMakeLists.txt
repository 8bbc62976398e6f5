# SPDX-License-Identifier: MIT
# facewire_protocol: the wire format. Bytes in, bytes out; no I/O, no clock.
facewire_add_library(facewire_protocol)
# Only common's header-only Result<T, E> is used: nothing of common is linked,
# so the wire format builds alone (as the fuzz build does).
target_include_directories(facewire_protocol PUBLIC ${CMAKE_SOURCE_DIR}/common/include)
