# calib: camera intrinsics, targetless camera-LiDAR extrinsic refinement (NID, Nelder-Mead).
crackscan_add_library(crackscan_calib SOURCES calib_placeholder.cc DEPS crackscan_core crackscan_io)
