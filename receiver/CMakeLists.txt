# SPDX-License-Identifier: MIT
# facewire_receiver: reassembly, playout, reconstruction and sinks.
facewire_add_library(facewire_receiver facewire_common facewire_protocol opencv_imgcodecs Threads::Threads)
