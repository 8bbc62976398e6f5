# SPDX-License-Identifier: MIT
# facewire_protocol: the wire format. Bytes in, bytes out; no I/O, no clock.
facewire_add_library(facewire_protocol)
