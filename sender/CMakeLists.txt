# SPDX-License-Identifier: MIT
# facewire_sender: frame sources, face analysis, keyframe pipeline.
facewire_add_library(facewire_sender facewire_common facewire_protocol opencv_videoio opencv_imgcodecs dlib::dlib)
