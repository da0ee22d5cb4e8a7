# sim: handheld-rig simulator with ground truth.
crackscan_add_library(crackscan_sim SOURCES sim_placeholder.cc DEPS crackscan_core crackscan_io)
