# lio: LiDAR-inertial odometry (iterated error-state Kalman filter, FAST-LIO2 method, clean-room).
crackscan_add_library(crackscan_lio SOURCES lio_placeholder.cc DEPS crackscan_core crackscan_io)
