# io: file formats (PCD, PLY, TUM), recordings (ROS1 bags via librosbag, extractor folders).
crackscan_add_library(crackscan_io SOURCES point_cloud.cc DEPS crackscan_core)
