# fusion: multi-view projection of colours and crack labels onto the cloud.
crackscan_add_library(crackscan_fusion SOURCES fusion_placeholder.cc DEPS crackscan_core crackscan_io)
