# seg: DeepLabv3+ crack segmentation (LibTorch).
crackscan_add_library(crackscan_seg SOURCES seg_placeholder.cc DEPS crackscan_core)
