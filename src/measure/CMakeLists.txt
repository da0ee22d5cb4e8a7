# measure: crack width measurement (grey-level profile estimator), 3D stations along cracks,
# multi-view combination, crack inventory and evaluation against the simulator's ground truth.
crackscan_add_library(crackscan_measure
  SOURCES width_profile.cc geometry.cc skeleton.cc stations.cc inventory.cc inventory_io.cc evaluate.cc measure3d.cc
  DEPS crackscan_core crackscan_io crackscan_fusion crackscan_refine opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
crackscan_add_test(measure_test SOURCES width_profile_test.cc stations_test.cc inventory_test.cc evaluate_test.cc DEPS crackscan_measure)
